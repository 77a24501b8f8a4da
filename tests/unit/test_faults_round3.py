"""Nothing silent, no tracebacks, round three: rows a report cannot trust, JUnit XML that stays
well-formed, and baseline rows cut short.

Each test names a case of the fault matrix it closes. Results files are written here, a row at a
time, in the format a sweep worker writes, then one row is edited as a person or another tool
might; every command must refuse it in one line naming the file, the row's key and line, the
field and its value (exit 2), never average it in or raise.
"""

from __future__ import annotations

import copy
import json
import math
import shutil
import xml.etree.ElementTree as ET
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from support.rows import flown_row

from cgsim.cli import main
from cgsim.errors import ConfigError
from cgsim.experiments.check.baseline import read_baseline
from cgsim.experiments.check.compare import compare
from cgsim.experiments.check.config import CheckSettings
from cgsim.experiments.check.output import junit_xml, xml_text
from cgsim.experiments.check.run import CheckReport
from cgsim.experiments.report import write_report

ROOT = Path(__file__).resolve().parents[2]
CHECK_STUDY = ROOT / "docs" / "examples" / "check" / "study.toml"
CHECK_BASELINE = ROOT / "docs" / "examples" / "check" / "baseline.jsonl"


def good_rows() -> list[dict[str, Any]]:
    return [flown_row(planner, seed) for planner in ("cn", "cg") for seed in range(2)]


def results_file(path: Path, rows: list[dict[str, Any]]) -> Path:
    """JSONL with Python's own encoder (it writes NaN, as a tool other than cgsim may)."""
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))
    return path


def one_error_line(capsys, command: str) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"cgsim {command}: error:"), err
    return err[0]


def edit(path: tuple[str, ...], value: Any) -> Callable[[dict[str, Any]], None]:
    """Set ``row[path[0]][path[1]]... = value``."""

    def apply(row: dict[str, Any]) -> None:
        parent = row
        for key in path[:-1]:
            parent = parent[key]
        parent[path[-1]] = value

    return apply


# --- cgsim report refuses rows it cannot trust, naming them ---------------------------------------
UNTRUSTED = {
    "spl of 5": (edit(("summary", "spl"), 5), "'summary.spl' = 5"),
    "negative spl": (edit(("summary", "spl"), -0.1), "'summary.spl' = -0.1"),
    "negative path": (edit(("summary", "path_length_m"), -3.0), "'summary.path_length_m' = -3.0"),
    "NaN spl": (edit(("summary", "spl"), math.nan), "'summary.spl' = nan"),
    "infinite time": (edit(("summary", "flight_time_s"), math.inf), "'summary.flight_time_s'"),
    "m_acc above 1": (edit(("summary", "m_acc_unobserved"), 1.5), "'summary.m_acc_unobserved'"),
    "outcome banana": (edit(("outcome",), "banana"), "'outcome' = 'banana'"),
    "status done": (edit(("status",), "done"), "'status' = 'done'"),
    "success contradicts": (edit(("summary", "success"), False), "'summary.success' = False"),
    "ragged series": (
        edit(("series", "dist_to_goal_m"), [9.0, 8.0, 7.0]),
        "'series.dist_to_goal_m' has 3 values and 'series.t_s' 2 times",
    ),
    "time goes back": (edit(("series", "t_s"), [1.0, 0.0]), "'series.t_s' = [1.0, 0.0]"),
    "text in a series": (edit(("series", "n_eff"), [0.0, "x"]), "'series.n_eff'"),
    "series not a table": (edit(("series",), [1, 2]), "'series' = [1, 2]"),
    "ragged flown path": (edit(("flown_path_xy",), [[1.0, 2.0], [3.0]]), "'flown_path_xy'"),
    "world_spec text": (edit(("config", "world_spec"), "bogus"), "'config.world_spec' = 'bogus'"),
    "world_spec of another world": (
        edit(("config", "world_spec", "name"), "elsewhere"),
        "'config.world_spec.name' = 'elsewhere'",
    ),
    "family a dict": (edit(("config", "family"), {"a": 1}), "'config.family' = {'a': 1}"),
    "context as text": (
        edit(("config", "initial_context_fraction"), "0.2"),
        "'config.initial_context_fraction' = '0.2'",
    ),
    "context not a number": (
        edit(("config", "initial_context_fraction"), "abc"),
        "'config.initial_context_fraction' = 'abc'",
    ),
    "context above 1": (
        edit(("config", "initial_context_fraction"), 4.0),
        "'config.initial_context_fraction' = 4.0",
    ),
    "wall time as text": (edit(("wall_time_s",), "long"), "'wall_time_s' = 'long'"),
}


@pytest.mark.parametrize(("change", "named"), list(UNTRUSTED.values()), ids=list(UNTRUSTED))
def test_report_refuses_a_row_it_cannot_trust(change, named, tmp_path, capsys) -> None:
    rows = good_rows()
    change(rows[1])  # line 2
    path = results_file(tmp_path / "r.jsonl", rows)
    out = tmp_path / "report"
    for argv in (["report", str(path), "--out", str(out)], ["report", "--tables", str(path)]):
        assert main(argv) == 2
        line = one_error_line(capsys, "report")
        assert f"{path}: row {rows[1]['key']!r} (line 2): field " in line, line
        assert named in line, line
    assert not out.exists()  # refused before anything was written
    assert main(["table", "paired", str(path)]) == 2
    assert named in capsys.readouterr().err


