"""Reference trajectories: interpolation, smoothness (finite differences), limits, guidance."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cgsim.control.reference import (
    ScriptedGuidance,
    WaypointTrajectory,
    figure_eight,
    step_reference,
)
from cgsim.errors import ConfigError

WPS = np.array([[0.0, 0.0, 1.0], [2.0, 0.0, 1.0], [2.0, 2.0, 1.5], [0.0, 3.0, 1.0]])


def samples(traj, t):
    s = [traj.sample(float(ti)) for ti in t]
    return (
        np.array([x.pos_w for x in s]),
        np.array([x.vel_w for x in s]),
        np.array([x.acc_w for x in s]),
    )


def test_waypoint_spline_passes_through_waypoints_and_rests_at_ends():
    traj = WaypointTrajectory(WPS, max_speed_m_s=1.0, max_acc_m_s2=2.0)
    for t, p in zip(traj.knot_times_s, WPS, strict=True):
        assert np.allclose(traj.sample(float(t)).pos_w, p, atol=1e-9)
    for t in (0.0, traj.duration_s - 1e-9):
        s = traj.sample(t)
        assert np.abs(s.vel_w).max() <= 1e-6 and np.abs(s.acc_w).max() <= 1e-3
    assert np.allclose(traj.sample(traj.duration_s + 5.0).pos_w, WPS[-1])


def test_waypoint_spline_meets_its_limits():
    traj = WaypointTrajectory(WPS, max_speed_m_s=1.0, max_acc_m_s2=2.0)
    _, v, a = traj.sample_many(np.linspace(0, traj.duration_s, 5001))
    v_peak, a_peak = np.linalg.norm(v, axis=1).max(), np.linalg.norm(a, axis=1).max()
    assert v_peak <= 1.0 + 1e-4 and a_peak <= 2.0 + 1e-3
    assert max(v_peak / 1.0, a_peak / 2.0) >= 0.99  # one limit binds (speed: measured 1.000)


@pytest.mark.parametrize(
    "make",
    [
        lambda: WaypointTrajectory(WPS, max_speed_m_s=1.0),
        lambda: figure_eight(np.array([1.0, -1.0, 1.2]), half_width_m=1.5, peak_speed_m_s=1.5),
    ],
    ids=["waypoints", "figure_eight"],
)
def test_derivatives_match_finite_differences_and_are_continuous(make):
    traj = make()
    dt = 1e-3
    t = np.arange(0.0, traj.duration_s, dt)
    p, v, a = samples(traj, t)
    assert np.abs(np.gradient(p, dt, axis=0) - v)[1:-1].max() <= 1e-5  # measured 1.6e-7, 6.1e-7
    # the waypoint curve's jerk jumps at its knots (acceleration is continuous, zero there), so
    # the central difference of v is off by ~jerk jump * dt / 4 at a knot
    assert np.abs(np.gradient(v, dt, axis=0) - a)[1:-1].max() <= 1e-3  # measured 4.0e-4, 1.5e-6
    # C2: no jump in acceleration between neighbouring samples (jerk is bounded)
    assert np.abs(np.diff(a, axis=0)).max() / dt <= 20.0  # m/s^3; measured 0.99, 3.7


def test_figure_eight_peak_speed_and_rest_at_ends():
    c = np.array([0.0, 0.0, 1.0])
    traj = figure_eight(c, half_width_m=1.0, peak_speed_m_s=1.0, laps=2.0, ramp_s=2.0)
    t = np.linspace(0, traj.duration_s, 20001)
    p, v, _ = samples(traj, t)
    assert np.linalg.norm(v, axis=1).max() == pytest.approx(1.0, abs=1e-6)
    assert np.allclose(p[0], c) and np.allclose(p[-1], c, atol=1e-9)
    assert np.abs(v[0]).max() == 0.0 and np.abs(v[-1]).max() <= 1e-12
    assert np.ptp(p[:, 0]) == pytest.approx(2.0, abs=1e-3)  # 2 * half_width
    assert np.ptp(p[:, 1]) == pytest.approx(1.0, abs=1e-3)
    assert traj.duration_s == pytest.approx(2 * 2 * math.pi * math.sqrt(2) + 2.0)


def test_bad_inputs_raise_config_error():
    with pytest.raises(ConfigError, match="two distinct"):
        WaypointTrajectory(np.array([[1.0, 1, 1], [1.0, 1, 1]]), 1.0)
    with pytest.raises(ConfigError, match="max_speed_m_s"):
        WaypointTrajectory(WPS, 0.0)
    with pytest.raises(ConfigError, match="half_width_m"):
        figure_eight(np.zeros(3), half_width_m=-1.0)


def test_repeated_waypoints_are_dropped():
    traj = WaypointTrajectory(np.vstack([WPS[:2], WPS[1:]]), 1.0)
    assert len(traj.waypoints_w) == len(WPS)


def test_step_reference_and_scripted_guidance():
    ref = step_reference(np.zeros(3), np.array([1.0, 0, 0]), t_step_s=0.5, yaw_rad=0.3)
    g = ScriptedGuidance(ref)
    assert g.replan_period_s == math.inf
    g.reset(None, np.random.default_rng(0))
    assert np.allclose(g.setpoint(0.4).pos_w, 0.0)
    s = g.setpoint(0.6)
    assert np.allclose(s.pos_w, [1, 0, 0]) and s.yaw_rad == 0.3
    assert np.allclose(s.vel_w, 0) and np.allclose(s.acc_w, 0)
