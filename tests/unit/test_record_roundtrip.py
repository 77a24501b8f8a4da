"""Write a synthetic flight at the loop's rates, read it back: schemas, counts, times, values."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest
from mcap.reader import make_reader

from cgsim.record import McapRecorder, RecorderConfig, read_log
from cgsim.record import format as F
from cgsim.record.synthetic import SyntheticFlightConfig, replay_events, synthetic_events

CFG = SyntheticFlightConfig(duration_s=6.0, seed=3)
FLIGHT = CFG  # the `flight` fixture (conftest): this flight replayed into a log


def _calls(events, name):
    return [args for n, args in events if n == name]


def test_file_is_renamed_on_close(flight):
    path = flight.path
    assert path.exists()
    assert not path.with_name(path.name + ".part").exists()


def test_foxglove_schema_names(flight):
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
        "/map/predicted": "foxglove.Grid",
        "/plan": "foxglove.SceneUpdate",
        "/metrics": "cgsim.Metrics",
        "/log": "foxglove.Log",
        "/world/obstacles": "foxglove.SceneUpdate",
        "/drone/model": "foxglove.SceneUpdate",
    }


def test_message_counts_match_calls(flight):
    path, events, log = flight.path, flight.events, flight.log
    n_state = len(_calls(events, "log_state"))
    assert n_state == 601  # 6 s at 100 Hz, both ends
    grids = Counter(args[1] for args in _calls(events, "log_grid"))
    with path.open("rb") as f:
        stats = make_reader(f).get_summary()
    counts = {
        c.topic: stats.statistics.channel_message_counts[c.id] for c in stats.channels.values()
    }
    assert counts["/drone/pose"] == counts["/tf"] == counts["/drone/telemetry"] == n_state
    # scans are kept at scan_period_s = 0.2 s: every other one of the 10 Hz calls
    assert len(_calls(events, "log_scan")) == 61 and counts["/scan"] == 31
    assert counts["/plan"] == len(_calls(events, "log_plan")) == 61
    assert counts["/map/context"] == grids["context"] == 13
    assert counts["/map/true_map"] == 1  # written by start()
    assert len(log.states) == n_state and len(log.scans) == 31 and len(log.plans) == 61
    assert len(log.grids["predicted"]) == 13
    assert len(log.metrics["n_eff"][0]) == len(_calls(events, "log_metrics"))
    assert [e.level for e in log.texts] == ["info", "info"]


def test_log_times_monotonic_per_topic(flight):
    path, log = flight.path, flight.log
    last: dict[int, int] = {}
    with path.open("rb") as f:
        for _, channel, message in make_reader(f).iter_messages(log_time_order=False):
            assert message.log_time >= last.get(channel.id, 0), channel.topic
            last[channel.id] = message.log_time
    assert np.all(np.diff(log.states.t_s) > 0)
    assert np.all(np.diff(log.plan_times()) > 0)
    assert log.duration_s == pytest.approx(6.0, abs=1e-9)


def test_states_round_trip(flight):
    events, log = flight.events, flight.log
    calls = _calls(events, "log_state")
    s = log.states
    np.testing.assert_allclose(s.t_s, [c[0] for c in calls], atol=1e-9)
    np.testing.assert_array_equal(s.pos_w, np.array([c[1] for c in calls]))
    # quaternions go out as xyzw and come back as wxyz unchanged
    np.testing.assert_array_equal(s.quat_wxyz, np.array([c[2] for c in calls]))
    for i, field in enumerate(("vel_w", "setpoint_pos_w", "setpoint_vel_w", "motor_thrust_n")):
        np.testing.assert_allclose(
            getattr(s, field), np.array([c[3 + i] for c in calls]), atol=1e-12
        )


def test_scans_grids_plans_round_trip(flight):
    events, log = flight.events, flight.log
    scan_call = _calls(events, "log_scan")[40]  # kept scans: calls 0, 2, 4, ...
    scan = log.scans[20]
    assert scan.t_s == scan_call[0]
    np.testing.assert_allclose(scan.dirs_w, scan_call[2], atol=1e-9)
    np.testing.assert_allclose(scan.ranges_m, scan_call[3], atol=1e-12)
    np.testing.assert_array_equal(scan.hit, scan_call[3] < CFG.max_range_m)
    assert 0 < scan.hit.sum() < len(scan.hit)  # measured: some hits, some misses

    grid_calls = [a for a in _calls(events, "log_grid") if a[1] == "context"]
    np.testing.assert_array_equal(log.grids["context"][-1].values, grid_calls[-1][2])
    pred_calls = [a for a in _calls(events, "log_grid") if a[1] == "predicted"]
    err = np.abs(log.grids["predicted"][-1].values - pred_calls[-1][2]).max()
    assert err <= 1 / 510 + 1e-6  # uint8 quantisation of probabilities

    plan_call = _calls(events, "log_plan")[30]
    plan = log.plans[30]
    # the default keeps the 16 heaviest of the 100 samples, in their original order
    k = RecorderConfig().max_plan_samples
    assert plan.samples_w.shape == (k, 30, 3) and k == 16
    heaviest = np.sort(np.argsort(-plan_call[3], kind="stable")[:k])
    np.testing.assert_array_equal(plan.sample_indices, heaviest)
    assert plan.sample_weights.min() >= np.sort(plan_call[3])[-k]  # no lighter sample kept
    written = plan_call[2][plan.sample_indices]
    assert np.abs(plan.samples_w - written).max() <= 2.0**-9 + 1e-12  # half a sample quantum
    assert np.abs(plan.mean_path_w - plan_call[1]).max() <= 2.0**-11 + 1e-12
    assert np.abs(plan.executed_w - plan_call[4]).max() <= 2.0**-11 + 1e-12
    np.testing.assert_array_equal(plan.weights, plan_call[3])
    # the flown path goes with a plan once per flown_period_s (1 s) and ends where the drone was
    with_flown = [p for p in log.plans if len(p.flown_w)]
    gaps = np.diff([p.t_s for p in with_flown])
    assert len(with_flown) >= 2 and np.all(np.abs(gaps - 1.0) < 0.11)  # plans every 0.1 s
    for p in with_flown:
        state_at = log.states.pos_w[log.states.index_at(p.t_s)]
        assert np.linalg.norm(p.flown_w[-1] - state_at) < 0.05 + 1e-3  # flown_spacing_m


def test_metadata_reproduces_config(flight):
    events, log = flight.events, flight.log
    meta, world_map, height_m = _calls(events, "start")[0]
    for key, value in meta.items():
        assert log.meta[key] == value, key
    for key in ("cgsim_version", "git_revision", "python", "created_utc"):
        assert log.meta[key]
    assert log.meta["format"] == F.FORMAT_NAME and log.meta["format_version"] == F.FORMAT_VERSION
    np.testing.assert_array_equal(log.world_map.occupied, world_map.occupied)
    assert log.world_map.resolution_m == world_map.resolution_m
    assert log.world_map.origin_xy == world_map.origin_xy and log.world_map.name == "synthetic"
    assert log.obstacle_height_m == height_m
    np.testing.assert_array_equal(
        log.grids["true_map"][0].values, world_map.occupied.astype(np.int8)
    )
    assert log.summary["outcome"] == "success"
    assert log.summary["log_end_time_s"] == pytest.approx(6.0)
    assert log.recovered is None


def test_all_samples_kept_when_asked(tmp_path):
    cfg = SyntheticFlightConfig(duration_s=1.0, seed=4)
    events = list(synthetic_events(cfg))
    path = tmp_path / "all.mcap"
    replay_events(McapRecorder(path, RecorderConfig(max_plan_samples=0)), events)
    plan_call = _calls(events, "log_plan")[5]
    plan = read_log(path).plans[5]
    assert plan.samples_w.shape == (100, 30, 3)
    np.testing.assert_array_equal(plan.sample_indices, np.arange(100))
    assert np.abs(plan.samples_w - plan_call[2]).max() <= 2.0**-9 + 1e-12