def error_row(error: Any) -> dict[str, Any]:
    row = flown_row("ci", 0)
    row.update(status="error", outcome=None, summary=None, series=None, error=error)
    return row


@pytest.mark.parametrize(
    ("row", "named"),
    [
        (error_row("boom"), "'error' = 'boom'"),
        ({"key": ["a"], "status": "ok"}, "'key' = ['a']"),
        ({**flown_row("cn", 5), "config": "cn"}, "'config' = 'cn'"),
    ],
    ids=["error as text", "key a list", "config as text"],
)
def test_report_of_an_odd_row_names_it_without_a_traceback(row, named, tmp_path, capsys) -> None:
    path = results_file(tmp_path / "r.jsonl", [*good_rows(), row])
    assert main(["report", str(path), "--out", str(tmp_path / "report")]) == 2
    line = one_error_line(capsys, "report")
    assert str(path) in line and "line 5" in line and named in line, line


def pooled(rows: list[dict[str, Any]], field: str, value: Any) -> list[dict[str, Any]]:
    """``rows`` and a copy of each with ``config.<field> = value`` (and a key of its own)."""
    others = copy.deepcopy(rows)
    for row in others:
        row["key"] = row["key"].replace("0123abcd", "fedcba98")
        edit(("config", *field.split(".")), value)(row)
    return rows + others


@pytest.mark.parametrize(
    ("field", "value", "named"),
    [
        ("sensor", "planar_360_8m", "flights of 2 sensors ['planar_360', 'planar_360_8m']"),
        ("world_spec.time_limit_s", 60.0, "world 'small_dead_end' was flown with two different"),
        ("planner_sha256", "b" * 64, "planner 'cn' was flown with two different"),
    ],
    ids=["two sensors", "one world two specs", "one planner two configs"],
)
def test_report_refuses_to_pool_flights_of_two_setups(field, value, named, tmp_path, capsys):
    rows = good_rows()
    if field == "planner_sha256":
        for row in rows:
            row["config"]["planner_sha256"] = "a" * 64
    path = results_file(tmp_path / "r.jsonl", pooled(rows, field, value))
    for argv in (["report", str(path), "--out", str(tmp_path / "rep")], ["report", "--tables"]):
        assert main(argv if "--out" in argv else [*argv, str(path)]) == 2
        line = one_error_line(capsys, "report")
        assert line.startswith(f"cgsim report: error: {path}: ") and named in line, line
        assert "its own --out" in line  # says how to split them


def test_a_sound_file_is_reported_and_says_its_sensor(tmp_path) -> None:
    path = results_file(tmp_path / "r.jsonl", good_rows())
    md = write_report(path, tmp_path / "report")
    assert "sensor `planar_360`" in md.read_text()


def test_the_shipped_results_files_are_all_trusted() -> None:
    """Every committed results file passes the checks (docs/results.md is generated from them)."""
    from cgsim.experiments.row_checks import read_report_rows

    for path in sorted((ROOT / "docs" / "results").glob("*.jsonl")):
        assert read_report_rows(path)


# --- cgsim check reads rows the same way ------------------------------------------------------
def baseline_rows() -> tuple[str, list[dict[str, Any]]]:
    header, *rows = CHECK_BASELINE.read_text().splitlines()
    return header, [json.loads(r) for r in rows]


@pytest.mark.parametrize(
    ("change", "named"),
    [
        (edit(("config", "family"), {"a": 1}), "'config.family' = {'a': 1}"),
        (edit(("config", "initial_context_fraction"), "abc"), "fraction' = 'abc'"),
        (edit(("outcome",), "banana"), "'outcome' = 'banana'"),
        (edit(("summary", "spl"), 5), "'summary.spl' = 5"),
    ],
    ids=["family a dict", "context as text", "outcome banana", "spl of 5"],
)
def test_check_refuses_a_results_row_it_cannot_trust(change, named, tmp_path, capsys) -> None:
    _, rows = baseline_rows()
    change(rows[2])
    results = results_file(tmp_path / "r.jsonl", rows)
    argv = ["check", str(CHECK_STUDY), "--baseline", str(CHECK_BASELINE), "--results"]
    assert main([*argv, str(results)]) == 2
    line = one_error_line(capsys, "check")
    assert f"{results}: episode {rows[2]['key']!r} (line 3)" in line and named in line, line


# --- JUnit XML stays well-formed -------------------------------------------------------------
ODD_KEY = "small_dead_end|cn|seed=0\x01\x1b[31m|ic=0\x00|\ud800\ufffe"


