"""Geometric SE(3) tracking controller (Lee, Leok & McClamroch 2010; Mellinger & Kumar 2011).

Position loop: a commanded acceleration from position/velocity errors plus the reference's
feed-forward acceleration, limited to a maximum tilt; the collective thrust is its projection on
the current body z axis. Attitude loop: the rotation error ``e_R = vee(R_d^T R - R^T R_d) / 2``
and rate error drive body torques ``tau = J (-k_R e_R - k_w e_w) + w x J w``.

Gains are accelerations per unit error (1/s^2, 1/s), so they do not change with mass or inertia.
Everything per step is plain-float arithmetic (numpy on 3-vectors costs more than the maths).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from cgsim.control.mixer import Mixer
from cgsim.errors import ConfigError
from cgsim.types import DroneState, Setpoint, VehicleParams


@dataclass(frozen=True)
class Se3Gains:
    """Tracking gains, as accelerations per unit error (mass and inertia multiply them)."""

    kp_xy_1_s2: float = 12.0
    """Horizontal position gain: m/s^2 per m of error."""
    kv_xy_1_s: float = 7.0
    """Horizontal velocity gain: m/s^2 per m/s of error."""
    kp_z_1_s2: float = 16.0
    kv_z_1_s: float = 8.0
    kr_rp_1_s2: float = 300.0
    """Roll/pitch attitude gain: rad/s^2 per rad of error."""
    kw_rp_1_s: float = 30.0
    """Roll/pitch rate gain: rad/s^2 per rad/s of error."""
    kr_yaw_1_s2: float = 60.0
    kw_yaw_1_s: float = 14.0


@dataclass(frozen=True)
class Se3ControllerConfig:
    """Gains plus the limits applied to the commanded acceleration."""

    gains: Se3Gains = field(default_factory=Se3Gains)
    max_tilt_rad: float = math.radians(35.0)
    """Horizontal acceleration is limited to g * tan(max_tilt_rad)."""
    max_climb_acc_m_s2: float = 6.0
    """Upward commanded acceleration limit (beyond it the rotors saturate anyway)."""
    max_sink_acc_m_s2: float = 6.0
    """Downward commanded acceleration limit (must stay below g so thrust stays positive)."""

    def __post_init__(self) -> None:
        g = self.gains
        for name in (
            "kp_xy_1_s2",
            "kv_xy_1_s",
            "kp_z_1_s2",
            "kv_z_1_s",
            "kr_rp_1_s2",
            "kw_rp_1_s",
            "kr_yaw_1_s2",
            "kw_yaw_1_s",
        ):
            value = getattr(g, name)
            if not (math.isfinite(value) and value >= 0):
                raise ConfigError(f"Se3Gains.{name} must be finite and >= 0, got {value}")
        if not 0 < self.max_tilt_rad < math.pi / 2:
            raise ConfigError(
                f"Se3ControllerConfig.max_tilt_rad must lie in (0, pi/2), got {self.max_tilt_rad}"
            )
        if not self.max_climb_acc_m_s2 > 0:
            raise ConfigError(
                f"Se3ControllerConfig.max_climb_acc_m_s2 must be > 0, got {self.max_climb_acc_m_s2}"
            )
        if not 0 < self.max_sink_acc_m_s2 < 9.81:
            raise ConfigError(
                f"Se3ControllerConfig.max_sink_acc_m_s2 must lie in (0, 9.81), got "
                f"{self.max_sink_acc_m_s2}"
            )


class Se3Controller:
    """Setpoint + state -> (collective thrust, body torque) -> rotor thrusts via ``Mixer``."""

    def __init__(
        self,
        params: VehicleParams | Se3ControllerConfig | None = None,
        config: Se3ControllerConfig | None = None,
    ) -> None:
        """``params`` defaults to ``VehicleParams.crazyflie()``; pass ``DroneSim.params`` to use
        the compiled model's numbers. ``Se3Controller(config)`` is accepted as a shorthand."""
        if isinstance(params, Se3ControllerConfig):
            if config is not None:
                raise ConfigError("Se3Controller: two configs given (params and config)")
            params, config = None, params
        if params is not None and not isinstance(params, VehicleParams):
            raise ConfigError(f"Se3Controller: params must be VehicleParams, got {type(params)}")
        self.params = params or VehicleParams.crazyflie()
        self.config = config or Se3ControllerConfig()
        self.mixer = Mixer(self.params)
        g = self.config.gains
        self._k = (g.kp_xy_1_s2, g.kv_xy_1_s, g.kp_z_1_s2, g.kv_z_1_s)
        self._j = tuple(float(v) for v in self.params.inertia_kg_m2)
        self._a_xy_max = self.params.gravity_m_s2 * math.tan(self.config.max_tilt_rad)

    def wrench(self, state: DroneState, setpoint: Setpoint) -> tuple[float, float, float, float]:
        """(collective thrust N, torque_x, torque_y, torque_z N m in the body frame)."""
        px, py, pz = state.pos_w.tolist()
        qw, qx, qy, qz = state.quat_wxyz.tolist()
        vx, vy, vz = state.vel_w.tolist()
        wx, wy, wz = state.angvel_b.tolist()
        rx, ry, rz = _floats3(setpoint.pos_w)
        rvx, rvy, rvz = _floats3(setpoint.vel_w)
        rax, ray, raz = _floats3(setpoint.acc_w)
        kp_xy, kv_xy, kp_z, kv_z = self._k
        gains = self.config.gains
        cfg = self.config
        grav = self.params.gravity_m_s2
        mass = self.params.mass_kg

        # commanded acceleration (world), limited to the tilt and climb/sink envelopes
        ax = rax - kp_xy * (px - rx) - kv_xy * (vx - rvx)
        ay = ray - kp_xy * (py - ry) - kv_xy * (vy - rvy)
        az = raz - kp_z * (pz - rz) - kv_z * (vz - rvz)
        a_xy = math.hypot(ax, ay)
        if a_xy > self._a_xy_max:
            s = self._a_xy_max / a_xy
            ax *= s
            ay *= s
        az = min(max(az, -cfg.max_sink_acc_m_s2), cfg.max_climb_acc_m_s2)
        fx, fy, fz = mass * ax, mass * ay, mass * (az + grav)

        # current rotation matrix (body -> world) from the unit quaternion (w, x, y, z)
        r00 = 1 - 2 * (qy * qy + qz * qz)
        r01 = 2 * (qx * qy - qw * qz)
        r02 = 2 * (qx * qz + qw * qy)
        r10 = 2 * (qx * qy + qw * qz)
        r11 = 1 - 2 * (qx * qx + qz * qz)
        r12 = 2 * (qy * qz - qw * qx)
        r20 = 2 * (qx * qz - qw * qy)
        r21 = 2 * (qy * qz + qw * qx)
        r22 = 1 - 2 * (qx * qx + qy * qy)
        thrust = max(fx * r02 + fy * r12 + fz * r22, 0.0)

        # desired attitude: z along the force, x as close to the yaw heading as z allows
        fn = math.sqrt(fx * fx + fy * fy + fz * fz)  # > 0: fz >= m (g - max_sink) > 0
        b3x, b3y, b3z = fx / fn, fy / fn, fz / fn
        c1x, c1y = math.cos(setpoint.yaw_rad), math.sin(setpoint.yaw_rad)
        # b2 = b3 x c1 (c1 has no z component), normalised
        b2x, b2y, b2z = -b3z * c1y, b3z * c1x, b3x * c1y - b3y * c1x
        n2 = math.sqrt(b2x * b2x + b2y * b2y + b2z * b2z)
        b2x, b2y, b2z = b2x / n2, b2y / n2, b2z / n2
        b1x, b1y, b1z = b2y * b3z - b2z * b3y, b2z * b3x - b2x * b3z, b2x * b3y - b2y * b3x

        # M = R_d^T R; e_R = vee(M - M^T) / 2 (only the off-diagonal terms are needed)
        m01 = b1x * r01 + b1y * r11 + b1z * r21
        m02 = b1x * r02 + b1y * r12 + b1z * r22
        m10 = b2x * r00 + b2y * r10 + b2z * r20
        m12 = b2x * r02 + b2y * r12 + b2z * r22
        m20 = b3x * r00 + b3y * r10 + b3z * r20
        m21 = b3x * r01 + b3y * r11 + b3z * r21
        m22 = b3x * r02 + b3y * r12 + b3z * r22
        erx = 0.5 * (m21 - m12)
        ery = 0.5 * (m02 - m20)
        erz = 0.5 * (m10 - m01)
        # desired rate: the yaw rate about the desired z, seen in the body frame (M^T e3 * rate)
        yr = setpoint.yaw_rate_rad_s
        ewx, ewy, ewz = wx - m20 * yr, wy - m21 * yr, wz - m22 * yr

        jx, jy, jz = self._j
        alx = -gains.kr_rp_1_s2 * erx - gains.kw_rp_1_s * ewx
        aly = -gains.kr_rp_1_s2 * ery - gains.kw_rp_1_s * ewy
        alz = -gains.kr_yaw_1_s2 * erz - gains.kw_yaw_1_s * ewz
        # tau = J alpha + w x (J w)
        tx = jx * alx + (wy * jz * wz - wz * jy * wy)
        ty = jy * aly + (wz * jx * wx - wx * jz * wz)
        tz = jz * alz + (wx * jy * wy - wy * jx * wx)
        return thrust, tx, ty, tz

    def motor_thrusts(
        self, state: DroneState, setpoint: Setpoint, out: np.ndarray | None = None
    ) -> np.ndarray:
        """(4,) rotor thrust commands in N, each in [0, max_thrust_n]; written into ``out``."""
        f = self.mixer.mix_floats(*self.wrench(state, setpoint))
        if out is None:
            return np.array(f)
        out[0], out[1], out[2], out[3] = f
        return out

    compute = motor_thrusts
    """Alias of ``motor_thrusts`` (the name the episode loop uses)."""


def _floats3(v: np.ndarray | tuple[float, float, float]) -> list[float]:
    """Three plain floats from an array or a sequence."""
    return v.tolist() if isinstance(v, np.ndarray) else [float(v[0]), float(v[1]), float(v[2])]
