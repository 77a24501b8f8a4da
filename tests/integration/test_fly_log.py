"""A real planner flight (oracle on dead_end, ~20 s flown) written to MCAP and read back; the
`cgsim fly` log options; a `cgsim fly` child SIGKILLed mid-flight and its log recovered."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys

import numpy as np
import pytest
from mcap.reader import make_reader

from cgsim.cli import main as cli_main
from cgsim.planning.config import config_from_dict, load_planner_config
from cgsim.record import format as F
from cgsim.record import read_log, recover
from cgsim.run.flight import FlightRequest
from cgsim.world.presets import load_world

pytestmark = pytest.mark.slow

FLIGHT = FlightRequest(world="dead_end", planner="oracle")  # the `flight` fixture (conftest)


def test_schema_names_are_foxglove(flight):
    path = flight.path
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    schema_of = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
    assert schema_of == {
        "/drone/pose": "foxglove.PoseInFrame",
        "/tf": "foxglove.FrameTransforms",
        "/drone/setpoint": "foxglove.PoseInFrame",
        "/drone/telemetry": "cgsim.Telemetry",
        "/scan": "foxglove.LaserScan",
        "/map/true_map": "foxglove.Grid",
        "/map/context": "foxglove.Grid",
        "/plan": "foxglove.SceneUpdate",
        "/metrics": "cgsim.Metrics",
        "/log": "foxglove.Log",
        "/world/obstacles": "foxglove.SceneUpdate",
        "/drone/model": "foxglove.SceneUpdate",
    }


def test_message_counts_match_the_flight(flight):
    path, result, log = flight.path, flight.result, flight.log
    assert result.outcome.value == "goal" and result.flight_time_s > 15.0  # measured 20.4 s
    with path.open("rb") as f:
        stats = make_reader(f).get_summary()
    counts = {
        stats.channels[cid].topic: n for cid, n in stats.statistics.channel_message_counts.items()
    }
    assert counts["/plan"] == len(log.plans) == result.n_replans  # measured 204: 10 Hz
    # the sensor scans at 10 Hz, the log keeps one scan per scan_period_s = 0.2 s
    assert counts["/scan"] == len(log.scans) == (len(result.series.t_s) + 1) // 2
    # the loop logs a state at 50 Hz and keeps a flown point one physics step after each
    assert len(result.flown_path_w) == len(log.states) + 1
    for topic in ("/drone/pose", "/tf", "/drone/setpoint", "/drone/telemetry"):
        assert counts[topic] == len(log.states), topic
    rate_hz = 1.0 / np.median(np.diff(log.states.t_s))
    assert rate_hz == pytest.approx(50.0, rel=0.01)
    assert log.states.t_s[-1] == pytest.approx(result.flight_time_s, abs=0.03)
    # each plan stores the 16 heaviest of the oracle's L samples, and all L weights
    plan = log.plans[len(log.plans) // 2]
    assert plan.samples_w.shape[0] == 16 and plan.samples_w.shape[1:] == (30, 3)
    assert len(plan.weights) == 100 and plan.weights.sum() == pytest.approx(1.0, abs=1e-9)
    np.testing.assert_allclose(np.linalg.norm(log.states.quat_wxyz, axis=1), 1.0, atol=1e-9)


def test_log_times_are_monotonic(flight):
    path = flight.path
    with path.open("rb") as f:
        times = [m.log_time for _, _, m in make_reader(f).iter_messages(log_time_order=False)]
    assert len(times) > 4000  # measured 4,707
    assert np.all(np.diff(times) >= 0)  # file order is time order: the loop writes in step order


def test_metadata_reproduces_the_run(flight):
    result, log = flight.result, flight.log
    assert config_from_dict(log.meta["planner_config"]) == load_planner_config("oracle")
    world = load_world("dead_end")
    assert log.meta["world"] == "dead_end" and log.meta["planner"] == "oracle"
    assert log.meta["seed"] == 0 and log.meta["episode"]["seed"] == 0
    assert log.meta["start_xy"] == list(world.start_xy)
    assert log.meta["goal_xy"] == list(world.goal_xy)
    np.testing.assert_array_equal(log.world_map.occupied, world.map.occupied)
    assert log.world_map.resolution_m == world.map.resolution_m
    assert log.obstacle_height_m == world.obstacle_height_m
    assert re.fullmatch(r"[0-9a-f]{40}(-dirty)?|unknown", log.meta["git_revision"])
    assert log.meta["format_version"] == F.FORMAT_VERSION
    assert log.summary["n_replans"] == result.n_replans
    assert log.summary["outcome"] == "goal"


def test_fly_cli_default_log_path_and_no_log(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("CGSIM_LOGS", str(tmp_path / "logs"))
    assert cli_main(["fly", "dead_end", "--planner", "oracle", "--seed", "2", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    logs = list((tmp_path / "logs").iterdir())
    assert [str(p) for p in logs] == [summary["log"]]
    assert re.fullmatch(r"\d{8}-\d{6}_dead_end_oracle_2\.mcap", logs[0].name)

    assert cli_main(["log", "info", str(logs[0])]) == 0
    info = capsys.readouterr().out
    assert "complete" in info and "foxglove.SceneUpdate" in info and "planner: oracle" in info
    assert "sensor: planar_360\n" in info  # the flight's sensor preset, from its metadata

    assert cli_main(["fly", "dead_end", "--planner", "oracle", "--no-log", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert "log" not in summary
    assert list((tmp_path / "logs").iterdir()) == logs  # nothing new


KILL_AT_S = 8.0


def test_sigkilled_fly_recovers_with_at_most_one_second_lost(tmp_path):
    path = tmp_path / "killed.mcap"
    cmd = [sys.executable, "-c", "from cgsim.cli import main; raise SystemExit(main())"]
    args = ["fly", "dead_end", "--planner", "oracle", "--log", str(path), "--progress"]
    child = subprocess.Popen(cmd + args, stderr=subprocess.PIPE, text=True)
    last_t = 0.0
    try:
        for line in child.stderr:
            if line.startswith("t "):
                last_t = float(line.split()[1])
                if last_t >= KILL_AT_S:
                    os.kill(child.pid, signal.SIGKILL)
                    break
    finally:
        child.kill()
        child.wait(timeout=60)
    assert child.returncode == -signal.SIGKILL and last_t >= KILL_AT_S
    part = tmp_path / "killed.mcap.part"
    assert part.exists() and not path.exists()
    report = recover(part)
    log = read_log(report["out"])
    # flushes every 0.5 s of log time: measured 0.0 s behind the last progress line (3 runs);
    # the first message is at the flight's t = 0 (log times are wall clock: compare differences)
    assert report["last_log_time_s"] - report["first_log_time_s"] >= last_t - 1.0
    assert log.states.t_s[-1] >= last_t - 1.0
    assert len(log.plans) >= (last_t - 1.0) * 10  # replans at 10 Hz
    assert log.meta["planner"] == "oracle" and log.summary is None
