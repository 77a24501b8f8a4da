"""`cgsim fly` on bad and degenerate endpoints: a clear error, an early end, strict JSON.

Before: a start 0.05 m from the map edge flew and 'collided' at t = 0.002 s; an unreachable goal
flew the whole time limit and printed ``"shortest_path_m": Infinity``; an empty map's
``min_clearance_m`` was 999999.875; a start at the goal had SPL 0.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from cgsim.cli import main as cli_main

RES = 0.1


def _refuse(name: str):
    raise ValueError(f"non-standard JSON constant {name}")


def strict_loads(text: str):
    return json.loads(text, parse_constant=_refuse)


@pytest.fixture(scope="module")
def maps(tmp_path_factory):
    """4 m x 4 m maps at 0.1 m: open, and split by a wall along x = 2 m."""
    folder = tmp_path_factory.mktemp("maps")
    open_map = np.zeros((40, 40), bool)
    split = open_map.copy()
    split[:, 20] = True
    np.save(folder / "open.npy", open_map)
    np.save(folder / "split.npy", split)
    return folder


def _fly_json(capsys, *argv: str) -> dict:
    code = cli_main(["fly", *argv, "--resolution", str(RES), "--no-log", "--json"])
    out = capsys.readouterr().out.strip().splitlines()
    assert code == 0
    assert len(out) == 1
    return strict_loads(out[0])


def test_start_at_the_map_edge_is_a_one_line_error_exit_2(maps, tmp_path):
    log = tmp_path / "never.mcap"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "cgsim.cli",
            "fly",
            str(maps / "open.npy"),
            "--resolution",
            str(RES),
            "--start",
            "0.05,2",
            "--goal",
            "3,2",
            "--log",
            str(log),
            "--json",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("cgsim fly: error: ")
    assert "start (0.05, 2.00) m is 0.05 m from the nearest wall or the map edge" in lines[0]
    assert not log.exists()  # refused before the flight (and its log) began


def test_goal_against_a_wall_is_refused_for_scripted_flights_too(maps, capsys):
    code = cli_main(
        [
            "fly",
            str(maps / "split.npy"),
            "--resolution",
            str(RES),
            "--start",
            "1,2",
            "--goal",
            "1.9,2",
            "--waypoints",
            "1.9,2",
            "--no-log",
        ]
    )
    assert code == 2
    assert "goal (1.90, 2.00) m is 0.10 m" in capsys.readouterr().err


def test_unreachable_goal_ends_at_once_with_strict_json(maps, capsys):
    s = _fly_json(capsys, str(maps / "split.npy"), "--start", "1,2", "--goal", "3,2")
    assert s["outcome"] == "unreachable"
    assert s["success"] is False
    assert s["flight_time_s"] == 0.0
    assert s["path_length_m"] == 0.0
    assert s["n_replans"] == 0
    assert s["shortest_path_m"] is None
    assert s["shortest_path_reason"] == "unreachable"
    assert s["spl"] == 0.0
    assert s["min_clearance_m"] == pytest.approx(0.95)  # start cell centre (1.05) to the wall


def test_start_at_the_goal_succeeds_at_once_with_spl_one(maps, capsys):
    s = _fly_json(capsys, str(maps / "open.npy"), "--start", "1,2", "--goal", "1.1,2")
    assert s["outcome"] == "goal"
    assert s["success"] is True
    assert (s["path_length_m"], s["flight_time_s"], s["shortest_path_m"]) == (0.0, 0.0, 0.0)
    assert s["spl"] == 1.0
    assert s["shortest_path_reason"] is None


def test_min_clearance_on_a_map_without_obstacles_is_the_distance_to_the_edge(maps, capsys):
    s = _fly_json(
        capsys, str(maps / "open.npy"), "--start", "1,1", "--goal", "3,1", "--waypoints", "3,1"
    )
    assert s["outcome"] == "goal"
    # the path runs along y = 1 m (cell centre 1.05 m from the south edge); measured 1.05
    assert 0.9 <= s["min_clearance_m"] <= 1.05
    assert s["shortest_path_m"] == pytest.approx(2.0, abs=0.11)


def test_an_interrupted_flight_says_where_its_log_is(tmp_path, monkeypatch, capsys):
    """Ctrl-C mid-flight: exit 130, the unfinished log kept, and the message names it and the
    command that salvages it."""
    from cgsim.record import read_log
    from cgsim.run.recorder import NullRecorder

    class InterruptAfter(NullRecorder):
        """Raises KeyboardInterrupt at the 100th state, as a Ctrl-C in the loop would."""

        def __init__(self) -> None:
            self.states = 0

        def log_state(self, *args) -> None:
            self.states += 1
            if self.states == 100:
                raise KeyboardInterrupt

    # --progress adds this recorder to the flight's
    monkeypatch.setattr("cgsim.record.progress.ProgressRecorder", InterruptAfter)
    log = tmp_path / "run.mcap"
    assert cli_main(["fly", "dead_end", "--log", str(log), "--progress"]) == 130
    part = tmp_path / "run.mcap.part"
    err = capsys.readouterr().err
    assert f"the flight so far is in {part}" in err and f"cgsim log recover {part}" in err
    assert not log.exists() and part.exists()
    assert cli_main(["log", "recover", str(part)]) == 0
    assert read_log(log).duration_s > 0.5
