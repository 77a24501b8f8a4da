"""Nothing recorded is destroyed: an earlier run's unfinished log is kept, one writer per log or
results file (a lock the OS drops when its holder dies), a resumed sweep keeps complete rows.

The other writer is a real second process holding the real lock; killing it with SIGKILL
checks that a crashed holder's lock file blocks nobody.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from cgsim.cli import main
from cgsim.errors import FileBusyError
from cgsim.experiments import runner
from cgsim.experiments.config import load_sweep_config
from cgsim.experiments.results import ResultsWriter, done_keys, read_rows
from cgsim.experiments.runner import SweepOptions, run_sweep
from cgsim.locks import WriterLock, lock_path_for
from cgsim.record import McapRecorder, read_log, recover
from cgsim.record.synthetic import SyntheticFlightConfig, replay_events, synthetic_events

pytestmark = pytest.mark.timeout(180)  # a regression would hang on a lock: fail instead

ROUTE = "4,16.3;12,16.3;18,16;21,12"  # README's scripted flight round the dead end
HOLDER = textwrap.dedent(
    """
    import sys
    kind, path = sys.argv[1], sys.argv[2]
    if kind == "log":
        from cgsim.record import McapRecorder
        writer = McapRecorder(path)
        writer.claim()
    else:
        from cgsim.experiments.results import ResultsWriter
        writer = ResultsWriter(path)
    print("holding", flush=True)
    sys.stdin.read()  # until the test closes stdin or kills us
    """
)


def short_log(path: Path) -> None:
    replay_events(McapRecorder(path), synthetic_events(SyntheticFlightConfig(duration_s=1.0)))


class Holder:
    """Another process that holds the lock of a log ("log") or results file ("results")."""

    def __init__(self, kind: str, path: Path):
        self.proc = subprocess.Popen(
            [sys.executable, "-c", HOLDER, kind, str(path)],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )
        assert self.proc.stdout is not None
        assert self.proc.stdout.readline().strip() == "holding"

    def kill(self) -> None:
        os.kill(self.proc.pid, signal.SIGKILL)
        self.proc.wait(timeout=30)

    def __enter__(self) -> Holder:
        return self

    def __exit__(self, *exc: object) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=30)


# --- logs -----------------------------------------------------------------------------------
def test_an_unfinished_part_is_kept_aside_and_stays_recoverable(tmp_path, capsys) -> None:
    path = tmp_path / "flight.mcap"
    short_log(tmp_path / "whole.mcap")
    data = (tmp_path / "whole.mcap").read_bytes()
    part = tmp_path / "flight.mcap.part"
    part.write_bytes(data[: len(data) * 2 // 3])  # a writer killed two thirds in
    short_log(path)  # the same command again
    kept = sorted(tmp_path.glob("flight.unfinished-*.mcap.part"))
    assert len(kept) == 1 and kept[0].read_bytes() == data[: len(data) * 2 // 3]
    assert not part.exists() and read_log(path).summary  # the new log is whole
    assert f"kept as {kept[0]}" in capsys.readouterr().err
    report = recover(kept[0])
    assert report["out"].endswith(".mcap") and report["messages_kept"] > 0
    assert not lock_path_for(path).exists()  # a clean close leaves no lock file


def test_a_second_part_is_kept_under_another_name(tmp_path) -> None:
    path = tmp_path / "f.mcap"
    for content in (b"first", b"second"):
        (tmp_path / "f.mcap.part").write_bytes(content)
        os.utime(tmp_path / "f.mcap.part", (1_700_000_000, 1_700_000_000))  # same stamp
        recorder = McapRecorder(path)
        recorder.claim()
        recorder.release()
    kept = sorted(p.read_bytes() for p in tmp_path.glob("f.unfinished-*.mcap.part"))
    assert kept == [b"first", b"second"]


def test_cli_rerun_of_a_killed_flight_keeps_its_part(tmp_path, capsys) -> None:
    log = tmp_path / "flight.mcap"
    (tmp_path / "flight.mcap.part").write_bytes(b"an unfinished log")
    argv = ["fly", "dead_end", "--waypoints", ROUTE, "--log", str(log), "--json"]
    assert main(argv) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["outcome"] == "goal" and read_log(log).summary
    (kept,) = tmp_path.glob("flight.unfinished-*.mcap.part")
    assert kept.read_bytes() == b"an unfinished log" and str(kept) in captured.err


def test_a_second_writer_of_a_log_fails_at_once(tmp_path, capsys) -> None:
    log = tmp_path / "flight.mcap"
    with Holder("log", log) as other:
        with pytest.raises(FileBusyError) as info:
            McapRecorder(log).claim()
        assert str(log) in str(info.value) and f"process {other.proc.pid}" in str(info.value)
        argv = ["fly", "dead_end", "--waypoints", ROUTE, "--log", str(log)]
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "is being written by process" in err[0]
        assert not log.exists()  # nothing half-written by the refused flight
        other.kill()  # a crash: its lock file stays on disk ...
        assert lock_path_for(log).exists()
        assert main([*argv, "--json"]) == 0  # ... and blocks nobody
    assert read_log(log).summary and not lock_path_for(log).exists()


def test_writer_lock_is_exclusive_reentrant_safe_and_cleans_up(tmp_path) -> None:
    target = tmp_path / "sub" / "out.jsonl"
    first = WriterLock(target, "results file").acquire()
    with pytest.raises(FileBusyError, match="out.jsonl is being written by process"):
        WriterLock(target).acquire()  # a second open file description: flock conflicts
    first.acquire()  # held already: a no-op
    first.release()
    first.release()
    assert not lock_path_for(target).exists()
    with WriterLock(target) as again:
        assert again.held
    assert not lock_path_for(target).exists()


# --- sweeps ---------------------------------------------------------------------------------
def test_a_second_sweep_on_one_results_file_fails_before_any_work(
    tmp_path, monkeypatch, capsys
) -> None:
    out = tmp_path / "smoke.jsonl"

    def no_planning(*args, **kwargs):
        raise AssertionError("the refused sweep planned its episodes")

    with Holder("results", out) as other:
        monkeypatch.setattr(runner, "plan_episodes", no_planning)
        with pytest.raises(FileBusyError, match="being written by process"):
            run_sweep(load_sweep_config("smoke"), SweepOptions(out=out, progress=False))
        assert main(["sweep", "smoke", "--out", str(out), "--no-progress"]) == 2
        assert "results file" in capsys.readouterr().err
        other.kill()
    monkeypatch.undo()
    summary = run_sweep(
        load_sweep_config("smoke"), SweepOptions(out=out, max_episodes=0, progress=False)
    )
    assert summary.ran == 0 and not lock_path_for(out).exists()


def row(key: str) -> dict:
    return {"key": key, "status": "ok", "outcome": "goal"}


def test_a_complete_last_row_without_newline_is_kept(tmp_path, capsys) -> None:
    path = tmp_path / "r.jsonl"
    path.write_text(json.dumps(row("a")) + "\n" + json.dumps(row("b")))  # no final newline
    assert done_keys(path) == {"a", "b"}
    with ResultsWriter(path) as writer:
        assert done_keys(path) == {"a", "b"}  # resume skips it: it must stay in the file
        writer.append(row("c"))
    assert [r["key"] for r in read_rows(path)] == ["a", "b", "c"]
    assert path.read_text().endswith("\n") and capsys.readouterr().err == ""


def test_a_truncated_last_row_is_dropped_with_a_warning(tmp_path, capsys) -> None:
    path = tmp_path / "r.jsonl"
    path.write_text(json.dumps(row("a")) + "\n" + '{"key": "b", "stat')
    assert done_keys(path) == {"a"}  # b is flown again
    with ResultsWriter(path) as writer:
        writer.append(row("b"))
    assert [r["key"] for r in read_rows(path)] == ["a", "b"]
    err = capsys.readouterr().err
    assert "dropped an unfinished last line" in err and str(path) in err


TINY_STUDY = """
name = "tiny"
description = "two half-second cn flights"
planners = ["cn"]
seeds = 2

[[worlds]]
preset = "dead_end"
time_limit_s = 0.5
"""


def test_sweep_resume_keeps_the_row_without_newline(tmp_path) -> None:
    study = tmp_path / "tiny.toml"
    study.write_text(TINY_STUDY)
    out = tmp_path / "tiny.jsonl"
    first = run_sweep(
        load_sweep_config(study), SweepOptions(out=out, max_episodes=1, progress=False)
    )
    assert first.ran == 1
    out.write_bytes(out.read_bytes().rstrip(b"\n"))  # as if the newline never reached disk
    again = run_sweep(load_sweep_config(study), SweepOptions(out=out, progress=False))
    assert (again.skipped, again.ran) == (1, 1)  # the kept row is not flown again
    keys = [r["key"] for r in read_rows(out)]
    assert len(keys) == 2 == len(set(keys)) and out.read_bytes().endswith(b"\n")
