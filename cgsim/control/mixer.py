"""Motor mixer: collective thrust + body torques -> four rotor thrusts, with priority saturation.

When the demanded wrench is not reachable within ``[0, max_thrust_n]`` per rotor, the mixer gives
up authority in a fixed order, so the drone keeps its attitude when thrust saturates:

1. roll/pitch torque is kept whole if the rotors' range can hold it, else scaled down as a pair
   (direction and sign kept);
2. collective thrust is moved (up or down) just enough to fit that roll/pitch differential;
3. yaw torque gets what headroom is left (scaled, sign kept).

The hot path works on plain floats: numpy on 4-element arrays costs more than the arithmetic.
"""

from __future__ import annotations

import numpy as np

from cgsim.errors import ConfigError
from cgsim.types import VehicleParams


class Mixer:
    """Allocates (thrust, torque_b) to rotors for a quadrotor described by ``VehicleParams``."""

    def __init__(self, params: VehicleParams) -> None:
        if len(params.rotor_xy_b) != 4 or len(params.yaw_torque_per_thrust_m) != 4:
            raise ConfigError(
                f"Mixer: expects 4 rotors, got {len(params.rotor_xy_b)} positions and "
                f"{len(params.yaw_torque_per_thrust_m)} yaw coefficients"
            )
        if not params.max_thrust_n > 0:
            raise ConfigError(f"Mixer: max_thrust_n must be > 0, got {params.max_thrust_n}")
        xy = np.asarray(params.rotor_xy_b, dtype=float)
        # wrench = A @ f: thrust = sum f, tau_x = sum y f, tau_y = -sum x f, tau_z = sum k f
        self.allocation = np.vstack(
            [np.ones(4), xy[:, 1], -xy[:, 0], np.asarray(params.yaw_torque_per_thrust_m, float)]
        )
        if abs(np.linalg.det(self.allocation)) < 1e-12:
            raise ConfigError("Mixer: rotor layout cannot produce independent roll, pitch and yaw")
        inv = np.linalg.inv(self.allocation)
        if not np.allclose(inv[:, 0], 0.25, atol=1e-9):
            raise ConfigError(
                f"Mixer: rotors must share collective thrust equally (centre of mass at the rotor "
                f"centroid), got per-rotor shares {inv[:, 0].round(4).tolist()}"
            )
        # per-rotor coefficients of each wrench component, as plain floats for the hot path
        self._c_roll = tuple(float(v) for v in inv[:, 1])
        self._c_pitch = tuple(float(v) for v in inv[:, 2])
        self._c_yaw = tuple(float(v) for v in inv[:, 3])
        self.max_thrust_n = float(params.max_thrust_n)

    def mix_floats(
        self, thrust_n: float, tau_x: float, tau_y: float, tau_z: float
    ) -> tuple[float, float, float, float]:
        """Rotor thrusts (N) for the wrench, saturated by priority; every value in [0, max]."""
        f_max = self.max_thrust_n
        cr, cp, cy = self._c_roll, self._c_pitch, self._c_yaw
        # 1. roll/pitch differential, scaled as a pair to fit the rotors' range
        d0 = cr[0] * tau_x + cp[0] * tau_y
        d1 = cr[1] * tau_x + cp[1] * tau_y
        d2 = cr[2] * tau_x + cp[2] * tau_y
        d3 = cr[3] * tau_x + cp[3] * tau_y
        d_hi = max(d0, d1, d2, d3)
        d_lo = min(d0, d1, d2, d3)
        spread = d_hi - d_lo
        if spread > f_max:
            s = f_max / spread
            d0 *= s
            d1 *= s
            d2 *= s
            d3 *= s
            d_hi *= s
            d_lo *= s
        # 2. collective: equal share per rotor (allocation row of ones), moved into the
        #    band where base + d_i stays in [0, f_max] for every rotor
        base = 0.25 * thrust_n
        lo, hi = -d_lo, f_max - d_hi
        if base < lo:
            base = lo
        elif base > hi:
            base = hi
        # 3. yaw with the headroom left: largest s in [0, 1] keeping every rotor in range
        y0, y1, y2, y3 = cy[0] * tau_z, cy[1] * tau_z, cy[2] * tau_z, cy[3] * tau_z
        s = 1.0
        for d, y in ((d0, y0), (d1, y1), (d2, y2), (d3, y3)):
            f = base + d
            if y > 0.0:
                room = (f_max - f) / y
            elif y < 0.0:
                room = f / -y
            else:
                continue
            if room < s:
                s = room
        if s < 0.0:
            s = 0.0
        f0 = base + d0 + s * y0
        f1 = base + d1 + s * y1
        f2 = base + d2 + s * y2
        f3 = base + d3 + s * y3
        # rounding can leave a value a few ulp outside the range
        return (
            min(max(f0, 0.0), f_max),
            min(max(f1, 0.0), f_max),
            min(max(f2, 0.0), f_max),
            min(max(f3, 0.0), f_max),
        )

    def mix(self, thrust_n: float, torque_b_nm: np.ndarray) -> np.ndarray:
        """(4,) rotor thrusts (N) for collective ``thrust_n`` and body torque (3,) N m."""
        tx, ty, tz = (float(v) for v in torque_b_nm)
        return np.array(self.mix_floats(float(thrust_n), tx, ty, tz))

    def wrench(self, rotor_thrusts_n: np.ndarray) -> tuple[float, np.ndarray]:
        """Inverse map: (collective thrust N, (3,) body torque N m) produced by rotor thrusts."""
        w = self.allocation @ np.asarray(rotor_thrusts_n, dtype=float)
        return float(w[0]), w[1:].copy()
