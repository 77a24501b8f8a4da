"""Fuzz cases, round two: the Python API at its boundary, `cgsim check` and `cgsim report` on
damaged files, Ray addresses where nothing answers, and file kinds where a file is expected.

Nothing flies: flights and local sweeps stop where the physics would start (a bad value must be
refused before it, so reaching that point fails the example), the study is one tiny world, and
every Ray address is garbage or a port of this machine that refuses connections. Each example
must end in a CgsimError, or exit 2 with one line, never another exception or a wait (a FIFO
read that blocked would trip the module's timeout).
"""

from __future__ import annotations

import json
import math
import os
import socket
import string
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fuzz_support import damaged, fuzz_settings, mutated
from hypothesis import assume, given
from hypothesis import strategies as st
from support.worlds import tiny_study

import cgsim
from cgsim.arguments import most_workers
from cgsim.cli import main
from cgsim.errors import CgsimError, ConfigError
from cgsim.experiments.check.baseline import HEADER_KEY
from cgsim.world.formats import save_map
from cgsim.world.grid import OccupancyMap

pytestmark = [pytest.mark.fuzz, pytest.mark.timeout(300)]

ROOT = Path(__file__).resolve().parents[2]
CHECK_STUDY = str(ROOT / "docs" / "examples" / "check" / "study.toml")
CHECK_BASELINE = ROOT / "docs" / "examples" / "check" / "baseline.jsonl"
KINDS = (
    "folder",
    "fifo",
    "link to a folder",
    "link to a fifo",
    "dangling link",
    "link loop",
    "empty file",
    "garbage",
    "hard link to garbage",
)
NOT_WRITABLE = ("folder", "fifo", "link to a folder", "link to a fifo", "link loop")
"""Kinds no output file may be (a dangling link or a plain file can be written)."""


class Reached(AssertionError):
    """A bad value got where the physics starts: it should have been refused before."""


@pytest.fixture(scope="module")
def no_physics() -> Iterator[None]:
    """Flights and local sweeps stop where the physics would start (Ray sweeps connect first)."""
    import cgsim.experiments.runner as runner
    import cgsim.run.flight as flight

    def reached(*args: Any, **kwargs: Any) -> None:
        raise Reached("a bad value reached the flight")

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(flight, "run_episode", reached)
        patch.setattr(runner, "run_local", reached)
        yield


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("fuzz_round2")
    (folder / "tiny.toml").write_text(tiny_study())
    free = np.zeros((20, 20), dtype=bool)
    free[0, :] = True
    save_map(OccupancyMap(free, 0.2, name="free"), folder / "free.png")
    (folder / "good.jsonl").write_text(rows_text(report_rows()).decode())
    return folder


def make_kind(folder: Path, kind: str, suffix: str) -> Path:
    """A path of ``kind`` named ``*suffix`` in ``folder`` (made once)."""
    path = folder / f"{kind.replace(' ', '_')}{suffix}"
    if path.exists() or path.is_symlink():
        return path
    target_dir, target_fifo = folder / "a_folder", folder / "a_fifo"
    target_dir.mkdir(exist_ok=True)
    if not target_fifo.exists():
        os.mkfifo(target_fifo)
    garbage = folder / f"garbage_target{suffix}"
    if not garbage.exists():
        garbage.write_bytes(b"\x00\xffnot = [ a file of this kind\n")
    if kind == "folder":
        path.mkdir()
    elif kind == "fifo":
        os.mkfifo(path)
    elif kind == "link to a folder":
        path.symlink_to(target_dir)
    elif kind == "link to a fifo":
        path.symlink_to(target_fifo)
    elif kind == "dangling link":
        path.symlink_to(folder / "nothing_here")
    elif kind == "link loop":
        other = path.with_name(path.name + ".loop")
        path.symlink_to(other)
        other.symlink_to(path)
    elif kind == "empty file":
        path.write_bytes(b"")
    elif kind == "garbage":
        path.write_bytes(garbage.read_bytes())
    else:
        os.link(garbage, path)
    return path


