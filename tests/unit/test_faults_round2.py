"""Nothing lost, nothing hangs, no tracebacks, round two: the Python API's boundary, result files
reached by other names, FIFOs and Ray addresses, full disks, damaged logs and checkpoints.

Each test names a case of the fault matrix it closes. A writer "elsewhere" is a real second
process holding the real lock; a full disk is a real file-size limit (``RLIMIT_FSIZE``) in a
subprocess, or a write made to fail with ENOSPC; a hang is caught by running the call in a thread
with a deadline (and the FIFO it waits on then fed an end of file).
"""

from __future__ import annotations

import errno
import json
import os
import resource
import shutil
import socket
import subprocess
import sys
import textwrap
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch
from support.worlds import tiny_study as tiny_study_toml

import cgsim
from cgsim import arguments
from cgsim.cli import main
from cgsim.errors import CgsimError, ConfigError, FileBusyError, LogFormatError
from cgsim.experiments.results import ResultsWriter, default_results_path, read_rows
from cgsim.paths import logs_dir
from cgsim.record import McapRecorder, log_info, read_log, recover
from cgsim.record.synthetic import SyntheticFlightConfig, replay_events, synthetic_events

pytestmark = pytest.mark.timeout(300)  # a regression would hang (a FIFO, a Ray address): fail

ROOT = Path(__file__).resolve().parents[2]
CHECK_STUDY = ROOT / "docs" / "examples" / "check" / "study.toml"
CHECK_BASELINE = ROOT / "docs" / "examples" / "check" / "baseline.jsonl"
ROUTE = "4,16.3;12,16.3;18,16;21,12"  # README's scripted flight round the dead end
HOLDER = textwrap.dedent(
    """
    import sys
    from cgsim.experiments.results import ResultsWriter
    writer = ResultsWriter(sys.argv[1])
    if sys.argv[2:] == ["append"]:
        writer.append({"key": "held", "status": "ok", "outcome": "goal"})
    print("holding", flush=True)
    sys.stdin.read()  # until the test closes stdin
    """
)


def tiny_study(tmp_path: Path, logs: bool = False) -> Path:
    path = tmp_path / "tiny.toml"
    path.write_text(tiny_study_toml(seeds=2, logs=logs))
    return path


def one_error_line(capsys, command: str) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"cgsim {command}: error:"), err
    assert "Traceback" not in err[0]
    return err[0]


def rows_file(path: Path, keys: list[str]) -> bytes:
    text = "".join(json.dumps({"key": k, "status": "ok", "outcome": "goal"}) + "\n" for k in keys)
    path.write_text(text)
    return path.read_bytes()


