"""Reference trajectories for scripted flights, and the guidance that follows one.

- ``WaypointTrajectory``: a quintic interpolating spline through waypoints (C4 inside, starting
  and ending at rest with zero acceleration), time-scaled so its peak speed and acceleration
  meet the given limits.
- ``FigureEightTrajectory`` (``figure_eight``): a lemniscate of Gerono at constant altitude whose
  phase rate ramps smoothly up from rest and back down.
- ``StepReference`` (``step_reference``): hold one point, then jump to another (controller tests).
- ``ScriptedGuidance``: satisfies ``cgsim.run.guidance.Guidance`` by sampling a trajectory.

``sample`` runs at the physics rate, so it evaluates polynomials on plain floats.
"""

from __future__ import annotations

import bisect
import math
from typing import Protocol

import numpy as np

from cgsim.errors import ConfigError
from cgsim.types import NO_OUTPUT, DroneState, GuidanceOutput, Setpoint


class Trajectory(Protocol):
    duration_s: float
    """After this the reference holds its final point."""

    def sample(self, t_s: float) -> Setpoint:
        """The reference at ``t_s`` (seconds from the trajectory's start)."""


class WaypointTrajectory:
    """Smooth trajectory through ``waypoints_w`` (M, 3), from rest to rest.

    One quintic Hermite segment per pair of waypoints, so the curve passes through every
    waypoint and stays close to the polyline (a single global interpolating spline overshoots
    by metres on uneven spacing). At an interior waypoint the velocity points along the bisector
    of the two segments, with a magnitude that shrinks with the turn angle (full speed straight
    on, zero at a reversal), and the acceleration is zero: the curve is C1 with continuous
    acceleration (zero at the knots). Segment times follow the chord lengths; the whole timeline
    is then scaled so that the sampled peak speed equals ``max_speed_m_s`` or the peak
    acceleration ``max_acc_m_s2``, whichever binds.
    """

    def __init__(
        self,
        waypoints_w: np.ndarray,
        max_speed_m_s: float,
        max_acc_m_s2: float = 2.0,
        yaw_rad: float = 0.0,
    ) -> None:
        pts = np.asarray(waypoints_w, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 3 or not np.all(np.isfinite(pts)):
            raise ConfigError(
                f"WaypointTrajectory: waypoints_w must be finite (M, 3), got shape {pts.shape}"
            )
        for name, v in (("max_speed_m_s", max_speed_m_s), ("max_acc_m_s2", max_acc_m_s2)):
            if not (math.isfinite(v) and v > 0):
                raise ConfigError(f"WaypointTrajectory: {name} must be > 0, got {v}")
        # drop repeated points (zero-length segments would give repeated knot times)
        keep = np.concatenate(([True], np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-9))
        pts = pts[keep]
        if len(pts) < 2:
            raise ConfigError("WaypointTrajectory: needs at least two distinct waypoints")
        self.waypoints_w = pts
        self.yaw_rad = float(yaw_rad)
        seg = np.diff(pts, axis=0)
        seg_len = np.linalg.norm(seg, axis=1)
        self.length_m = float(seg_len.sum())
        unit = seg / seg_len[:, None]
        knot_vel_dir = np.zeros_like(pts)  # velocity per unit speed at each waypoint
        for i in range(1, len(pts) - 1):
            bisector = unit[i - 1] + unit[i]
            cos_turn = float(np.dot(unit[i - 1], unit[i]))
            norm = np.linalg.norm(bisector)
            if norm > 1e-9:
                knot_vel_dir[i] = bisector / norm * max(0.0, cos_turn) ** 0.5
        durations = seg_len / max_speed_m_s
        coef = _hermite_quintic_coefficients(pts, knot_vel_dir * max_speed_m_s, durations)
        v_peak, a_peak = _peaks(coef, durations)
        scale = max(v_peak / max_speed_m_s, math.sqrt(a_peak / max_acc_m_s2))
        durations = durations * scale
        coef = _hermite_quintic_coefficients(pts, knot_vel_dir * max_speed_m_s / scale, durations)
        self.knot_times_s = np.concatenate(([0.0], np.cumsum(durations)))
        self.duration_s = float(self.knot_times_s[-1])
        self._breaks = self.knot_times_s.tolist()
        self._n_pieces = len(durations)
        self._coef_array = coef  # (pieces, 3, 6): highest power first
        # coefficients per piece as plain floats: [piece][axis] -> (c5, c4, ..., c0)
        self._coef = [[tuple(coef[i, ax].tolist()) for ax in range(3)] for i in range(len(coef))]
        self._end = pts[-1].copy()

    def sample(self, t_s: float) -> Setpoint:
        if t_s >= self.duration_s:
            return Setpoint(self._end.copy(), yaw_rad=self.yaw_rad)
        t = max(t_s, 0.0)
        i = min(max(bisect.bisect_right(self._breaks, t) - 1, 0), self._n_pieces - 1)
        dt = t - self._breaks[i]
        pos, vel, acc = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
        for ax, c in enumerate(self._coef[i]):
            p = v = a = 0.0
            for ck in c:  # Horner for the value and its first and second derivative
                a = a * dt + 2.0 * v
                v = v * dt + p
                p = p * dt + ck
            pos[ax], vel[ax], acc[ax] = p, v, a
        return Setpoint(np.array(pos), np.array(vel), np.array(acc), self.yaw_rad)

    def sample_many(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Vectorised (pos, vel, acc), each (N, 3), at times ``t_s`` clipped to the duration."""
        t = np.clip(np.asarray(t_s, dtype=float), 0.0, self.duration_s)
        i = np.clip(np.searchsorted(self.knot_times_s, t, side="right") - 1, 0, self._n_pieces - 1)
        return _evaluate(self._coef_array[i], t - self.knot_times_s[i])


def _hermite_quintic_coefficients(
    pts: np.ndarray, vel: np.ndarray, durations: np.ndarray
) -> np.ndarray:
    """(pieces, 3, 6) coefficients, highest power first, of quintics with the given end
    positions and velocities and zero end accelerations over each duration."""
    out = np.zeros((len(durations), 3, 6))
    for i, T in enumerate(durations):
        # rows: p(0), v(0), a(0), p(T), v(T), a(T) for powers 5..0
        powers = np.arange(5, -1, -1)
        m = np.zeros((6, 6))
        m[0, 5], m[1, 4], m[2, 3] = 1.0, 1.0, 2.0
        m[3] = T**powers
        m[4] = np.where(powers >= 1, powers * T ** np.maximum(powers - 1, 0), 0.0)
        m[5] = np.where(powers >= 2, powers * (powers - 1) * T ** np.maximum(powers - 2, 0), 0.0)
        rhs = np.stack([pts[i], vel[i], np.zeros(3), pts[i + 1], vel[i + 1], np.zeros(3)])
        out[i] = np.linalg.solve(m, rhs).T
    return out


def _evaluate(coef: np.ndarray, dt: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position, velocity, acceleration (N, 3) of pieces ``coef`` (N, 3, 6) at offsets ``dt``."""
    p = np.zeros(coef.shape[:2])
    v = np.zeros_like(p)
    a = np.zeros_like(p)
    x = dt[:, None]
    for k in range(6):
        a = a * x + 2.0 * v
        v = v * x + p
        p = p * x + coef[:, :, k]
    return p, v, a


def _peaks(coef: np.ndarray, durations: np.ndarray, n: int = 512) -> tuple[float, float]:
    """Peak speed and acceleration over all pieces, sampled densely."""
    frac = np.linspace(0.0, 1.0, n)
    idx = np.repeat(np.arange(len(durations)), n)
    dt = (durations[:, None] * frac[None, :]).ravel()
    _, v, a = _evaluate(coef[idx], dt)
    return float(np.linalg.norm(v, axis=1).max()), float(np.linalg.norm(a, axis=1).max())


class FigureEightTrajectory:
    """Lemniscate of Gerono ``x = a sin(phi), y = (a/2) sin(2 phi)`` around ``centre_w``.

    The phase rate rises from 0 to ``omega`` over ``ramp_s`` (a quintic smoothstep, so the
    reference acceleration is continuous), holds for ``laps`` full loops' worth of phase, and
    ramps back to rest. Peak speed ``a * omega * sqrt(2)`` is reached at the crossing point.
    """

    def __init__(
        self,
        centre_w: np.ndarray,
        half_width_m: float,
        peak_speed_m_s: float,
        laps: float = 1.0,
        ramp_s: float = 2.0,
        yaw_rad: float = 0.0,
    ) -> None:
        c = np.asarray(centre_w, dtype=float)
        if c.shape != (3,) or not np.all(np.isfinite(c)):
            raise ConfigError(f"figure_eight: centre_w must be 3 finite numbers, got {centre_w}")
        for name, v in (
            ("half_width_m", half_width_m),
            ("peak_speed_m_s", peak_speed_m_s),
            ("laps", laps),
            ("ramp_s", ramp_s),
        ):
            if not (math.isfinite(v) and v > 0):
                raise ConfigError(f"figure_eight: {name} must be > 0, got {v}")
        self.centre_w = c
        self.half_width_m = float(half_width_m)
        self.omega_rad_s = peak_speed_m_s / (half_width_m * math.sqrt(2.0))
        self.ramp_s = float(ramp_s)
        self.yaw_rad = float(yaw_rad)
        # each ramp covers half the phase it would at full rate, so total phase = omega (T - ramp)
        self.duration_s = laps * 2.0 * math.pi / self.omega_rad_s + self.ramp_s

    def _phase(self, t: float) -> tuple[float, float, float]:
        """(phi, phi_dot, phi_ddot) at time t."""
        w, tr, T = self.omega_rad_s, self.ramp_s, self.duration_s
        t = min(max(t, 0.0), T)
        if t < tr:
            u = t / tr
            return w * tr * _smooth_int(u), w * _smooth(u), w / tr * _smooth_d(u)
        if t > T - tr:
            u = (T - t) / tr
            return w * (T - tr) - w * tr * _smooth_int(u), w * _smooth(u), -w / tr * _smooth_d(u)
        return w * tr * 0.5 + w * (t - tr), w, 0.0

    def sample(self, t_s: float) -> Setpoint:
        phi, dphi, ddphi = self._phase(t_s)
        a = self.half_width_m
        s1, c1, s2, c2 = math.sin(phi), math.cos(phi), math.sin(2 * phi), math.cos(2 * phi)
        cx, cy, cz = self.centre_w.tolist()
        # d/dphi and d2/dphi2 of (a sin phi, a/2 sin 2phi), chained with phi(t)
        dx, dy = a * c1, a * c2
        ddx, ddy = -a * s1, -2.0 * a * s2
        return Setpoint(
            np.array([cx + a * s1, cy + 0.5 * a * s2, cz]),
            np.array([dx * dphi, dy * dphi, 0.0]),
            np.array([ddx * dphi * dphi + dx * ddphi, ddy * dphi * dphi + dy * ddphi, 0.0]),
            self.yaw_rad,
        )


def figure_eight(
    centre_w: np.ndarray, half_width_m: float = 1.0, peak_speed_m_s: float = 1.0, **kwargs
) -> FigureEightTrajectory:
    """A figure-eight ``2 * half_width_m`` wide, ``half_width_m`` deep, in the plane z = centre."""
    return FigureEightTrajectory(centre_w, half_width_m, peak_speed_m_s, **kwargs)


def _smooth(u: float) -> float:
    """Quintic smoothstep 10u^3 - 15u^4 + 6u^5 (0 -> 1 with zero slope and curvature at ends)."""
    return u * u * u * (10.0 + u * (-15.0 + 6.0 * u))


def _smooth_d(u: float) -> float:
    return 30.0 * u * u * (1.0 - u) * (1.0 - u)


def _smooth_int(u: float) -> float:
    """Integral of the smoothstep from 0 to u (equals 0.5 at u = 1)."""
    return u * u * u * u * (2.5 + u * (-3.0 + u))


class StepReference:
    """Hold ``start_w`` until ``t_step_s``, then ``start_w + step_w``; no velocity feed-forward."""

    def __init__(
        self,
        start_w: np.ndarray,
        step_w: np.ndarray,
        t_step_s: float = 0.0,
        hold_s: float = 5.0,
        yaw_rad: float = 0.0,
    ) -> None:
        self.start_w = np.asarray(start_w, dtype=float).copy()
        self.end_w = self.start_w + np.asarray(step_w, dtype=float)
        if self.start_w.shape != (3,) or self.end_w.shape != (3,):
            raise ConfigError("step_reference: start_w and step_w must be 3-vectors")
        self.t_step_s = float(t_step_s)
        self.duration_s = self.t_step_s + float(hold_s)
        self.yaw_rad = float(yaw_rad)

    def sample(self, t_s: float) -> Setpoint:
        pos = self.start_w if t_s < self.t_step_s else self.end_w
        return Setpoint(pos.copy(), yaw_rad=self.yaw_rad)


def step_reference(
    start_w: np.ndarray,
    step_w: np.ndarray,
    t_step_s: float = 0.0,
    hold_s: float = 5.0,
    yaw_rad: float = 0.0,
) -> StepReference:
    """A position step of ``step_w`` (m) at ``t_step_s``, held ``hold_s`` after."""
    return StepReference(start_w, step_w, t_step_s, hold_s, yaw_rad)


class ScriptedGuidance:
    """Guidance that ignores observations and follows a fixed trajectory from t = 0."""

    replan_period_s = math.inf

    def __init__(self, trajectory: Trajectory) -> None:
        self.trajectory = trajectory

    def reset(self, world: object, rng: np.random.Generator) -> None:
        """Nothing to plan: the trajectory is fixed."""

    def update(self, t_s: float, state: DroneState, observation: object) -> GuidanceOutput:
        """Nothing to replan, predict or believe."""
        return NO_OUTPUT

    def setpoint(self, t_s: float) -> Setpoint:
        return self.trajectory.sample(t_s)