# --- odd values ------------------------------------------------------------------------------
NON_FINITE = st.sampled_from([math.nan, math.inf, -math.inf])
NOT_POSITIVE = st.one_of(st.floats(max_value=0.0, allow_nan=False), NON_FINITE)
WRONG = st.sampled_from([b"x", object(), {}, {"a": 1}, 1j, Ellipsis, type, np.zeros(3)])
"""Values of no type an argument takes."""
TEXT_NUMBER = st.one_of(st.sampled_from(["0", "0.2", "1", "nan", "", " "]), st.floats().map(repr))
UNKNOWN_NAME = st.text(string.ascii_lowercase + string.digits + "_", min_size=1, max_size=8).map(
    lambda s: f"zz_{s}"
)
"""A name no preset, study, sensor or file has."""
NO_PATH = st.sampled_from(["", "a\0b"])


def outside(lo: float, hi: float) -> st.SearchStrategy[float]:
    """Numbers outside [lo, hi], infinities and NaN."""
    below = st.floats(max_value=lo, exclude_max=True, allow_nan=False, allow_infinity=False)
    above = st.floats(min_value=hi, exclude_min=True, allow_nan=False, allow_infinity=False)
    return st.one_of(below, above, NON_FINITE)


def kinds(folder: Path, suffix: str, among: tuple[str, ...] = KINDS) -> st.SearchStrategy[Path]:
    return st.sampled_from(among).map(lambda kind: make_kind(folder, kind, suffix))


COORDINATE = st.floats(-10, 10)
BAD_XY = st.one_of(
    st.lists(COORDINATE, max_size=5).filter(lambda v: len(v) != 2),
    st.tuples(NON_FINITE, COORDINATE),
    st.tuples(COORDINATE, NON_FINITE),
    st.tuples(st.sampled_from(["a", "", "x1"]), COORDINATE),
    st.tuples(st.floats(1e4, 1e300), COORDINATE),  # off every map
    st.tuples(st.floats(-1e300, -1e4), COORDINATE),
    st.text(max_size=4),
    st.integers(),
    WRONG.filter(lambda v: not isinstance(v, np.ndarray)),
)
BAD_WAYPOINTS = st.one_of(
    st.text(max_size=4),
    st.integers(),
    st.just([]),
    st.lists(
        st.lists(COORDINATE, min_size=1, max_size=5).filter(lambda p: len(p) not in (2, 3)),
        min_size=1,
        max_size=3,
    ),
    st.lists(st.tuples(NON_FINITE, COORDINATE), min_size=1, max_size=3),
    st.lists(st.tuples(COORDINATE, COORDINATE, st.sampled_from([math.inf, -math.inf])), min_size=1),
    st.lists(st.tuples(st.floats(1e6, 1e300, exclude_min=True), COORDINATE), min_size=1),
)


def bad_world(folder: Path) -> st.SearchStrategy[Any]:
    return st.one_of(
        WRONG,
        st.none(),
        st.integers(),
        st.floats(),
        NO_PATH,
        UNKNOWN_NAME,
        UNKNOWN_NAME.map(lambda s: s + ".png"),
        kinds(folder, ".toml"),
        kinds(folder, ".png"),
        kinds(folder, ".yaml"),
        st.builds(world_with, st.sampled_from(["time_limit_s", "altitude_m"]), NOT_POSITIVE),
    )


def world_with(field: str, value: float) -> Any:
    """A World built wrongly in code: one number out of its range."""
    world = cgsim.load_world("dead_end")
    object.__setattr__(world, field, value)
    return world


