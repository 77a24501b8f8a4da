"""A short real ``cg`` flight: M_Acc series, their summary values, and the predicted-grid log
(the persistent belief).

The ``dead_end`` preset cut at 4 s of flight (MuJoCo physics, scans, ITBR with the diffusion
predictor); a recorder that keeps what it is handed checks what the episode logs. ~2-12 s.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cgsim.planning import ItbrGuidance, load_planner_config
from cgsim.run.episode import EpisodeConfig, run_episode
from cgsim.run.recorder import NullRecorder
from cgsim.world.presets import load_world

pytestmark = pytest.mark.slow

FLIGHT_S = 4.0


class KeepingRecorder(NullRecorder):
    """Keeps the grids and metrics the episode logs."""

    def __init__(self) -> None:
        self.grids: list[tuple[float, str, np.ndarray]] = []
        self.metrics: list[dict[str, float]] = []

    def log_grid(self, t_s, name, values, resolution_m, origin_xy) -> None:
        self.grids.append((t_s, name, np.array(values)))

    def log_metrics(self, t_s, metrics) -> None:
        self.metrics.append(dict(metrics))


def _fly(planner: str):
    world = dataclasses.replace(load_world("dead_end"), time_limit_s=FLIGHT_S)
    guidance = ItbrGuidance(load_planner_config(planner))
    rec = KeepingRecorder()
    result = run_episode(world, guidance, EpisodeConfig(seed=0), recorder=rec, planner_name=planner)
    return world, guidance, rec, result


def test_cg_flight_logs_predictions_and_map_accuracy():
    world, guidance, rec, result = _fly("cg")
    s = result.series
    assert len(s.m_acc_unobserved) == len(s.m_acc_map) == len(s.t_s) == 41  # 10 Hz for 4 s
    assert all(0.0 <= v <= 1.0 for v in s.m_acc_unobserved + s.m_acc_map)
    # the dead end's unobserved cells are ~95 % free: any sane belief scores well above 0.8
    assert min(s.m_acc_unobserved) > 0.8  # measured 0.949 at the end
    # the whole map includes the observed cells, which the belief gets right
    assert s.m_acc_map[-1] >= s.m_acc_unobserved[-1]  # measured 0.956 vs 0.949
    summary = result.summary()
    assert summary["m_acc_unobserved"] == round(s.m_acc_unobserved[-1], 4)
    assert summary["m_acc_map"] == round(s.m_acc_map[-1], 4)
    # one metrics message per tick: the scan's scores, with the replan's ESS on a replan tick
    assert len(rec.metrics) == len(s.t_s)
    assert {"m_acc_unobserved", "m_acc_map", "n_eff"} <= set(rec.metrics[-1])
    assert [m["ess"] for m in rec.metrics if "ess" in m] == s.ess

    provider = guidance.provider
    predicted = [(t, g) for t, name, g in rec.grids if name == "predicted"]
    # one log per prediction; the cadence (1 s or 6 m^2) gives several in 4 s
    assert len(predicted) == provider.n_predictions
    assert 3 <= provider.n_predictions <= 12  # measured 5 (t = 0, 1.0, 1.8, 2.6, 3.4 s)
    times = [t for t, _ in predicted]
    assert times[0] == 0.0 and np.all(np.diff(times) > 0.05)
    last = predicted[-1][1]
    assert last.shape == world.map.shape and last.min() >= 0.0 and last.max() <= 1.0
    pred = provider.last_prediction
    assert np.array_equal(last, pred.prob)
    # the logged layer is the persistent belief: cells predicted by earlier windows that the
    # last window no longer covers are still there, with the belief's value
    window = np.zeros(world.map.shape, bool)
    for region in pred.regions:
        window[region] = True
    behind = pred.predicted & ~window & ~result.context.known
    assert behind.sum() >= 50  # measured 387 cells
    assert np.array_equal(last[behind], provider.belief.occupancy()[behind])


def test_cn_flight_scores_unknown_as_free():
    world, _, rec, result = _fly("cn")
    assert not [name for _, name, _ in rec.grids if name == "predicted"]
    s = result.series
    assert len(s.m_acc_unobserved) == len(s.t_s)
    # unknown = free: the unobserved accuracy is the free fraction of the unobserved cells
    assert 0.85 < s.m_acc_unobserved[-1] < 0.99  # measured 0.950


def test_cg_whose_predictor_predicts_nothing_flies_as_cn():
    """cg's machinery (the belief, its cadence, going to look, the fallback) adds nothing of its
    own: with a predictor that calls every unknown cell free, the flight is cn's, replan for
    replan. So whatever cg flies differently comes from its predictions."""
    cfg = load_planner_config("cg")
    options = dict(cfg.provider_options, predictor="unknown_as_free", predictor_options={})
    null_cg = ItbrGuidance(dataclasses.replace(cfg, provider_options=options))
    world = dataclasses.replace(load_world("dead_end"), time_limit_s=2 * FLIGHT_S)
    results = [
        run_episode(world, guidance, EpisodeConfig(seed=0), planner_name=name).summary()
        for name, guidance in (("cn", ItbrGuidance(load_planner_config("cn"))), ("cg", null_cg))
    ]
    volatile = {"planner", "wall_time_s", "real_time_factor"}
    cn, cg = ({k: v for k, v in r.items() if k not in volatile} for r in results)
    assert cg == cn
    assert cn["n_replans"] >= 70  # 10 Hz for 8 s