class Holder:
    """Another process that holds the results lock of ``path`` (appending one row first with
    ``append``, which creates the file)."""

    def __init__(self, path: Path, append: bool = False):
        argv = [sys.executable, "-c", HOLDER, str(path), *(["append"] if append else [])]
        self.proc = subprocess.Popen(argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        assert self.proc.stdout is not None and self.proc.stdout.readline().strip() == "holding"

    def __enter__(self) -> Holder:
        return self

    def __exit__(self, *exc: object) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.close()
        self.proc.wait(timeout=60)


def no_flying(monkeypatch) -> None:
    """Any sweep started from here on fails the test: refusals come before the work."""

    def refuse(*args, **kwargs):
        raise AssertionError("the refused command started flying")

    import cgsim.experiments.check.run as check_run
    import cgsim.experiments.runner as runner

    monkeypatch.setattr(runner, "run_local", refuse)
    monkeypatch.setattr(check_run, "run_sweep", refuse)


def within(seconds: float, call: Callable[[], Any], unblock: Callable[[], None]) -> Any:
    """``call()`` in a thread that must end within ``seconds``; if not, ``unblock`` frees it and
    the test fails (a hang, not an error)."""
    result: dict[str, Any] = {}

    def run() -> None:
        try:
            result["value"] = call()
        except BaseException as exc:  # handed to the test below
            result["error"] = exc

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    thread.join(seconds)
    if thread.is_alive():
        unblock()
        thread.join(10)
        pytest.fail(f"still waiting after {seconds} s")
    if "error" in result:
        raise result["error"]
    return result.get("value")


# --- the Python API checks what it is given ---------------------------------------------------
def nan_time_limit_world():
    world = cgsim.load_world("dead_end")
    object.__setattr__(world, "time_limit_s", float("nan"))  # as a World built wrongly in code
    return world


@pytest.mark.parametrize(
    ("args", "kwargs", "label"),
    [
        ((None,), {}, "world="),
        ((3,), {}, "world="),
        ((b"dead_end",), {}, "world="),
        (("dead_end",), {"initial_context": "0.2"}, "initial_context="),
        (("dead_end",), {"initial_context": 1.5}, "initial_context="),
        (("dead_end",), {"resolution": "0.1"}, "resolution="),
        (("dead_end",), {"recorders": None}, "recorders="),
        (("dead_end",), {"recorders": "x"}, "recorders="),
        (("dead_end",), {"recorders": [object()]}, "recorders=[0]"),
        (("dead_end",), {"goal": (4, 12), "waypoints": [(4, 12, 1e308)]}, "waypoints="),
        (("dead_end",), {"sensor": 3}, "sensor="),
        (("dead_end",), {"planner": 3}, "planner="),
        ((nan_time_limit_world,), {}, "time_limit_s"),
    ],
)
def test_api_fly_refuses_bad_arguments_naming_them(args, kwargs, label, tmp_path) -> None:
    args = tuple(a() if callable(a) else a for a in args)
    with pytest.raises(CgsimError) as caught:
        cgsim.fly(*args, log=tmp_path / "never.mcap", **kwargs)
    assert label in str(caught.value)
    assert not list(tmp_path.iterdir())  # nothing flown, nothing written


@pytest.mark.parametrize("path", [None, 3, b"flight.mcap", "", "a\0b"])
def test_api_read_log_refuses_what_is_no_path(path) -> None:
    with pytest.raises(CgsimError, match="path"):
        cgsim.read_log(path)


@pytest.mark.parametrize(
    ("kwargs", "label"),
    [
        ({"study": None}, "study="),
        ({"study": 3}, "study="),
        ({"workers": "2"}, "workers="),
        ({"workers": 10**6}, "workers="),
        ({"workers": 0}, "workers="),
        ({"seeds": 20000}, "seeds="),
        ({"seeds": -1}, "seeds="),
        ({"seeds": [3, -1]}, "seeds="),
        ({"seeds": [1.5]}, "seeds="),
        ({"ray": ""}, "ray="),
        ({"ray": "garbage"}, "ray="),
        ({"max_episodes": -1}, "max_episodes="),
        ({"logs": "yes"}, "logs="),
    ],
)
def test_api_sweep_refuses_bad_arguments_before_any_work(kwargs, label, tmp_path) -> None:
    study = kwargs.pop("study", "smoke")
    with pytest.raises(ConfigError, match=label):
        cgsim.sweep(study, out=tmp_path / "r.jsonl", **kwargs)
    assert not list(tmp_path.iterdir())


def test_the_api_and_the_cli_share_one_workers_cap(tmp_path, capsys) -> None:
    from cgsim.arguments import most_workers

    too_many = (most_workers() or 0) + 1
    with pytest.raises(ConfigError) as api:
        cgsim.sweep("smoke", out=tmp_path / "r.jsonl", workers=too_many)
    argv = ["--workers", str(too_many)]
    assert main(["sweep", "smoke", "--out", str(tmp_path / "r.jsonl"), *argv]) == 2
    sweep_line = one_error_line(capsys, "sweep")
    assert main(["check", str(CHECK_STUDY), "--baseline", str(CHECK_BASELINE), *argv]) == 2
    check_line = one_error_line(capsys, "check")
    cap = f"must be <= {too_many - 1}"
    assert cap in str(api.value) and cap in sweep_line and cap in check_line
    assert main(["sweep", "smoke", "--dry-run", "--seeds", "20000"]) == 2
    assert "--seeds must be <= 10000" in one_error_line(capsys, "sweep")


def test_a_waypoint_out_of_reach_is_one_line(capsys) -> None:
    assert main(["fly", "dead_end", "--waypoints", "4,12,1e308", "--no-log"]) == 2
    assert "--waypoints" in one_error_line(capsys, "fly")


# --- result files are one file, however they are named ----------------------------------------
def test_a_symbolic_or_hard_link_to_a_results_file_is_that_file(tmp_path, capsys) -> None:
    out = tmp_path / "r.jsonl"
    before = rows_file(out, ["a", "b"])
    symlink, hardlink = tmp_path / "sym.jsonl", tmp_path / "hard.jsonl"
    symlink.symlink_to(out)
    os.link(out, hardlink)
    study = tiny_study(tmp_path)
    with Holder(out):
        for name in (symlink, hardlink):
            with pytest.raises(FileBusyError, match="being written"):
                ResultsWriter(name)
            assert main(["sweep", str(study), "--out", str(name), "--no-progress"]) == 2
            assert "being written" in one_error_line(capsys, "sweep")
    assert out.read_bytes() == before


def test_a_hard_link_made_after_the_file_was_created_is_refused_too(tmp_path) -> None:
    out = tmp_path / "new.jsonl"
    with Holder(out, append=True):  # the holder created the file with its first row
        link = tmp_path / "link.jsonl"
        os.link(out, link)
        with pytest.raises(FileBusyError, match="hard link"):
            ResultsWriter(link)
    assert [r["key"] for r in read_rows(out)] == ["held"]


def test_check_out_takes_the_lock_a_running_sweep_holds(tmp_path, monkeypatch, capsys) -> None:
    results = tmp_path / "r.jsonl"
    before = rows_file(results, ["a", "b", "c"])
    no_flying(monkeypatch)
    args = ["check", str(CHECK_STUDY), "--baseline", str(CHECK_BASELINE)]
    with Holder(results):
        assert main([*args, "--out", str(results)]) == 2
        assert "being written" in one_error_line(capsys, "check")
    assert results.read_bytes() == before  # the sweep's rows are all there


def test_update_baseline_takes_the_lock_of_the_baseline(tmp_path, monkeypatch, capsys) -> None:
    baseline = tmp_path / "b.jsonl"
    shutil.copy(CHECK_BASELINE, baseline)
    before = baseline.read_bytes()
    no_flying(monkeypatch)
    args = ["check", str(CHECK_STUDY), "--baseline", str(baseline), "--update-baseline"]
    with Holder(baseline):
        assert main([*args, "--results", str(CHECK_BASELINE)]) == 2
        assert "being written" in one_error_line(capsys, "check")
    assert baseline.read_bytes() == before


def test_check_out_or_junit_onto_the_baseline_is_refused(tmp_path, monkeypatch, capsys) -> None:
    baseline = tmp_path / "b.jsonl"
    shutil.copy(CHECK_BASELINE, baseline)
    before = baseline.read_bytes()
    link = tmp_path / "link.jsonl"
    link.symlink_to(baseline)
    no_flying(monkeypatch)
    args = ["check", str(CHECK_STUDY), "--baseline", str(baseline)]
    for extra in (["--out", str(baseline)], ["--out", str(link)], ["--junit", str(link)]):
        assert main([*args, *extra]) == 2
        assert "same file" in one_error_line(capsys, "check")
    assert baseline.read_bytes() == before


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (
            ["check", "{study}", "--baseline", "{b}", "--results", "{b}", "--out", "{o}"],
            ["--results", "--out", "contradict"],
        ),
        (
            ["check", "{study}", "--baseline", "{b}", "--update-baseline", "--junit", "{o}"],
            ["--update-baseline", "--junit", "contradict"],
        ),
        (
            ["check", "{study}", "--baseline", "{b}", "--update-baseline", "--tolerance", "spl=1"],
            ["--update-baseline", "--tolerance", "contradict"],
        ),
        (
            ["check", "{study}", "--baseline", "{b}", "--junit", "{file}/j.xml"],
            ["--junit", "is a file, not a folder"],
        ),
        (["check", "{study}", "--baseline", "{b}", "--out", "{tmp}"], ["--out", "is a folder"]),
        (
            ["sweep", "{tiny}", "--logs", "--no-logs", "--out", "{o}"],
            ["--logs", "--no-logs", "contradict"],
        ),
        (
            ["view", "dead_end", "--no-block", "--timeout", "1", "--port", "0"],
            ["--no-block", "--timeout", "contradict"],
        ),
    ],
)
def test_contradictory_or_unusable_options_are_one_line(
    argv, words, tmp_path, monkeypatch, capsys
) -> None:
    (tmp_path / "file").write_text("a file")
    names = {
        "study": CHECK_STUDY,
        "b": CHECK_BASELINE,
        "o": tmp_path / "o.jsonl",
        "file": tmp_path / "file",
        "tmp": tmp_path,
        "tiny": tiny_study(tmp_path),
    }
    no_flying(monkeypatch)
    argv = [a.format(**names) for a in argv]
    assert main(argv) == 2
    line = one_error_line(capsys, argv[0])
    for word in words:
        assert word in line, (word, line)
    assert not (tmp_path / "o.jsonl").exists()