def fly_arguments(folder: Path) -> dict[str, st.SearchStrategy[Any]]:
    """For each argument of ``cgsim.fly``: values it must refuse (the others left valid)."""
    return {
        "world": bad_world(folder),
        "planner": st.one_of(
            WRONG,
            st.integers(),
            NO_PATH,
            UNKNOWN_NAME,
            # an empty planner TOML is the defaults: a planner
            kinds(folder, ".toml", tuple(k for k in KINDS if k != "empty file")),
        ),
        "seed": st.one_of(
            st.integers(max_value=-1), st.floats(), TEXT_NUMBER, WRONG, st.booleans(), st.none()
        ),
        "initial_context": st.one_of(outside(0, 1), TEXT_NUMBER, WRONG, st.booleans(), st.none()),
        "resolution": st.one_of(st.floats(), TEXT_NUMBER, WRONG, st.booleans()),  # a preset's
        "start": BAD_XY,
        "goal": BAD_XY,
        "waypoints": BAD_WAYPOINTS,
        "sensor": st.one_of(WRONG, st.none(), st.integers(), UNKNOWN_NAME),
        "recorders": st.one_of(
            st.none(),
            st.text(max_size=3),
            st.integers(),
            st.lists(st.one_of(st.integers(), st.text(max_size=2), WRONG), min_size=1, max_size=3),
        ),
        "log": st.one_of(
            st.integers(),
            st.floats(),
            WRONG,
            st.just(""),
            st.just([]),
            kinds(folder, ".mcap", ("folder", "fifo", "link to a folder", "garbage")),
        ),
    }


def refused(call: Callable[[], Any]) -> str:
    """The message of the CgsimError ``call`` raises (anything else fails the example)."""
    with pytest.raises(CgsimError) as caught:
        call()
    message = str(caught.value)
    assert message and len(message) < 2000, message
    return message


# --- the Python API ----------------------------------------------------------------------------
@fuzz_settings(150)
@given(st.data())
def test_api_fly_refuses_what_it_cannot_fly(no_physics, files, data) -> None:
    strategies = fly_arguments(files)
    name = data.draw(st.sampled_from(sorted(strategies)), label="argument")
    value = data.draw(strategies[name], label="value")
    kwargs: dict[str, Any] = {"log": None, name: value}
    world = kwargs.pop("world", "dead_end")
    if name == "waypoints":
        kwargs["goal"] = (4.0, 12.0)
    refused(lambda: cgsim.fly(world, **kwargs))


@fuzz_settings(60)
@given(st.data())
def test_api_load_world_refuses_what_is_no_world(files, data) -> None:
    name = data.draw(st.sampled_from(["world", "resolution", "start", "goal"]), label="argument")
    kwargs: dict[str, Any] = {"resolution": 0.2, "start": (2.0, 2.0), "goal": (3.0, 3.0)}
    world: Any = files / "free.png"
    if name == "world":
        world = data.draw(bad_world(files), label="world")
    elif name == "resolution":
        bad = st.one_of(NOT_POSITIVE, TEXT_NUMBER, WRONG, st.booleans())
        kwargs["resolution"] = data.draw(bad, label="resolution")
    else:
        kwargs[name] = data.draw(BAD_XY, label=name)
    refused(lambda: cgsim.load_world(world, **kwargs))


@fuzz_settings(40)
@given(st.data())
def test_api_read_log_refuses_what_is_no_log(files, data) -> None:
    folder = Path(tempfile.mkdtemp(dir=files))
    written = folder / "x.mcap"
    written.write_bytes(data.draw(st.binary(max_size=64), label="bytes"))
    path = data.draw(
        st.one_of(
            WRONG,
            st.none(),
            st.integers(),
            NO_PATH,
            UNKNOWN_NAME,
            kinds(files, ".mcap"),
            st.just(written),
        ),
        label="path",
    )
    refused(lambda: cgsim.read_log(path))


def sweep_arguments(folder: Path) -> dict[str, st.SearchStrategy[Any]]:
    """For each argument of ``cgsim.sweep``: values it must refuse before any work."""
    most = most_workers() or 1
    flags = st.one_of(st.integers(), st.text(max_size=3), WRONG)
    return {
        "study": st.one_of(WRONG, st.none(), st.integers(), NO_PATH, UNKNOWN_NAME)
        | kinds(folder, ".toml"),
        "workers": st.one_of(
            st.integers(max_value=0),
            st.integers(min_value=most + 1),
            st.floats(),
            TEXT_NUMBER,
            st.booleans(),
            st.none(),
            WRONG,
        ),
        "seeds": st.one_of(
            st.integers(max_value=0),
            st.integers(min_value=10_001),
            st.lists(st.integers(max_value=-1), min_size=1, max_size=3),
            st.lists(st.floats(), min_size=1, max_size=3),
            TEXT_NUMBER,
            st.booleans(),
            st.just([]),
            WRONG,
        ),
        "max_episodes": st.one_of(st.integers(max_value=-1), st.floats(), TEXT_NUMBER, WRONG),
        "ray": st.one_of(RAY_GARBAGE, st.integers(), st.booleans(), WRONG),
        "logs": flags,
        "retry_errors": st.one_of(flags, st.none()),
        "progress": st.one_of(flags, st.none()),
        "out": st.one_of(NO_PATH, kinds(folder, ".jsonl", NOT_WRITABLE)).map(str),
        "planners": st.one_of(
            st.just("oracle"),
            st.lists(st.one_of(st.integers(), st.none(), WRONG), min_size=1, max_size=2),
        ),
    }