def test_junit_escapes_what_xml_forbids() -> None:
    row = {
        "key": ODD_KEY,
        "config": {"family": "dead_end\x07", "planner": "cn", "initial_context_fraction": 0.0},
        "status": "ok",
        "outcome": "goal",
        "summary": {"path_length_m": 10.0, "spl": 0.9, "flight_time_s": 11.0},
    }
    slower = copy.deepcopy(row)
    slower["summary"]["path_length_m"] = 20.0
    settings = CheckSettings()
    report = CheckReport(
        "s\x02", Path("b"), None, settings, compare([row], [slower], settings), ["warn\x03"]
    )
    root = ET.fromstring(junit_xml(report))  # raised ParseError: not well-formed
    names = [case.get("name") for case in root.iter("testcase")]
    assert xml_text(ODD_KEY) in names
    assert "seed=0\\x01\\x1b[31m|ic=0\\x00|\\ud800\\ufffe" in xml_text(ODD_KEY)


def test_check_junit_of_keys_with_control_characters_parses(tmp_path, capsys) -> None:
    header, rows = baseline_rows()
    for row in rows:
        row["key"] += "\x01\x0b"
    baseline = tmp_path / "b.jsonl"
    baseline.write_text(header + "\n" + "".join(json.dumps(r) + "\n" for r in rows))
    results, junit = results_file(tmp_path / "r.jsonl", rows), tmp_path / "j.xml"
    argv = ["check", str(CHECK_STUDY), "--baseline", str(baseline), "--results", str(results)]
    assert main([*argv, "--junit", str(junit)]) == 0
    cases = ET.parse(junit).getroot().iter("testcase")
    assert sum(str(c.get("name")).endswith("\\x01\\x0b") for c in cases) == len(rows)
    assert "\x01" not in capsys.readouterr().out  # the table shows the escapes too


# --- a baseline row cut short is named, never dropped ------------------------------------------
def cut_last_row(text: str) -> str:
    return text.rstrip("\n")[:-40]


@pytest.mark.parametrize("header", [True, False], ids=["with header", "plain results file"])
def test_a_baseline_row_cut_short_is_an_error_naming_its_line(header, tmp_path, capsys) -> None:
    head, rows = baseline_rows()
    lines = ([head] if header else []) + [json.dumps(r) for r in rows]
    baseline = tmp_path / "b.jsonl"
    baseline.write_text(cut_last_row("\n".join(lines) + "\n"))
    with pytest.raises(ConfigError, match=f"line {len(lines)} is not a JSON results row"):
        read_baseline(baseline)
    results = results_file(tmp_path / "r.jsonl", rows)
    argv = ["check", str(CHECK_STUDY), "--baseline", str(baseline), "--results", str(results)]
    assert main(argv) == 2  # was 0, with the cut episode "new"
    assert f"{baseline}: line {len(lines)}" in one_error_line(capsys, "check")


def test_an_unfinished_last_results_row_is_said(tmp_path, capsys) -> None:
    _, rows = baseline_rows()
    results = tmp_path / "r.jsonl"
    results.write_text(cut_last_row("".join(json.dumps(r) + "\n" for r in rows)))
    argv = ["check", str(CHECK_STUDY), "--baseline", str(CHECK_BASELINE), "--results"]
    assert main([*argv, str(results)]) == 1  # the cut episode is missing: a regression
    err = capsys.readouterr().err
    assert f"{results}: line {len(rows)} is an unfinished row" in err, err


def test_update_baseline_from_results_with_an_unfinished_row_says_so(tmp_path, capsys) -> None:
    _, rows = baseline_rows()
    results = tmp_path / "r.jsonl"
    results.write_text(cut_last_row("".join(json.dumps(r) + "\n" for r in rows)))
    baseline = tmp_path / "b.jsonl"
    shutil.copy(CHECK_BASELINE, baseline)
    argv = ["check", str(CHECK_STUDY), "--baseline", str(baseline), "--update-baseline"]
    assert main([*argv, "--results", str(results)]) == 0
    assert f"line {len(rows)} is an unfinished row" in capsys.readouterr().err
    assert len(read_baseline(baseline).rows) == len(rows) - 1


def test_a_report_says_which_unfinished_last_line_it_left_out(tmp_path, capsys) -> None:
    path = results_file(tmp_path / "r.jsonl", good_rows())
    with open(path, "a") as f:
        f.write('{"key": "small_dead_end|cn|seed=9')  # a sweep's write, cut off
    said = f"{path}: line 5 is an unfinished row"
    out = tmp_path / "report"
    assert main(["report", str(path), "--out", str(out), "--format", "png", "--dpi", "30"]) == 0
    assert said in (out / "report.md").read_text() and said in capsys.readouterr().err
    assert main(["report", "--tables", str(path)]) == 0
    page, err = capsys.readouterr()
    assert said in page and said in err


def test_a_table_says_which_unfinished_last_line_it_left_out(tmp_path, capsys) -> None:
    path = results_file(tmp_path / "r.jsonl", good_rows())
    with open(path, "a") as f:
        f.write('{"key": "small_dead_end|cn|seed=9')
    assert main(["table", "paired", str(path)]) == 0
    err = capsys.readouterr().err
    assert f"cgsim table paired: warning: {path}: line 5 is an unfinished row" in err, err
