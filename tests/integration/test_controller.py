"""Closed-loop flights of the SE(3) controller on the MuJoCo Crazyflie (seeded, real physics).

Thresholds come from the task; the measured value (seed 0) is written beside each.
The whole file runs in about 2 s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from cgsim.control.reference import (
    ScriptedGuidance,
    Trajectory,
    WaypointTrajectory,
    figure_eight,
    step_reference,
)
from cgsim.control.se3 import Se3Controller, Se3ControllerConfig
from cgsim.sim.drone import DroneSim
from cgsim.sim.scene import build_model

MOTOR_NOISE_N = 0.002  # ~3 % of the 0.066 N hover thrust per rotor


@dataclass
class Flight:
    t_s: np.ndarray  # (N,)
    pos_w: np.ndarray  # (N, 3)
    ref_w: np.ndarray  # (N, 3)
    yaw_rad: np.ndarray  # (N,)
    cmd_n: np.ndarray  # (N, 4) controller output
    ctrl_n: np.ndarray  # (N, 4) what the actuators received (noise added, clipped)
    collided: bool


def fly(
    traj: Trajectory,
    start_w,
    duration_s: float,
    noise_n: float = MOTOR_NOISE_N,
    on_ground: bool = False,
    seed: int = 0,
    config: Se3ControllerConfig | None = None,
) -> Flight:
    model = build_model()
    sim = DroneSim(model, seed=seed, motor_noise_std_n=noise_n)
    ctl = Se3Controller(sim.params, config)
    guidance = ScriptedGuidance(traj)
    sim.reset(np.asarray(start_w, float), on_ground=on_ground)
    state = sim.state_view()
    n = int(round(duration_s / model.opt.timestep))
    out = np.zeros(4)
    rec = {k: [] for k in ("t", "pos", "ref", "yaw", "cmd", "ctrl")}
    collided = False
    for _ in range(n):
        sp = guidance.setpoint(sim.time_s)
        ctl.motor_thrusts(state, sp, out)
        sim.step(out)
        collided |= sim.in_collision()
        w, x, y, z = state.quat_wxyz
        rec["t"].append(sim.time_s)
        rec["pos"].append(state.pos_w.copy())
        rec["ref"].append(sp.pos_w)
        rec["yaw"].append(math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))
        rec["cmd"].append(out.copy())
        rec["ctrl"].append(sim.data.ctrl.copy())
    a = {k: np.array(v) for k, v in rec.items()}
    return Flight(a["t"], a["pos"], a["ref"], a["yaw"], a["cmd"], a["ctrl"], collided)


def assert_motor_limits(f: Flight, max_thrust_n: float = 0.1125) -> None:
    for arr in (f.cmd_n, f.ctrl_n):
        assert arr.min() >= 0.0
        assert arr.max() <= max_thrust_n


def test_hover_holds_within_2_cm_rms():
    start = np.array([0.0, 0.0, 1.0])
    f = fly(step_reference(start, np.zeros(3), hold_s=6.0), start, 6.0)
    after = f.t_s > 2.0
    rms = float(np.sqrt(np.mean(np.sum((f.pos_w[after] - f.ref_w[after]) ** 2, axis=1))))
    assert rms <= 0.02  # measured 0.0014 m
    assert not f.collided
    assert_motor_limits(f)


def test_step_1m_x_settles_without_overshoot():
    start = np.array([0.0, 0.0, 1.0])
    f = fly(step_reference(start, np.array([1.0, 0.0, 0.0])), start, 4.0)
    err = np.linalg.norm(f.pos_w - f.ref_w, axis=1)
    outside = np.flatnonzero(err > 0.05)
    settle_s = float(f.t_s[outside[-1]]) if len(outside) else 0.0
    overshoot = float(f.pos_w[:, 0].max() - 1.0)
    assert settle_s <= 2.5  # measured 1.50 s
    assert overshoot <= 0.15  # measured 0.001 m (0.1 %)
    assert np.abs(f.pos_w[:, 2] - 1.0).max() <= 0.05  # altitude held; measured 0.020 m
    assert_motor_limits(f)


def test_figure_eight_at_1_m_s_tracks_within_3_cm_rms():
    centre = np.array([0.0, 0.0, 1.0])
    traj = figure_eight(centre, half_width_m=1.0, peak_speed_m_s=1.0, laps=1.0)
    f = fly(traj, centre, traj.duration_s + 1.0)
    err = np.linalg.norm(f.pos_w - f.ref_w, axis=1)
    rms = float(np.sqrt(np.mean(err**2)))
    assert rms <= 0.03  # measured 0.0090 m
    assert err.max() <= 0.15  # measured 0.0185 m
    assert_motor_limits(f)


def test_yaw_step_quarter_turn_settles():
    start = np.array([0.0, 0.0, 1.0])
    f = fly(step_reference(start, np.zeros(3), yaw_rad=math.pi / 2), start, 3.0)
    late = f.t_s > 2.0
    assert np.abs(f.yaw_rad[late] - math.pi / 2).max() <= 0.05  # measured 0.0013 rad
    assert np.linalg.norm(f.pos_w - start, axis=1).max() <= 0.05  # measured 0.0023 m
    assert_motor_limits(f)


def test_saturating_manoeuvre_stays_upright_and_in_limits():
    """A 3 m diagonal step with a half-turn of yaw and loose acceleration limits (so the mixer,
    not the controller's envelope, has to cut the demand) drives the rotors into their limits."""
    start = np.array([0.0, 0.0, 1.0])
    ref = step_reference(start, np.array([3.0, 2.0, 1.0]), yaw_rad=math.pi * 0.99)
    loose = Se3ControllerConfig(
        max_tilt_rad=math.radians(70.0), max_climb_acc_m_s2=20.0, max_sink_acc_m_s2=9.0
    )
    f = fly(ref, start, 6.0, config=loose)
    saturated = np.mean((f.cmd_n <= 1e-9) | (f.cmd_n >= 0.1125 - 1e-9))
    assert saturated >= 0.02  # the test must exercise saturation; measured 0.054
    assert_motor_limits(f)
    err = np.linalg.norm(f.pos_w - ref.end_w, axis=1)
    outside = np.flatnonzero(err > 0.05)
    assert f.t_s[outside[-1]] <= 4.0  # settles despite saturation; measured 2.56 s
    along = (f.pos_w - start) @ (ref.end_w - start) / np.linalg.norm(ref.end_w - start)
    assert along.max() - np.linalg.norm(ref.end_w - start) <= 0.2  # measured 0.002 m


def test_take_off_from_floor_without_collision():
    ground = np.array([0.5, -0.5, 0.0])
    wps = np.array([[0.5, -0.5, 0.0], [0.5, -0.5, 1.0]])
    f = fly(WaypointTrajectory(wps, max_speed_m_s=0.5), ground, 5.0, on_ground=True)
    assert not f.collided
    assert np.linalg.norm(f.pos_w[-1] - wps[-1]) <= 0.03  # measured 0.0022 m
    assert_motor_limits(f)


@pytest.mark.parametrize("seed", [1, 2])
def test_waypoint_flight_tracks_spline(seed: int):
    rng = np.random.default_rng(seed)
    wps = np.column_stack([rng.uniform(-2, 2, (5, 2)), rng.uniform(0.7, 1.5, 5)])
    traj = WaypointTrajectory(wps, max_speed_m_s=1.0, max_acc_m_s2=2.0)
    f = fly(traj, wps[0], traj.duration_s + 1.0, seed=seed)
    err = np.linalg.norm(f.pos_w - f.ref_w, axis=1)
    assert np.sqrt(np.mean(err**2)) <= 0.03  # measured 0.0045, 0.0037 m
    assert np.linalg.norm(f.pos_w[-1] - wps[-1]) <= 0.02  # measured 0.0012, 0.0022 m