@fuzz_settings(100)
@given(st.data())
def test_api_sweep_refuses_what_it_cannot_sweep(no_physics, files, data) -> None:
    strategies = sweep_arguments(files)
    name = data.draw(st.sampled_from(sorted(strategies)), label="argument")
    out = files / "api_sweep.jsonl"
    kwargs: dict[str, Any] = {"out": out, name: data.draw(strategies[name], label="value")}
    study = kwargs.pop("study", files / "tiny.toml")
    refused(lambda: cgsim.sweep(study, **kwargs))
    assert not out.exists()


@pytest.mark.parametrize(
    ("name", "value"),
    [("out", 3), ("out", b"r.jsonl"), ("planners", 3), ("planners", []), ("planners", "cn")],
)
def test_api_sweep_out_and_planners_of_a_wrong_type(no_physics, files, name, value) -> None:
    refused(lambda: cgsim.sweep(files / "tiny.toml", **{name: value}))


# --- Ray addresses -----------------------------------------------------------------------------
LOOPBACK = ("127.0.0.1", "localhost", "ray://127.0.0.1", "[::1]", "ray://localhost")
RAY_GARBAGE = st.one_of(
    st.text(max_size=12).filter(lambda t: ":" not in t and t.strip() not in ("local", "auto")),
    st.tuples(
        st.sampled_from([*LOOPBACK, ""]),
        st.one_of(
            st.integers(max_value=0).map(str),
            st.integers(min_value=65_536).map(str),
            st.text(string.ascii_letters + "-+. ", max_size=5),
        ),
    ).map(":".join),
    st.tuples(
        st.sampled_from(["a b", "x/y", "h@st", "q?", "#", "\0", "\t"]),
        st.integers(1, 65_535).map(str),
    ).map(":".join),
    st.sampled_from(["http://127.0.0.1:80", "ray://", "ray://:1", ":", "::", "[]:1", "127.0.0.1:"]),
)
"""What is no Ray address: refused before any host is looked up."""


def refuses_connections(port: int) -> bool:
    """Whether nothing listens on ``port`` of this machine (IPv4 and IPv6 loopback)."""
    for family, host in ((socket.AF_INET, "127.0.0.1"), (socket.AF_INET6, "::1")):
        try:
            with socket.socket(family) as sock:
                sock.settimeout(0.5)
                if sock.connect_ex((host, port)) == 0:
                    return False
        except OSError:
            continue  # no IPv6 here: nothing can answer on it either
    return True


@st.composite
def ray_addresses(draw: st.DrawFn) -> str:
    """Garbage, or a loopback address whose port refuses connections."""
    if draw(st.booleans(), label="garbage"):
        return draw(RAY_GARBAGE, label="address")
    port = draw(st.integers(1, 65_535), label="port")
    assume(refuses_connections(port))
    return f"{draw(st.sampled_from(LOOPBACK), label='host')}:{port}"


class NoRay:
    """Stands for the ``ray`` module: reaching ``init`` means nothing checked the address."""

    def init(self, **kwargs: Any) -> None:
        raise AssertionError(f"ray.init reached with {kwargs}")


