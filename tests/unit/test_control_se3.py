"""SE(3) controller, without a simulator: equilibrium, corrective signs, config validation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cgsim.control.se3 import Se3Controller, Se3ControllerConfig, Se3Gains
from cgsim.errors import ConfigError
from cgsim.types import DroneState, Setpoint, VehicleParams

P = VehicleParams.crazyflie()
CTL = Se3Controller(P)


def state(pos=(0, 0, 1), quat=(1, 0, 0, 0), vel=(0, 0, 0), angvel=(0, 0, 0)) -> DroneState:
    return DroneState(
        np.array(pos, float), np.array(quat, float), np.array(vel, float), np.array(angvel, float)
    )


def about(axis: str, angle: float) -> tuple[float, float, float, float]:
    """wxyz quaternion of a rotation by ``angle`` about body ``axis``."""
    v = {"x": (1, 0, 0), "y": (0, 1, 0), "z": (0, 0, 1)}[axis]
    s = math.sin(angle / 2)
    return (math.cos(angle / 2), v[0] * s, v[1] * s, v[2] * s)


def test_zero_error_gives_weight_and_no_torque():
    thrust, tx, ty, tz = CTL.wrench(state(), Setpoint(np.array([0.0, 0.0, 1.0])))
    assert thrust == pytest.approx(P.mass_kg * P.gravity_m_s2, rel=1e-12)
    assert max(abs(tx), abs(ty), abs(tz)) <= 1e-15
    f = CTL.motor_thrusts(state(), Setpoint(np.array([0.0, 0.0, 1.0])))
    assert np.allclose(f, P.hover_thrust_n, atol=1e-12)


def test_roll_error_gets_opposing_torque():
    _, tx, ty, tz = CTL.wrench(state(quat=about("x", 0.2)), Setpoint(np.array([0.0, 0.0, 1.0])))
    assert tx < 0
    assert abs(ty) <= 1e-12 and abs(tz) <= 1e-12


def test_position_error_tilts_towards_the_target():
    # target 0.1 m ahead in +x: the body z must tilt towards +x, i.e. a positive pitch torque
    _, tx, ty, _ = CTL.wrench(state(), Setpoint(np.array([0.1, 0.0, 1.0])))
    assert ty > 0 and abs(tx) <= 1e-15
    # and in +y: a negative roll torque (rotation about -x tilts z towards +y)
    _, tx, ty, _ = CTL.wrench(state(), Setpoint(np.array([0.0, 0.1, 1.0])))
    assert tx < 0 and abs(ty) <= 1e-15


def test_yaw_error_and_yaw_rate_feed_forward():
    sp = Setpoint(np.array([0.0, 0.0, 1.0]), yaw_rad=0.5)
    _, _, _, tz = CTL.wrench(state(), sp)
    assert tz > 0
    # spinning at the desired yaw rate with no yaw error: no yaw torque
    sp = Setpoint(np.array([0.0, 0.0, 1.0]), yaw_rate_rad_s=1.0)
    _, _, _, tz = CTL.wrench(state(angvel=(0, 0, 1.0)), sp)
    assert abs(tz) <= 1e-15


def test_feed_forward_acceleration_raises_thrust():
    thrust, *_ = CTL.wrench(
        state(), Setpoint(np.array([0.0, 0.0, 1.0]), acc_w=np.array([0.0, 0.0, 2.0]))
    )
    assert thrust == pytest.approx(P.mass_kg * (P.gravity_m_s2 + 2.0), rel=1e-12)


def test_climb_limit_caps_thrust():
    cfg = Se3ControllerConfig(max_climb_acc_m_s2=3.0)
    thrust, *_ = Se3Controller(P, cfg).wrench(state(), Setpoint(np.array([0.0, 0.0, 50.0])))
    assert thrust == pytest.approx(P.mass_kg * (P.gravity_m_s2 + 3.0), rel=1e-12)


def test_upside_down_gets_no_negative_thrust():
    thrust, *_ = CTL.wrench(state(quat=about("x", math.pi)), Setpoint(np.array([0.0, 0.0, 1.0])))
    assert thrust == 0.0


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"gains": Se3Gains(kp_xy_1_s2=-1.0)}, "kp_xy_1_s2"),
        ({"max_tilt_rad": 2.0}, "max_tilt_rad"),
        ({"max_sink_acc_m_s2": 10.0}, "max_sink_acc_m_s2"),
    ],
)
def test_bad_config_names_the_field(kwargs, field):
    with pytest.raises(ConfigError, match=field):
        Se3ControllerConfig(**kwargs)


def test_constructor_forms():
    cfg = Se3ControllerConfig(max_tilt_rad=0.5)
    assert Se3Controller(cfg).config is cfg and Se3Controller(cfg).params == P
    assert Se3Controller().params == P
    with pytest.raises(ConfigError, match="VehicleParams"):
        Se3Controller("cf2")  # type: ignore[arg-type]
    s, sp = state(), Setpoint(np.array([0.0, 0.0, 1.0]))
    assert np.array_equal(CTL.compute(s, sp), CTL.motor_thrusts(s, sp))