# --- nothing waits forever --------------------------------------------------------------------
def fifo(path: Path) -> Path:
    os.mkfifo(path)
    return path


def feed_eof(path: Path) -> Callable[[], None]:
    def unblock() -> None:
        fd = os.open(path, os.O_WRONLY | os.O_NONBLOCK)
        os.close(fd)

    return unblock


@pytest.mark.parametrize(
    ("name", "call"),
    [
        ("world.toml", lambda p: cgsim.load_world(p)),
        ("planner.toml", lambda p: cgsim.fly("dead_end", planner=p, log=None)),
        ("study.toml", lambda p: cgsim.sweep(p, out=p.with_name("r.jsonl"))),
        ("map.png", lambda p: cgsim.load_world(p, resolution=0.1, start=(1, 1), goal=(2, 2))),
        ("map.yaml", lambda p: cgsim.load_world(p, start=(1, 1), goal=(2, 2))),
        ("flight.mcap", lambda p: cgsim.read_log(p)),
        ("r.jsonl", lambda p: read_rows(p)),
    ],
)
def test_a_fifo_is_refused_before_it_is_opened(name, call, tmp_path) -> None:
    path = fifo(tmp_path / name)
    with pytest.raises(CgsimError, match="not a regular file"):
        within(30, lambda: call(path), feed_eof(path))