@pytest.mark.timeout(600)  # a hang guard (nothing may wait forever), not a speed test
@fuzz_settings(60)
@given(ray_addresses())
def test_ray_addresses_that_cannot_answer_fail_at_once(address: str) -> None:
    from cgsim.experiments.ray_connect import connect

    message = refused(lambda: connect(NoRay(), address, deadline_s=3.0))
    assert address.strip() in message or repr(address) in message, message


@pytest.mark.timeout(600)  # a hang guard, as above
@fuzz_settings(10)
@given(ray_addresses())
def test_sweep_with_such_a_ray_address_is_one_line(no_physics, files, capsys, address) -> None:
    out = files / "ray_sweep.jsonl"
    argv = ["sweep", str(files / "tiny.toml"), "--out", str(out), f"--ray={address}"]
    assert main([*argv, "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("cgsim sweep: error:"), err
    assert "ray" in err[0].lower(), err
    with pytest.raises(ConfigError):
        cgsim.sweep(files / "tiny.toml", out=out, ray=address)
    assert not out.exists()


# --- damaged results and baselines -----------------------------------------------------------
OUTCOMES = ("goal", "collision", "timeout", "unreachable")


def report_rows() -> list[dict[str, Any]]:
    """The example baseline's rows, with the series and paths a sweep writes."""
    rows = [json.loads(line) for line in CHECK_BASELINE.read_text().splitlines()[1:]]
    for row in rows:
        row["series"] = {"t_s": [0.0, 1.0], "dist_to_goal_m": [8.0, 7.5], "n_eff": [0.0, 0.4]}
        row["flown_path_xy"] = [[2.0, 6.0], [10.0, 6.0]]
        row["wall_time_s"] = 1.0
    return rows


def rows_text(rows: list[dict[str, Any]], header: str | None = None) -> bytes:
    lines = ([header] if header else []) + [json.dumps(r) for r in rows]
    return ("\n".join(lines) + "\n").encode()


def damage(rows: list[dict[str, Any]], data: st.DataObject, header: str | None = None) -> bytes:
    """The rows' file with its bytes damaged, or one row's values replaced by odd ones."""
    if data.draw(st.booleans(), label="bytes"):
        return damaged(rows_text(rows, header), data)
    i = data.draw(st.integers(0, len(rows) - 1), label="row")
    rows = [*rows[:i], mutated(rows[i], data), *rows[i + 1 :]]
    return rows_text(rows, header)


def lines_of(raw: bytes) -> tuple[list[tuple[int, Any]], list[int], int | None]:
    """(line number, parsed JSON) of every whole line, the numbers of the middle lines that do
    not parse, and the number of an unfinished last line (None: none)."""
    parsed, bad, unfinished = [], [], None
    lines = raw.split(b"\n")
    for number, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            parsed.append((number, json.loads(line)))
        except (ValueError, RecursionError):
            if number == len(lines):
                unfinished = number
            else:
                bad.append(number)
    return parsed, bad, unfinished


def untrusted(row: Any) -> bool:
    """The plainest rows no report or check may trust (a small oracle, not the full rules)."""
    if not isinstance(row, dict) or not isinstance(row.get("key"), str):
        return True
    if row.get("status") not in ("ok", "error") or not isinstance(row.get("config"), dict):
        return True
    family = row["config"].get("family")
    if family is not None and not isinstance(family, str):
        return True
    if row["status"] == "error":
        return False
    summary = row.get("summary")
    if row.get("outcome") not in OUTCOMES or not isinstance(summary, dict):
        return True
    spl = summary.get("spl")
    return spl is not None and not (isinstance(spl, int | float) and 0 <= spl <= 1)


def _table(value: Any) -> dict[str, Any]:
    return value if isinstance(value, dict) else {}


def latest(parsed: list[tuple[int, Any]]) -> list[Any]:
    by_key: dict[Any, Any] = {}
    for _, row in parsed:
        key = row.get("key") if isinstance(row, dict) else None
        key = key if isinstance(key, str) else object()  # an odd key stands alone
        by_key.pop(key, None)
        by_key[key] = row
    return list(by_key.values())


def one_error_or_none(code: int, err: str, command: str, path: Path) -> bool:
    """Whether the command refused (exit 2) in one line naming ``path``; no traceback."""
    assert "Traceback" not in err, err
    if code != 2:
        return False
    errors = [line for line in err.strip().splitlines() if line.startswith(f"cgsim {command}:")]
    assert len(errors) == 1 and "error:" in errors[0] and len(errors[0]) < 2000, errors
    assert str(path) in errors[0], errors
    return True


@fuzz_settings(50)
@given(st.data())
def test_report_of_a_damaged_results_file(files, capsys, data) -> None:
    raw = damage(report_rows(), data)
    folder = Path(tempfile.mkdtemp(dir=files))
    path = folder / "r.jsonl"
    path.write_bytes(raw)
    if data.draw(st.sampled_from([False, False, False, True]), label="figures"):
        options = ["--format", "png", "--dpi", "30", "--path-maps", "1"]
        argv = ["report", str(path), "--out", str(folder / "report"), *options]
    else:
        argv = ["report", "--tables", str(path)]
    code = main(argv)
    assert code in (0, 2)
    err = capsys.readouterr().err
    if one_error_or_none(code, err, "report", path):
        return
    parsed, bad, unfinished = lines_of(raw)
    assert not bad and not any(untrusted(r) for r in latest(parsed)), (bad, err)
    assert unfinished is None or f"line {unfinished} is an unfinished row" in err, err


@fuzz_settings(80)
@given(st.data())
def test_check_of_a_damaged_baseline_or_results_file(files, capsys, data) -> None:
    header, *lines = CHECK_BASELINE.read_text().splitlines()
    rows = [json.loads(line) for line in lines]
    odd_characters = st.characters(max_codepoint=0x1F) | st.just("\ud800")  # XML 1.0 forbids them
    odd = data.draw(st.text(odd_characters, max_size=3), label="key suffix")
    for row in rows:
        row["key"] += odd  # in both files: the episodes still pair
    which = data.draw(st.sampled_from(["baseline", "results"]), label="damaged")
    folder = Path(tempfile.mkdtemp(dir=files))
    baseline, results, junit = folder / "b.jsonl", folder / "r.jsonl", folder / "j.xml"
    raw = damage(rows, data, header) if which == "baseline" else damage(rows, data)
    baseline.write_bytes(raw if which == "baseline" else rows_text(rows, header))
    results.write_bytes(raw if which == "results" else rows_text(rows))
    argv = ["check", CHECK_STUDY, "--baseline", str(baseline), "--results", str(results)]
    code = main([*argv, "--junit", str(junit)])
    assert code in (0, 1, 2)
    out, err = capsys.readouterr()
    if one_error_or_none(code, err, "check", folder / f"{which[0]}.jsonl"):
        return
    ET.parse(junit)  # well-formed, whatever the keys hold
    parsed, bad, unfinished = lines_of(raw)
    if which == "baseline":  # a baseline is written whole: a line cut short is damage
        assert unfinished is None and not bad, (unfinished, bad)
        parsed = [(n, r) for n, r in parsed if not (n == 1 and HEADER_KEY in _table(r))]
    assert not bad and not any(untrusted(r) for r in latest(parsed)), (bad, err)
    assert unfinished is None or f"line {unfinished} is an unfinished row" in err, err


# --- file kinds where a file is expected ------------------------------------------------------
def api(call: Callable[[Path, Path], Any]) -> Callable[[Path, Path, Any], None]:
    def check(path: Path, folder: Path, capsys: Any) -> None:
        refused(lambda: call(path, folder))

    return check


def cli(argv: Callable[[Path, Path], list[str]]) -> Callable[[Path, Path, Any], None]:
    def check(path: Path, folder: Path, capsys: Any) -> None:
        words = argv(path, folder)
        assert main(words) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith(f"cgsim {words[0]}: error:"), err

    return check


def check_argv(baseline: str, results: str) -> list[str]:
    return ["check", CHECK_STUDY, "--baseline", baseline, "--results", results]


READERS: dict[str, tuple[str, tuple[str, ...], Callable[[Path, Path, Any], None]]] = {
    "world TOML": (".toml", KINDS, api(lambda p, f: cgsim.load_world(p))),
    "map file": (
        ".png",
        KINDS,
        api(lambda p, f: cgsim.load_world(p, resolution=0.1, start=(1, 1), goal=(2, 2))),
    ),
    # an empty planner TOML is the defaults: a planner
    "planner TOML": (
        ".toml",
        tuple(k for k in KINDS if k != "empty file"),
        api(lambda p, f: cgsim.fly("dead_end", planner=p, log=None)),
    ),
    "study TOML": (".toml", KINDS, api(lambda p, f: cgsim.sweep(p, out=f / "kinds.jsonl"))),
    "flight log": (".mcap", KINDS, api(lambda p, f: cgsim.read_log(p))),
    "fly WORLD": (".toml", KINDS, cli(lambda p, f: ["fly", str(p), "--no-log"])),
    "sweep STUDY": (".toml", KINDS, cli(lambda p, f: ["sweep", str(p), "--dry-run"])),
    "log info LOG": (".mcap", KINDS, cli(lambda p, f: ["log", "info", str(p)])),
    "report RESULTS": (
        ".jsonl",
        KINDS,
        cli(lambda p, f: ["report", str(p), "--out", str(f / "kinds_report")]),
    ),
    "report --tables": (".jsonl", KINDS, cli(lambda p, f: ["report", "--tables", str(p)])),
    "check --baseline": (
        ".jsonl",
        KINDS,
        cli(lambda p, f: check_argv(str(p), str(f / "good.jsonl"))),
    ),
    "check --results": (".jsonl", KINDS, cli(lambda p, f: check_argv(str(CHECK_BASELINE), str(p)))),
}
WRITERS: dict[str, tuple[str, tuple[str, ...], Callable[[Path, Path, Any], None]]] = {
    "sweep --out": (
        ".jsonl",
        NOT_WRITABLE,
        cli(lambda p, f: ["sweep", str(f / "tiny.toml"), "--out", str(p), "--no-progress"]),
    ),
    "check --junit": (
        ".xml",
        NOT_WRITABLE,
        cli(
            lambda p, f: [
                *check_argv(str(CHECK_BASELINE), str(f / "good.jsonl")),
                "--junit",
                str(p),
            ]
        ),
    ),
    "report --out (a folder)": (
        "",
        ("fifo", "link to a fifo", "link loop", "garbage"),
        cli(lambda p, f: ["report", str(f / "good.jsonl"), "--out", str(p)]),
    ),
}
KNOWN_GAPS: dict[tuple[str, str], str] = {}
"""(use, kind) pairs known to fail, each an xfail naming the gap (none today)."""
CASES = [
    pytest.param(
        use,
        kind,
        id=f"{use}: {kind}",
        marks=[pytest.mark.xfail(strict=True, reason=KNOWN_GAPS[use, kind])]
        if (use, kind) in KNOWN_GAPS
        else [],
    )
    for use, (_, among, _) in {**READERS, **WRITERS}.items()
    for kind in among
]


@pytest.mark.parametrize(("use", "kind"), CASES)
def test_a_path_of_the_wrong_kind_is_refused(no_physics, files, capsys, use, kind) -> None:
    suffix, _, check = {**READERS, **WRITERS}[use]
    check(make_kind(files, kind, suffix), files, capsys)


def test_links_to_a_good_file_are_the_file(files, capsys) -> None:
    good = files / "good.jsonl"
    world = files / "world.toml"
    world.write_text((ROOT / "worlds" / "dead_end.toml").read_text())
    for target in (good, world):
        symbolic, hard = (
            target.with_name("sym_" + target.name),
            target.with_name("hard_" + target.name),
        )
        symbolic.symlink_to(target)
        os.link(target, hard)
    for name in ("sym_good.jsonl", "hard_good.jsonl"):
        assert main(["report", "--tables", str(files / name)]) == 0
    assert capsys.readouterr().out.count("## check_example") == 2
    original = cgsim.load_world(world)
    for name in ("sym_world.toml", "hard_world.toml"):
        linked = cgsim.load_world(files / name)
        assert np.array_equal(linked.map.occupied, original.map.occupied)
        assert linked.start_xy == original.start_xy and linked.goal_xy == original.goal_xy
