"""The executed plan as a smooth reference in time: a C2 cubic spline through its positions.

The loop asks for a setpoint at every physics step, so evaluation is a segment lookup and one small
matrix product (no scipy call). The spline is clamped (start velocity given, rest at the end) on
uniform knots, so its tridiagonal system depends only on the number of points: its inverse is
cached and fitting a plan is two matrix products. Past the horizon the reference holds its last
point.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from cgsim.types import Setpoint


@lru_cache(maxsize=16)
def _interior_solver(n_points: int) -> np.ndarray:
    """Inverse of the (n-2, n-2) system m_{i-1} + 4 m_i + m_{i+1} = rhs_i of a clamped spline."""
    k = n_points - 2
    a = 4.0 * np.eye(k) + np.eye(k, k=1) + np.eye(k, k=-1)
    inv = np.linalg.inv(a)
    inv.flags.writeable = False
    return inv


def clamped_cubic_coefficients(
    points: np.ndarray, dt_s: float, start_vel: np.ndarray, end_vel: np.ndarray
) -> np.ndarray:
    """(N-1, 4, D) coefficients [a, b, c, d] of p(s) = ((a s + b) s + c) s + d per segment.

    The C2 cubic spline through ``points`` (N, D) at t = 0, dt, 2 dt, ... with first-derivative
    end conditions ``start_vel`` and ``end_vel`` (the same curve as scipy's ``CubicSpline`` with
    ``bc_type=((1, start_vel), (1, end_vel))``); ``s`` is the time within a segment.
    """
    p = np.asarray(points, dtype=float)
    n = len(p)
    h = float(dt_s)
    m = np.empty_like(p)  # knot velocities
    m[0] = start_vel
    m[-1] = end_vel
    if n > 2:
        rhs = (3.0 / h) * (p[2:] - p[:-2])
        rhs[0] -= m[0]
        rhs[-1] -= m[-1]
        m[1:-1] = _interior_solver(n) @ rhs
    dp = (p[1:] - p[:-1]) / h
    coef = np.empty((n - 1, 4, p.shape[1]))
    coef[:, 0] = (m[:-1] + m[1:] - 2.0 * dp) / h**2
    coef[:, 1] = (3.0 * dp - 2.0 * m[:-1] - m[1:]) / h
    coef[:, 2] = m[:-1]
    coef[:, 3] = p[:-1]
    return coef


class PlanTrajectory:
    """Position, velocity and acceleration of a planned 3D trajectory from time ``t0_s``."""

    def __init__(
        self,
        t0_s: float,
        dt_s: float,
        points_w: np.ndarray,
        start_vel_w: np.ndarray,
        yaw_rad: float = 0.0,
    ):
        """``points_w`` (N, 3) are the positions at t0, t0 + dt, ... (the first is the start).

        The spline leaves the start at ``start_vel_w`` and comes to rest at the last point, so a
        plan that is not replaced ends in a hover.
        """
        points_w = np.asarray(points_w, dtype=float)
        self.t0_s = float(t0_s)
        self.dt_s = float(dt_s)
        self.yaw_rad = float(yaw_rad)
        self.points_w = points_w
        self.duration_s = dt_s * (len(points_w) - 1)
        self._coef = clamped_cubic_coefficients(
            points_w, dt_s, np.asarray(start_vel_w, float), np.zeros(points_w.shape[1])
        )  # (N-1, 4, 3)
        self._n_seg = len(self._coef)

    @classmethod
    def hold(cls, t0_s: float, pos_w: np.ndarray, yaw_rad: float = 0.0) -> PlanTrajectory:
        """Hover at ``pos_w``."""
        p = np.asarray(pos_w, float)
        return cls(t0_s, 1.0, np.stack([p, p]), np.zeros(3), yaw_rad=yaw_rad)

    @classmethod
    def brake(
        cls, t0_s: float, pos_w: np.ndarray, vel_w: np.ndarray, decel_m_s2: float, dt_s: float
    ) -> PlanTrajectory:
        """Stop along the current velocity at constant ``decel_m_s2``, then hover."""
        p, v = np.asarray(pos_w, float), np.asarray(vel_w, float)
        speed = float(np.linalg.norm(v))
        if speed < 1e-6:
            return cls.hold(t0_s, p)
        t_stop = speed / decel_m_s2
        n = max(2, int(np.ceil(t_stop / dt_s)) + 2)
        t = np.minimum(dt_s * np.arange(n), t_stop)
        along = speed * t - 0.5 * decel_m_s2 * t**2
        return cls(t0_s, dt_s, p + np.outer(along, v / speed), v)

    def setpoint(self, t_s: float) -> Setpoint:
        tau = t_s - self.t0_s
        if tau >= self.duration_s:
            return Setpoint(self.points_w[-1].copy(), yaw_rad=self.yaw_rad)
        tau = max(tau, 0.0)
        i = min(int(tau / self.dt_s), self._n_seg - 1)
        s = tau - i * self.dt_s
        s2 = s * s
        # rows: d/ds^0, d/ds^1 and d/ds^2 of [s^3, s^2, s, 1]
        powers = np.array(
            ((s2 * s, s2, s, 1.0), (3.0 * s2, 2.0 * s, 1.0, 0.0), (6.0 * s, 2.0, 0.0, 0.0))
        )
        pva = powers @ self._coef[i]
        return Setpoint(pva[0], pva[1], pva[2], yaw_rad=self.yaw_rad)