class NoRay:
    """Stands for the ``ray`` module: reaching ``init`` means nothing checked the address."""

    def init(self, **kwargs: Any) -> None:
        raise AssertionError(f"ray.init reached with {kwargs}")


@pytest.mark.parametrize("address", ["127.0.0.1:1", "ray://127.0.0.1:1", "nohost.invalid:6379"])
def test_a_ray_address_where_nothing_answers_fails_at_once(address) -> None:
    from cgsim.experiments.ray_connect import CONNECT_DEADLINE_S, connect

    # a hang guard only (generous for a loaded machine): how fast it fails is `cgsim bench`'s
    with pytest.raises(ConfigError, match=address.replace(".", r"\.")):
        within(CONNECT_DEADLINE_S + 120, lambda: connect(NoRay(), address), lambda: None)


def test_a_port_that_accepts_but_speaks_no_ray_times_out() -> None:
    pytest.importorskip("grpc")
    from cgsim.experiments.ray_connect import connect

    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen()
        address = f"127.0.0.1:{server.getsockname()[1]}"
        with pytest.raises(ConfigError, match="no Ray"):  # within its deadline, not never
            within(120, lambda: connect(NoRay(), address, deadline_s=1.0), lambda: None)


@pytest.mark.parametrize("address", ["", "garbage", "host:0", "host:99999", "http://host:80"])
def test_a_ray_address_that_is_none_is_refused_before_any_work(
    address, tmp_path, monkeypatch, capsys
) -> None:
    no_flying(monkeypatch)
    out = tmp_path / "r.jsonl"
    assert main(["sweep", str(tiny_study(tmp_path)), "--out", str(out), "--ray", address]) == 2
    assert "--ray" in one_error_line(capsys, "sweep")
    with pytest.raises(ConfigError, match="ray="):
        cgsim.sweep(tiny_study(tmp_path), out=out, ray=address)
    assert not out.exists()


