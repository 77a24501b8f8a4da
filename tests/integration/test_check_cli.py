"""`cgsim check` end to end: a real tiny study flown once, its own rows and edited copies.

Three `cn` flights (two small worlds reaching the goal in ~10 s, one with a 2 s limit that cannot
reach it: a real timeout) are flown once for the module by `--update-baseline --out`; the tests
compare those rows with edited copies of the baseline (a few seconds each), and one flies the
study again to show the verdict is the same.
"""

from __future__ import annotations

import json
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from support.worlds import inline_worlds, small_dead_end, small_forest

from cgsim.cli import main
from cgsim.experiments.check.baseline import HEADER_KEY, planner_sha256

pytestmark = pytest.mark.slow

WORLDS = inline_worlds(
    {
        "small_dead_end": small_dead_end("worlds."),
        "small_forest": small_forest("worlds."),
        "small_forest_hurried": small_forest("worlds.", time_limit_s=2.0),
    }
)
STUDY = 'name = "check_tiny"\nplanners = ["cn"]\nseeds = [0]\ntime_limit_s = 30\n' + WORLDS
HURRIED = "small_forest_hurried|cn|"


@pytest.fixture(scope="module")
def flown(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("check")
    study = root / "study.toml"
    study.write_text(STUDY)
    baseline, rows = root / "baseline.jsonl", root / "rows.jsonl"
    args = ["check", str(study), "--baseline", str(baseline), "--update-baseline"]
    assert main([*args, "--out", str(rows)]) == 0
    return {"root": root, "study": study, "baseline": baseline, "rows": rows}


def read_jsonl(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def edited_baseline(flown: dict[str, Path], name: str, edit) -> Path:
    """A copy of the baseline with ``edit(row)`` applied to every row (header unchanged)."""
    header, *rows = read_jsonl(flown["baseline"])
    path = flown["root"] / name
    kept = [r for r in rows if edit(r) is not False]
    path.write_text("\n".join(json.dumps(r) for r in [header, *kept]) + "\n")
    return path


def check(capsys, flown: dict[str, Path], *extra: str, baseline: Path | None = None):
    """Run `cgsim check` on the flown rows; (exit code, stdout, stderr)."""
    args = ["check", str(flown["study"]), "--baseline", str(baseline or flown["baseline"])]
    code = main([*args, "--results", str(flown["rows"]), *extra])
    out, err = capsys.readouterr()
    return code, out, err


def successes(flown: dict[str, Path]) -> list[str]:
    keys = [r["key"] for r in read_jsonl(flown["rows"]) if r["outcome"] == "goal"]
    assert len(keys) >= 1, "no flight of the tiny study reached the goal"
    return keys


def test_baseline_records_version_hashes_and_rows(flown) -> None:
    header, *rows = read_jsonl(flown["baseline"])
    assert header[HEADER_KEY] == 1 and header["study"] == "check_tiny"
    assert header["planners"] == {"cn": planner_sha256("cn")}
    assert list(header["predictor_checkpoints"]) == ["models/predictor/predictor.pt"]
    assert [r["key"] for r in rows] == sorted(r["key"] for r in read_jsonl(flown["rows"]))
    (hurried,) = [r for r in rows if r["key"].startswith(HURRIED)]
    assert hurried["outcome"] == "timeout"  # 2 s cannot cover 9.9 m


def test_own_results_are_all_unchanged(capsys, flown) -> None:
    code, out, err = check(capsys, flown, "--json")
    assert code == 0 and err == ""
    data = json.loads(out)
    assert data["verdict"] == "pass" and data["counts"]["unchanged"] == 3
    assert {e["verdict"] for e in data["episodes"]} == {"unchanged"}
    assert {a["verdict"] for a in data["aggregates"]} <= {"unchanged", "no data"}


def test_flying_again_gives_the_same_verdict(capsys, flown) -> None:
    junit = flown["root"] / "junit_again.xml"
    args = ["check", str(flown["study"]), "--baseline", str(flown["baseline"])]
    code = main([*args, "--junit", str(junit)])
    out, _ = capsys.readouterr()
    assert code == 0, out
    assert out.splitlines()[-1] == "PASS: episodes 3 unchanged; no group metric worse"
    root = ET.parse(junit).getroot()
    assert root.get("failures") == "0" and root.get("tests") == str(3 + 2 * 4)


def test_shorter_baseline_paths_fail_naming_episodes_and_groups(capsys, flown) -> None:
    def shorter(row: dict) -> None:
        row["summary"]["path_length_m"] = round(0.8 * row["summary"]["path_length_m"], 4)

    baseline = edited_baseline(flown, "shorter.jsonl", shorter)
    junit = flown["root"] / "junit_shorter.xml"
    code, out, _ = check(capsys, flown, "--junit", str(junit), baseline=baseline)
    assert code == 1
    regressions = out[out.index("\nregressions\n") :]
    for key in successes(flown):
        assert f"episode {key}: path_length_m" in regressions
    won = set(successes(flown))
    for family in {r["config"]["family"] for r in read_jsonl(flown["rows"]) if r["key"] in won}:
        assert f"group {family}|ic=0|cn|path_length_m: mean" in regressions
    assert HURRIED not in regressions  # a timeout has no path length to compare
    failed = {
        c.get("name")
        for c in ET.parse(junit).getroot().iter("testcase")
        if c.find("failure") is not None
    }
    assert set(successes(flown)) <= failed and "path_length_m" in failed
    # the same inputs give the same verdict, to the last digit (the bootstrap is seeded)
    first = check(capsys, flown, "--json", baseline=baseline)
    assert first == check(capsys, flown, "--json", baseline=baseline)
    # and the real command line exits 1 too
    cmd = [sys.executable, "-m", "cgsim.cli", "check", str(flown["study"])]
    cmd += ["--baseline", str(baseline), "--results", str(flown["rows"])]
    assert subprocess.run(cmd, capture_output=True, timeout=120).returncode == 1


def test_one_more_success_in_the_baseline_fails(capsys, flown) -> None:
    def succeeded(row: dict) -> None:
        if row["key"].startswith(HURRIED):
            row["outcome"] = row["summary"]["outcome"] = "goal"
            row["summary"]["success"] = True

    baseline = edited_baseline(flown, "one_more.jsonl", succeeded)
    code, out, _ = check(capsys, flown, baseline=baseline)
    assert code == 1
    (line,) = [s for s in out.splitlines() if s.startswith(f"  episode {HURRIED}")]
    assert line.endswith("success lost: goal -> timeout")
    assert "  group forest|ic=0|cn|success_rate: mean 1.000 -> 0.500 over 2 pair(s)" in out


def test_study_tolerances_and_the_option_over_them(capsys, flown) -> None:
    def shorter(row: dict) -> None:
        row["summary"]["path_length_m"] = round(0.8 * row["summary"]["path_length_m"], 4)

    baseline = edited_baseline(flown, "shorter_tol.jsonl", shorter)
    lenient = flown["root"] / "lenient.toml"
    lenient.write_text(STUDY + '\n[check.tolerance]\npath_length_m = "30%"\n')
    args = ["check", str(lenient), "--baseline", str(baseline), "--results", str(flown["rows"])]
    assert main(args) == 0  # paths 25 % longer than the edited baseline: within 30 %
    assert main([*args, "--tolerance", "path_length_m=5%"]) == 1
    assert main([*args, "--tolerance", "path_length_m=10"]) == 0  # 10 m, absolute
    capsys.readouterr()


def test_episodes_in_one_file_only_are_reported(capsys, flown) -> None:
    header, *rows = read_jsonl(flown["baseline"])
    ghost = json.loads(json.dumps(rows[0]))
    ghost["key"] = ghost["key"].replace("seed=0", "seed=9")
    path = flown["root"] / "ghost.jsonl"
    path.write_text("\n".join(json.dumps(r) for r in [header, *rows[1:], ghost]) + "\n")
    code, out, _ = check(capsys, flown, "--json", baseline=path)
    data = json.loads(out)
    verdicts = {e["key"]: e["verdict"] for e in data["episodes"]}
    assert verdicts[ghost["key"]] == "missing" and verdicts[rows[0]["key"]] == "new"
    assert data["counts"] == {"unchanged": 2, "better": 0, "worse": 0, "missing": 1, "new": 1}
    assert code == 1  # an episode of the baseline that was not flown cannot pass


def test_changed_provenance_warns_and_still_compares(capsys, flown) -> None:
    header, *rows = read_jsonl(flown["baseline"])
    header["cgsim_version"] = "0.0.0"
    header["planners"]["cn"] = "0" * 64
    header["predictor_checkpoints"] = {k: "1" * 64 for k in header["predictor_checkpoints"]}
    path = flown["root"] / "old_header.jsonl"
    path.write_text("\n".join(json.dumps(r) for r in [header, *rows]) + "\n")
    code, _, err = check(capsys, flown, baseline=path)
    assert code == 0
    warnings = err.splitlines()
    assert len(warnings) == 3 and all(w.startswith("cgsim check: warning: ") for w in warnings)
    assert "cgsim 0.0.0" in warnings[0] and "planner 'cn'" in warnings[1]
    assert "comparing across a changed checkpoint" in warnings[2]


@pytest.mark.parametrize(
    ("extra", "named"),
    [
        (["--tolerance", "path_length_m=lots"], "'lots'"),
        (["--tolerance", "speed=1"], "'speed'"),
        (["--baseline", "{root}/none.jsonl"], "none.jsonl: no baseline file"),
        (["--baseline", "{root}/study.toml"], "study.toml: line 1"),
        (["--results", "{root}/none.jsonl"], "none.jsonl: no such results file"),
        (["--results", "{root}/bad_rows.jsonl"], "'summary.spl' = 'high'"),
        (["--study", "{root}/bad_check.toml"], "check.tolerance.spl"),
        (["--study", "no_such_study"], "unknown study 'no_such_study'"),
        (["--workers", "0"], "--workers"),
    ],
)
def test_bad_input_exits_2_with_one_line(capsys, flown, extra: list[str], named: str) -> None:
    root = flown["root"]
    (root / "bad_check.toml").write_text(STUDY + "\n[check.tolerance]\nspl = -1\n")
    bad = read_jsonl(flown["rows"])
    bad[0]["summary"]["spl"] = "high"
    (root / "bad_rows.jsonl").write_text("\n".join(json.dumps(r) for r in bad) + "\n")
    options = {"--study": str(flown["study"]), "--baseline": str(flown["baseline"])}
    rest = []
    for flag, value in zip(extra[::2], extra[1::2], strict=True):
        value = value.format(root=root)
        if flag in options:
            options[flag] = value
        else:
            rest += [flag, value]
    args = ["check", options["--study"], "--baseline", options["--baseline"], *rest]
    if "--results" not in rest and "--workers" not in rest:
        args += ["--results", str(flown["rows"])]  # nothing is flown for a bad input
    code = main(args)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and err[0].startswith("cgsim check: error: ") and named in err[0], err
