"""The Python API flying for real: typed frozen results, logs where asked, map files, a sweep."""

from __future__ import annotations

import dataclasses
import json
import os

import numpy as np
import pytest
from support.worlds import small_dead_end, study_of_files

import cgsim
from cgsim.world.formats import save_map
from cgsim.world.presets import load_world

pytestmark = pytest.mark.slow

GOAL = (5.0, 12.0)  # 2 m east of dead_end's start (3, 12)
TINY_WORLDS = {"tiny": small_dead_end(time_limit_s=20.0)}


@pytest.fixture(scope="module")
def scripted(tmp_path_factory):
    path = tmp_path_factory.mktemp("api") / "scripted.mcap"
    return cgsim.fly("dead_end", goal=GOAL, waypoints=[GOAL], seed=2, log=path), path


def test_result_is_typed_frozen_and_consistent(scripted):
    r, path = scripted
    assert isinstance(r, cgsim.FlightResult)
    assert (r.world, r.planner, r.seed) == ("dead_end", "scripted", 2)
    assert r.success and r.outcome == "goal" and r.log_path == path and path.is_file()
    assert 1.7 < r.path_length_m < 2.5 and 0.8 < r.spl <= 1.0  # measured 1.80 m, SPL 1.0
    assert r.summary["outcome"] == "goal" and r.summary["log"] == str(path)
    assert r.summary["path_length_m"] == pytest.approx(r.path_length_m, abs=1e-4)
    json.dumps(r.summary, allow_nan=False)  # strict JSON, as `cgsim fly --json` prints
    s = r.series
    assert s.t_s.ndim == 1 and len(s.t_s) > 10 and np.all(np.diff(s.t_s) > 0)
    for field in ("dist_to_goal_m", "explored_area_m2", "n_eff", "m_acc_map"):
        assert getattr(s, field).shape == s.t_s.shape, field
    assert s.dist_to_goal_m[0] == pytest.approx(2.0, abs=0.01) and s.dist_to_goal_m[-1] < 0.3
    assert r.flown_path_w.shape[1] == 3 and np.allclose(r.flown_path_w[0, :2], (3.0, 12.0))
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.success = False  # type: ignore[misc]
    with pytest.raises(ValueError, match="read-only"):
        s.t_s[0] = 1.0


def test_read_log_gives_the_same_flight(scripted):
    r, path = scripted
    log = cgsim.read_log(path)
    assert log.meta["world"] == "dead_end" and log.meta["seed"] == 2
    assert log.summary["outcome"] == r.outcome
    assert log.states.t_s[-1] == pytest.approx(r.flight_time_s, abs=0.03)
    np.testing.assert_allclose(log.states.pos_w[-1], r.flown_path_w[-1], atol=0.01)


def test_map_file_planner_flight_without_a_log(tmp_path, monkeypatch):
    world = load_world("dead_end")
    save_map(world.map, tmp_path / "dead_end.npy")  # no scale of its own: resolution= needed
    monkeypatch.chdir(tmp_path)
    r = cgsim.fly(
        "dead_end.npy", resolution=0.2, start=(3.0, 12.0), goal=GOAL, planner="oracle", log=None
    )
    assert r.log_path is None and "log" not in r.summary
    assert r.world == "dead_end" and r.planner == "oracle" and r.success
    assert r.series.ess.size > 0  # a planner flight weighs samples at every replan
    assert sorted(os.listdir(tmp_path)) == ["dead_end.npy"]  # log=None: nothing written


def test_default_log_goes_under_the_current_folder(tmp_path, monkeypatch):
    monkeypatch.delenv("CGSIM_LOGS", raising=False)
    monkeypatch.chdir(tmp_path)
    r = cgsim.fly("dead_end", goal=GOAL, waypoints=[GOAL])
    assert r.log_path is not None and r.log_path.parent == tmp_path / "logs"
    assert r.log_path.name.endswith("_dead_end_scripted_0.mcap") and r.log_path.is_file()


def test_sweep_runs_a_study(tmp_path):
    study_of_files(tmp_path, "api_tiny", ["cn"], 1, TINY_WORLDS, file="study.toml")
    out = tmp_path / "rows.jsonl"
    summary = cgsim.sweep(tmp_path / "study.toml", out=out, planners=["ci"], seeds=[4])
    assert (summary.total, summary.ran, summary.errors) == (1, 1, 0)
    (row,) = [json.loads(line) for line in out.read_text().splitlines()]
    assert row["config"]["planner"] == "ci" and row["config"]["seed"] == 4
    again = cgsim.sweep(tmp_path / "study.toml", out=out, planners=["ci"], seeds=[4])
    assert (again.ran, again.skipped) == (0, 1)  # a rerun resumes: nothing left to fly