def test_sweep_to_a_closed_ray_port_ends_in_one_line(tmp_path, capsys) -> None:
    pytest.importorskip("ray")
    out = tmp_path / "r.jsonl"
    argv = ["sweep", str(tiny_study(tmp_path)), "--out", str(out), "--ray", "127.0.0.1:1"]
    assert within(60, lambda: main([*argv, "--no-progress"]), lambda: None) == 2
    assert "127.0.0.1:1: nothing answers" in one_error_line(capsys, "sweep")
    with pytest.raises(ConfigError, match="127.0.0.1:1"):
        within(60, lambda: cgsim.sweep(tiny_study(tmp_path), out=out, ray="127.0.0.1:1"), print)


# --- full disks and limits --------------------------------------------------------------------
def limited(max_bytes: int) -> Callable[[], None]:
    return lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (max_bytes, max_bytes))


def cli(argv: list[str], cwd: Path, max_bytes: int) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "cgsim.cli", *argv],
        cwd=cwd,
        preexec_fn=limited(max_bytes),
        capture_output=True,
        text=True,
        timeout=240,
    )


def test_a_log_that_cannot_be_written_ends_the_flight_and_stays_recoverable(tmp_path) -> None:
    log = tmp_path / "flight.mcap"
    proc = cli(["fly", "dead_end", "--waypoints", ROUTE, "--log", str(log)], tmp_path, 300_000)
    err = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(err) == 1, proc.stderr
    assert "flight.mcap.part: writing failed" in err[0] and "cgsim log recover" in err[0]
    assert not log.exists()
    report = recover(tmp_path / "flight.mcap.part")
    assert report["messages_kept"] > 100  # measured 3137 of the flight's first 15 s
    assert len(read_log(log).states) > 10


def test_a_results_row_that_cannot_be_written_keeps_the_rows_before(tmp_path) -> None:
    out = tmp_path / "r.jsonl"
    writer = ResultsWriter(out)
    writer.append({"key": "a", "status": "ok", "outcome": "goal"})
    real = writer._file

    class Full:
        def write(self, text: str) -> int:
            real.write(text[:5])  # part of the line reaches the disk, then it is full
            real.flush()
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

        def __getattr__(self, name: str) -> Any:
            return getattr(real, name)

    writer._file = Full()
    with pytest.raises(CgsimError, match=r"r\.jsonl: writing failed: No space left on device"):
        writer.append({"key": "b", "status": "ok", "outcome": "goal"})
    writer.close()
    assert [r["key"] for r in read_rows(out)] == ["a"]
    assert out.read_bytes().endswith(b"\n")  # the part of a line is cut off


def small_log(path: Path, seconds: float = 5.0) -> Path:
    replay_events(McapRecorder(path), synthetic_events(SyntheticFlightConfig(duration_s=seconds)))
    return path


