"""The progress watchdog: fires on a stall, escalates, resets on progress, and the guidance acts
on it and says so (real ITBR guidance on a real map; the drone's state is set by the test)."""

from __future__ import annotations

import numpy as np

from cgsim.planning.config import load_planner_config
from cgsim.planning.itbr import ItbrGuidance
from cgsim.planning.watchdog import ProgressWatchdog
from cgsim.types import DroneState
from cgsim.world.grid import OccupancyMap
from cgsim.world.spec import World


def _state(xy) -> DroneState:
    return DroneState(
        np.array([xy[0], xy[1], 1.0]), np.array([1.0, 0, 0, 0]), np.zeros(3), np.zeros(3)
    )


def test_fires_after_the_stall_time_and_escalates_in_order():
    dog = ProgressWatchdog(stall_s=4.0, stall_radius_m=0.25, reset_distance_m=1.0)
    firings = []
    for k in range(131):  # 13 s at 10 Hz, jittering 5 cm about one point
        t = 0.1 * k
        f = dog.update(t, np.array([1.0 + 0.05 * np.sin(k), 1.0]), at_goal=False)
        if f is not None:
            firings.append(f)
    assert [f.recovery for f in firings] == ["fresh", "relax", "back_out"]
    assert [round(f.t_s, 1) for f in firings] == [4.0, 8.0, 12.0]
    assert [f.level for f in firings] == [1, 2, 3]
    assert all(f.stalled_s >= 4.0 - 1e-9 for f in firings)


def test_moving_or_resting_at_the_goal_never_fires_and_progress_resets_the_escalation():
    dog = ProgressWatchdog(stall_s=4.0, stall_radius_m=0.25, reset_distance_m=1.0)
    assert all(dog.update(0.1 * k, np.array([0.05 * k, 0.0]), False) is None for k in range(200))
    assert all(dog.update(20 + 0.1 * k, np.array([10.0, 0.0]), True) is None for k in range(100))
    dog.reset()
    assert not dog.stalled
    first = [dog.update(0.1 * k, np.zeros(2), False) for k in range(41)][-1]
    assert first is not None and first.recovery == "fresh" and first.t_s == 4.0
    assert dog.stalled  # from the first firing ...
    for k in range(30):  # flies 1.5 m away: recovered
        assert dog.update(4.1 + 0.1 * k, np.array([0.05 * (k + 1), 0.0]), False) is None
    assert not dog.stalled  # ... until it has got going again
    again = [dog.update(7.1 + 0.1 * k, np.array([1.5, 0.0]), False) for k in range(41)]
    fired = [f for f in again if f is not None]
    assert len(fired) == 1 and fired[0].recovery == "fresh" and fired[0].level == 1


def _corridor_world() -> World:
    occ = np.zeros((60, 100), bool)
    occ[[0, -1], :] = True
    occ[:, [0, -1]] = True
    occ[20:40, 40:60] = True  # a block between start and goal
    return World("watchdog_box", OccupancyMap(occ, 0.1), (1.0, 3.0), (9.0, 3.0), time_limit_s=60.0)


def test_guidance_acts_on_a_stall_and_says_what_it_does():
    """A drone that flies 2 m and then stops (the test sets its state) makes the watchdog fire
    every 4 s; each firing is one warning naming the stall and the recovery, and the plans made
    under it carry the recovery's name; the back-out heads back along the flown path."""
    guidance = ItbrGuidance(load_planner_config("oracle"))
    world = _corridor_world()
    guidance.reset(world, np.random.default_rng(0))
    warnings, plans = [], []
    for k in range(171):
        t = 0.1 * k
        x = 1.0 + 0.05 * min(k, 40)  # 2 m east in 4 s, then held at (3, 3)
        out = guidance.update(t, _state((x, 3.0)), None)
        warnings += [(round(t, 1), w) for w in out.warnings]
        plans.append(guidance.last_plan)
    # the last progress (leaving a 0.25 m disc) was at t = 3.5 s, x = 2.75 m
    assert [t for t, _ in warnings] == [7.5, 11.5, 15.5]
    texts = [w for _, w in warnings]
    assert all(w.startswith("watchdog: no progress for 4.0 s at (3.00, 3.00)") for w in texts)
    assert "planning afresh (4000 RRT* iterations" in texts[0]
    assert "relaxing clearance for 8 s (inflation 0.12 m" in texts[1]
    assert "backing out 1.5 m along the flown path to (1.50, 3.00)" in texts[2]
    recoveries = [p.recovery for p in plans]
    assert recoveries[75] == "fresh" and recoveries[76] == ""  # one replan
    assert set(recoveries[115:155]) == {"relax"}
    assert set(recoveries[155:]) == {"back_out"}
    # backing out: the mean path leads west, to the point 1.5 m back
    np.testing.assert_allclose(plans[165].mean_path_w[-1, :2], [1.5, 3.0], atol=1e-9)
    assert plans[165].executed_w[-1, 0] < 3.0 - 0.5
    assert guidance.stats.n_watchdog == 3


def test_back_out_without_a_flown_path_relaxes_instead():
    guidance = ItbrGuidance(load_planner_config("oracle"))
    world = _corridor_world()
    guidance.reset(world, np.random.default_rng(0))
    held = _state(world.start_xy)
    texts = [w for k in range(121) for w in guidance.update(0.1 * k, held, None).warnings]
    assert len(texts) == 3
    assert "nothing flown to back out along; relaxing clearance" in texts[2]


def test_disabled_watchdog_stays_silent():
    cfg = load_planner_config("oracle")
    import dataclasses

    cfg = dataclasses.replace(cfg, watchdog=dataclasses.replace(cfg.watchdog, enabled=False))
    guidance = ItbrGuidance(cfg)
    world = _corridor_world()
    guidance.reset(world, np.random.default_rng(0))
    held = _state(world.start_xy)
    assert not any(guidance.update(0.1 * k, held, None).warnings for k in range(60))