def test_log_recover_on_a_full_disk_names_the_file_and_leaves_no_tmp(tmp_path) -> None:
    part = tmp_path / "flight.mcap.part"
    small_log(tmp_path / "flight.mcap").rename(part)
    proc = cli(["log", "recover", str(part)], tmp_path, 100_000)
    err = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(err) == 1, proc.stderr
    assert "flight.mcap: writing failed" in err[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["flight.mcap.part"]


def tiny_checkpoint(path: Path) -> Path:
    from cgsim.predict.config import ModelConfig, PredictorConfig
    from cgsim.predict.diffusion import save_checkpoint
    from cgsim.predict.model import DenoiserUNet

    cfg = PredictorConfig(model=ModelConfig(base_channels=8))
    torch.manual_seed(0)
    save_checkpoint(path, DenoiserUNet(cfg.model), cfg, {})
    return path


def test_checksum_write_on_a_full_disk_names_the_sidecar(tmp_path, monkeypatch, capsys) -> None:
    import cgsim.locks

    path = tiny_checkpoint(tmp_path / "p.pt")

    def full(fd: int) -> None:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(cgsim.locks.os, "fsync", full)
    assert main(["predictor", "checksum", str(path), "--write"]) == 2
    line = one_error_line(capsys, "predictor")
    assert "p.pt.sha256: writing failed: No space left on device" in line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.pt"]


# --- readers say when what they read is damaged or partial ------------------------------------
def flipped(source: Path, at: float, out: Path) -> Path:
    data = bytearray(source.read_bytes())
    data[int(len(data) * at)] ^= 0xFF
    out.write_bytes(bytes(data))
    return out


def test_a_log_with_a_flipped_byte_never_reads_as_whole(tmp_path, capsys) -> None:
    good = small_log(tmp_path / "good.mcap")
    whole = read_log(good)
    partial = 0
    for at in (0.1, 0.3, 0.5, 0.7):
        bad = flipped(good, at, tmp_path / f"bad{at}.mcap")
        try:
            log = read_log(bad)
        except LogFormatError:
            continue
        same = len(log.states) == len(whole.states) and np.array_equal(
            log.states.pos_w, whole.states.pos_w
        )
        if same and log.recovered is None:
            continue  # the byte fell where nothing of the flight is (an index record)
        assert log.recovered is not None and log.recovered["partial"], at
        assert len(log.states) < len(whole.states)
        partial += 1
        assert log_info(bad)["complete"] is False
        assert main(["log", "info", str(bad)]) == 0
        first = capsys.readouterr().out.splitlines()[0]
        assert "DAMAGED" in first and "complete" not in first
    assert partial >= 2  # measured 4 of 4 on this log


def test_checksum_covers_the_stored_config(tmp_path, capsys) -> None:
    path = tiny_checkpoint(tmp_path / "p.pt")
    assert main(["predictor", "checksum", str(path)]) == 0
    assert json.loads(capsys.readouterr().out)["config_checksum"] is True
    blob = torch.load(path, weights_only=True)
    blob["config"]["sampler"]["steps"] = 1  # what a flight's predictions depend on
    torch.save(blob, path)
    assert main(["predictor", "checksum", str(path)]) == 2
    assert "stored config does not match" in one_error_line(capsys, "predictor")
    blob.pop("config_sha256")  # as a checkpoint written before the config had a checksum
    torch.save(blob, path)
    assert main(["predictor", "checksum", str(path)]) == 1
    captured = capsys.readouterr()
    assert json.loads(captured.out)["ok"] is False and "nothing covers" in captured.err
    assert main(["predictor", "checksum", str(path), "--write"]) == 0  # sealed: a sidecar


def test_checksum_refuses_a_sidecar_that_is_a_folder(tmp_path, capsys) -> None:
    path = tiny_checkpoint(tmp_path / "p.pt")
    (tmp_path / "p.pt.sha256").mkdir()
    for extra in ([], ["--write"]):
        assert main(["predictor", "checksum", str(path), *extra]) == 2
        assert "p.pt.sha256 is not a file" in one_error_line(capsys, "predictor")


def test_an_npz_named_npy_is_a_clear_error(tmp_path) -> None:
    path = tmp_path / "map.npy"
    with open(path, "wb") as f:
        np.savez(f, occupied=np.zeros((4, 4), bool))
    with pytest.raises(CgsimError, match=r"\.npz archive"):
        cgsim.load_world(path, resolution=0.1, start=(0.1, 0.1), goal=(0.3, 0.3))


@pytest.mark.parametrize("nested", ["a = " + "[" * 5000 + "]" * 5000, "a = " + "{b=" * 3000])
def test_a_toml_nested_thousands_deep_is_a_clear_error(nested, tmp_path) -> None:
    path = tmp_path / "deep.toml"
    path.write_text(nested + ("}" * 3000 if nested.startswith("a = {") else ""))
    with pytest.raises(ConfigError, match="nested too deep"):
        cgsim.load_world(path)


@pytest.mark.parametrize("name", ["a\0b", "", "../x", "/etc/x", "..", "a/../../b", "sub\\x"])
def test_no_study_name_sends_the_default_results_outside_logs_sweeps(name) -> None:
    path = default_results_path(name)
    assert path.parent == logs_dir() / "sweeps" and path.suffix == ".jsonl"
    assert "\0" not in str(path) and path.name not in (".jsonl", "..jsonl")


def test_a_study_named_like_a_path_keeps_its_results_under_logs(tmp_path, capsys) -> None:
    study = tmp_path / "named.toml"
    study.write_text(tiny_study(tmp_path).read_text().replace('"tiny"', '"../../escape"'))
    assert main(["sweep", str(study), "--dry-run"]) == 0
    out = Path(json.loads(capsys.readouterr().out)["out"])
    assert out.parent == logs_dir() / "sweeps"


def test_predictor_training_writes_under_the_current_folder(tmp_path, monkeypatch) -> None:
    from cgsim.predict.config import PredictorConfig
    from cgsim.predict.train import check_run, output_checkpoint

    monkeypatch.chdir(tmp_path)
    cfg = PredictorConfig()
    assert check_run(cfg, False, None) == tmp_path / "logs" / "predictor_train" / "last.pt"
    assert output_checkpoint(cfg) == tmp_path / "logs" / "predictor" / "predictor.pt"
    assert not (tmp_path / "logs").exists()  # checked, not made


def test_predictor_train_refuses_an_unusable_out_before_training(
    tmp_path, monkeypatch, capsys
) -> None:
    import cgsim.predict.train as train

    def no_data(*args, **kwargs):
        raise AssertionError("training started")

    monkeypatch.setattr(train, "build_tileset", no_data)
    (tmp_path / "file").write_text("")
    for out, words in ((tmp_path, "is a folder"), (tmp_path / "file" / "p.pt", "is a file")):
        assert main(["predictor", "train", "--out", str(out), "--steps", "1"]) == 2
        assert words in one_error_line(capsys, "predictor")


def test_default_log_names_of_flights_in_one_second_are_unique(tmp_path, monkeypatch) -> None:
    import datetime as dt

    import cgsim.run.flight as flight

    class Frozen(dt.datetime):
        @classmethod
        def now(cls, tz=None):
            return cls(2026, 1, 2, 3, 4, 5)

    monkeypatch.setattr(flight._dt, "datetime", Frozen)
    monkeypatch.setenv("CGSIM_LOGS", str(tmp_path))
    paths = [
        cgsim.fly("dead_end", goal=(5, 12), waypoints=[(5, 12)], log=True).log_path
        for _ in range(2)
    ]
    assert paths[0] != paths[1] and all(p is not None and p.is_file() for p in paths)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in paths if p)


def test_a_sweep_flies_again_over_stale_logs_without_error_rows(tmp_path) -> None:
    study = tiny_study(tmp_path, logs=True)
    out = tmp_path / "r.jsonl"
    argv = ["sweep", str(study), "--out", str(out), "--no-progress"]
    assert main(argv) == 0
    out.unlink()  # the results gone, the logs kept: the next sweep flies every episode again
    assert main(argv) == 0
    rows = read_rows(out)
    assert [r["status"] for r in rows] == ["ok", "ok"], [r.get("error") for r in rows]
    first = dict(rows[0], status="error", outcome=None, error={"type": "X", "message": "x"})
    with open(out, "a") as f:
        f.write(json.dumps(first) + "\n")
    assert main([*argv, "--retry-errors"]) == 0
    latest = {r["key"]: r["status"] for r in read_rows(out)}
    assert list(latest.values()) == ["ok", "ok"]


def test_a_logs_folder_that_is_a_file_is_refused_before_any_flight(
    tmp_path, monkeypatch, capsys
) -> None:
    no_flying(monkeypatch)
    study = tiny_study(tmp_path, logs=True)
    (tmp_path / "r_logs").write_text("not a folder")
    out = tmp_path / "r.jsonl"
    assert main(["sweep", str(study), "--out", str(out), "--no-progress"]) == 2
    assert "r_logs is a file, not a folder" in one_error_line(capsys, "sweep")
    with pytest.raises(ConfigError, match="r_logs is a file"):
        cgsim.sweep(study, out=out)
    assert not out.exists()


@pytest.mark.parametrize(
    ("call", "label"),
    [
        (lambda: arguments.seeds(bytearray(b"1"), "seeds="), "seeds="),
        (lambda: arguments.xy(("1", "2"), "start="), "start="),
        (lambda: arguments.xy((1.0, None), "goal="), "goal="),
        (lambda: arguments.xy((True, 2.0), "goal="), "goal="),
    ],
)
def test_bytes_text_and_bools_are_no_seeds_or_coordinates(call, label) -> None:
    with pytest.raises(ConfigError, match=label):
        call()


def test_a_loop_of_links_is_no_output_file(tmp_path) -> None:
    loop = tmp_path / "loop.xml"
    loop.symlink_to(tmp_path / "loop.xml")
    with pytest.raises(ConfigError, match="cannot be written"):
        arguments.output_file(loop, "--junit")
    assert loop.is_symlink()
