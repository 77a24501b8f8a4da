"""B-spline trajectory optimisation of the RRT* path and its time parametrisation.

The polyline is resampled into the control points of a clamped uniform cubic B-spline; the free
control points minimise smoothness (second differences) + clearance (a hinge on the obstacle
distance field, read bilinearly at curve samples) + fidelity to the RRT* path, by accelerated
gradient descent with analytic gradients. The curve is then timed with a speed profile limited
by the speed limit, the acceleration limit (start, stop at the goal) and curvature, and sampled
every ``dt``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.interpolate import BSpline

from cgsim.planning.config import BsplineConfig
from cgsim.types import GridFrame

_DEGREE = 3
_SAMPLES_PER_SPAN = 3
_CONVERGED_M = 1e-3
"""The descent stops once no control point moves this far in a step (at k = 0: the initial
control points are already optimal). A millimetre is a hundredth of a map cell; iterating on to
1e-5 m cost a third of the smoothing time for no visible change."""
_FIXED_TAIL_M = 1.0
"""Length of polyline kept after the optimised part so the spline ends on the path."""


@dataclass(frozen=True)
class GoalClearance:
    """The goal and its clearance: the one place a path must end, however near a wall it is.

    Every clearance target (the B-spline's ``clearance_m``, the reward's ``safe_distance_m``)
    is capped at ``clearance_m + |p - goal|`` for a point p: at the goal it asks no more than the
    goal has, and the cap grows 1 m per metre away from it. Without the cap a goal 0.3 m from a
    wall, with targets of 0.45-0.5 m, is an equilibrium the drone hovers short of, outside the
    goal tolerance.
    """

    xy: np.ndarray  # (2,) world, m
    clearance_m: float
    """Distance from the goal to the nearest obstacle (as the planning map's distance field)."""

    @classmethod
    def at(cls, xy: np.ndarray, distance_m: np.ndarray, frame: GridFrame) -> GoalClearance:
        xy = np.asarray(xy, dtype=float)
        return cls(xy, float(frame.lookup(distance_m, xy, 0.0)))

    def cap(self, target_m: float, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """``target_m`` capped at the goal's clearance plus the distance to the goal."""
        gx, gy = float(self.xy[0]), float(self.xy[1])
        return np.minimum(target_m, self.clearance_m + np.hypot(x - gx, y - gy))


@dataclass
class SmoothPath:
    """The optimised curve, densely sampled."""

    curve_xy: np.ndarray  # (N, 2) world, m, from start to goal
    linked: np.ndarray  # (N,) bool: on the straight link RRT* could not reach
    control_xy: np.ndarray  # (n, 2) control points


def resample_polyline(path_xy: np.ndarray, spacing_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Points every ``spacing_m`` along a polyline (ends kept) and their arc lengths."""
    p = np.asarray(path_xy, dtype=float)
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    total = s[-1]
    n = max(2, int(np.ceil(total / spacing_m)) + 1)
    s_new = np.linspace(0.0, total, n)
    return np.stack([np.interp(s_new, s, p[:, 0]), np.interp(s_new, s, p[:, 1])], axis=1), s_new


@lru_cache(maxsize=256)
def _basis(n_ctrl: int, n_samples: int) -> np.ndarray:
    """(S, n) dense design matrix of a clamped uniform cubic B-spline at uniform parameters.

    Cached (read-only): a replan reuses the few sizes its path lengths give.
    """
    n_inner = n_ctrl - _DEGREE - 1
    knots = np.concatenate(
        [np.zeros(_DEGREE + 1), np.linspace(0, 1, n_inner + 2)[1:-1], np.ones(_DEGREE + 1)]
    )
    u = np.linspace(0.0, 1.0, n_samples)
    u[-1] = 1.0 - 1e-12  # the design matrix needs u inside the base interval
    basis = BSpline.design_matrix(u, knots, _DEGREE).toarray()
    basis.flags.writeable = False
    return basis


def smooth_path(
    path_xy: np.ndarray,
    reachable: int,
    distance_m: np.ndarray,
    frame: GridFrame,
    cfg: BsplineConfig,
    out_spacing_m: float = 0.05,
    goal: GoalClearance | None = None,
) -> SmoothPath:
    """Optimise a B-spline along ``path_xy``; vertices from ``reachable`` on are the straight link.

    ``distance_m`` is the planning map's obstacle distance field (metres, same frame). The link
    part gets no clearance term: it crosses obstacles by construction. Near the goal (the path's
    end unless ``goal`` says otherwise) the clearance target relaxes to what the goal has (see
    :class:`GoalClearance`).
    """
    path_xy = np.asarray(path_xy, dtype=float)
    if goal is None:
        goal = GoalClearance.at(path_xy[-1], distance_m, frame)
    seg = np.linalg.norm(np.diff(path_xy, axis=0), axis=1)
    s_vertices = np.concatenate([[0.0], np.cumsum(seg)])
    cut_m = cfg.optimise_length_m + _FIXED_TAIL_M
    if s_vertices[-1] > cut_m + _FIXED_TAIL_M:
        # Only the first part is optimised, so only it is a spline: the rest stays the polyline
        # (densified) and is re-smoothed as the drone comes nearer. This keeps the cost per
        # replan independent of the distance to the goal.
        return _smooth_prefix(
            path_xy, s_vertices, reachable, cut_m, distance_m, frame, cfg, out_spacing_m, goal
        )
    s_link = s_vertices[max(0, reachable - 1)] if reachable < len(path_xy) else np.inf
    ctrl0, s_ctrl = resample_polyline(path_xy, cfg.control_spacing_m)
    short = len(ctrl0) < _DEGREE + 1
    if short:  # shorter than two control spacings: collinear control points for a cubic
        ctrl0, s_ctrl = resample_polyline(path_xy, max(seg.sum(), 1e-6) / _DEGREE)
    n = len(ctrl0)
    total = s_ctrl[-1]
    free = (s_ctrl > 0) & (s_ctrl < min(total, cfg.optimise_length_m)) & (s_ctrl < s_link)
    free[0] = free[-1] = False
    if short:
        # Nothing to smooth on a straight span this short; moving its two inner control points
        # (clearance pushes at a goal near a wall) bends it into a hook at the start, and the
        # curvature speed limit then holds the drone near standstill replan after replan.
        free[:] = False
    n_samples = max(2, _SAMPLES_PER_SPAN * n)
    basis = _basis(n, n_samples)
    ctrl = ctrl0.copy()
    if free.any() and cfg.max_iterations > 0:
        # curve samples of the linked part carry no clearance term
        s_samples = basis @ s_ctrl
        clear_mask = (s_samples < s_link).astype(float)
        ctrl = _optimise(ctrl0, free, basis, clear_mask, distance_m, frame, cfg, goal)
    n_out = max(2, int(np.ceil(total / out_spacing_m)) + 1)
    dense_basis = _basis(n, n_out)
    curve = dense_basis @ ctrl
    curve[0], curve[-1] = path_xy[0], path_xy[-1]
    linked = (dense_basis @ s_ctrl) >= s_link
    return SmoothPath(curve, linked, ctrl)


def _smooth_prefix(
    path_xy: np.ndarray,
    s_vertices: np.ndarray,
    reachable: int,
    cut_m: float,
    distance_m: np.ndarray,
    frame: GridFrame,
    cfg: BsplineConfig,
    out_spacing_m: float,
    goal: GoalClearance,
) -> SmoothPath:
    """Smooth the first ``cut_m`` of the path; append the rest as a dense polyline."""
    k = int(np.searchsorted(s_vertices, cut_m))  # first vertex beyond the cut
    cut_point = path_xy[k - 1] + (path_xy[k] - path_xy[k - 1]) * (
        (cut_m - s_vertices[k - 1]) / max(s_vertices[k] - s_vertices[k - 1], 1e-12)
    )
    head = np.vstack([path_xy[:k], cut_point])
    head_reachable = min(reachable, k) if reachable < k else len(head)
    smooth_head = smooth_path(head, head_reachable, distance_m, frame, cfg, out_spacing_m, goal)
    tail = np.vstack([cut_point, path_xy[k:]])
    tail_dense, s_tail = resample_polyline(tail, out_spacing_m)
    s_link = s_vertices[max(0, reachable - 1)] if reachable < len(path_xy) else np.inf
    tail_linked = (cut_m + s_tail) >= s_link
    return SmoothPath(
        np.vstack([smooth_head.curve_xy, tail_dense[1:]]),
        np.concatenate([smooth_head.linked, tail_linked[1:]]),
        smooth_head.control_xy,
    )


def _optimise(
    ctrl0: np.ndarray,
    free: np.ndarray,
    basis: np.ndarray,
    clear_mask: np.ndarray,
    distance_m: np.ndarray,
    frame: GridFrame,
    cfg: BsplineConfig,
    goal: GoalClearance,
) -> np.ndarray:
    """Nesterov-accelerated gradient descent on the free control points (fixed iteration count).

    A hand-rolled first-order method: the problem is small and smooth, and a fixed step from the
    quadratic terms' Lipschitz bound keeps each replan's cost predictable.
    """
    ds2 = cfg.control_spacing_m**2
    n = len(ctrl0)
    idx = np.flatnonzero(free)
    sample_w = clear_mask * (cfg.clearance_weight * n / max(1, basis.shape[0]))
    # Lipschitz bound: ||D2^T D2|| <= 16, ||B^T W B|| <= max(W) * ||B||_1 ||B||_inf, |grad d| <= 1
    b_norm = float(np.abs(basis).sum(axis=0).max() * np.abs(basis).sum(axis=1).max())
    lip = 32 * cfg.smoothness_weight / ds2 + 2 * cfg.fidelity_weight
    lip += 2 * float(sample_w.max(initial=0.0)) * b_norm
    step = 1.0 / max(lip, 1e-9)
    # The quadratic terms' gradient is linear, A x - b0 (fidelity + second differences), and
    # only the free rows are ever used; the step is folded in. The hinge's gradient needs the
    # distance field's bilinear value and slope at the curve samples (see GridFrame.bilinear),
    # inlined here because it runs max_iterations times per replan.
    d2 = np.zeros((max(n - 2, 0), n))
    if n >= 3:
        rows = np.arange(n - 2)
        d2[rows, rows], d2[rows, rows + 1], d2[rows, rows + 2] = 1.0, -2.0, 1.0
    quad = 2 * cfg.fidelity_weight * np.eye(n) + (2 * cfg.smoothness_weight / ds2) * (d2.T @ d2)
    quad_free = step * quad[idx]  # (m, n)
    offset_free = step * 2 * cfg.fidelity_weight * ctrl0[idx]  # (m, 2)
    hinge_free = (-2 * step) * basis.T[idx] * sample_w[None, :]  # (m, S)
    h, w = frame.shape
    inv = 1.0 / frame.resolution_m
    ox = frame.origin_xy[0] * inv + 0.5
    oy = frame.origin_xy[1] * inv + 0.5
    x_hi, y_hi = max(w - 1.000001, 0.0), max(h - 1.000001, 0.0)
    # the field as it is (float32 from the cache): only the four corners gathered per sample
    # are converted to float64, which gives the values a float64 copy of the field would
    flat = np.asarray(distance_m).ravel()
    dx = 1 if w > 1 else 0
    dy = w if h > 1 else 0
    corners = np.array([0, dx, dy, dx + dy], dtype=np.intp)[:, None]  # f00, f10, f01, f11
    clearance_m = cfg.clearance_m

    def move(ctrl: np.ndarray) -> np.ndarray:
        """The gradient step (m, 2) of the free control points."""
        pts = basis @ ctrl
        gx = pts[:, 0] * inv - ox
        gy = pts[:, 1] * inv - oy
        np.clip(gx, 0.0, x_hi, out=gx)
        np.clip(gy, 0.0, y_hi, out=gy)
        x0 = gx.astype(np.intp)
        y0 = gy.astype(np.intp)
        fx = gx - x0
        fy = gy - y0
        f00, f10, f01, f11 = flat[(y0 * w + x0) + corners].astype(np.float64, copy=False)
        sx0 = f10 - f00
        sx1 = f11 - f01
        bottom = f00 + sx0 * fx
        rise = f01 + sx1 * fx - bottom
        target = goal.cap(clearance_m, pts[:, 0], pts[:, 1])
        viol = target - (bottom + rise * fy)  # hinge on clearance at curve samples
        np.maximum(viol, 0.0, out=viol)
        viol *= inv
        slope = np.empty((len(pts), 2))
        slope[:, 0] = (sx0 + (sx1 - sx0) * fy) * viol
        slope[:, 1] = rise * viol
        return quad_free @ ctrl - offset_free + hinge_free @ slope

    x = ctrl0.copy()
    y = x.copy()
    for k in range(cfg.max_iterations):
        mv = move(y)
        if np.abs(mv).max(initial=0.0) < _CONVERGED_M:
            break  # converged (at k = 0: already optimal, e.g. a straight path with clearance)
        x_new = y.copy()
        x_new[idx] -= mv
        y = x_new + (k / (k + 3)) * (x_new - x)
        x = x_new
    return x


def time_parametrise(
    curve_xy: np.ndarray,
    dt_s: float,
    n_steps: int,
    speed_max_m_s: float,
    accel_max_m_s2: float,
    start_speed_m_s: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Positions (n_steps, 2) at t = dt, 2 dt, ... along the curve, and their arc lengths (m).

    The speed profile obeys v <= speed_max, |dv/dt| <= accel_max (forward and backward passes)
    and v^2 * curvature <= accel_max; it comes to rest at the curve's end and holds it.
    """
    c = np.asarray(curve_xy, dtype=float)
    seg = np.linalg.norm(np.diff(c, axis=0), axis=1)
    keep = np.concatenate([[True], seg > 1e-9])
    c = c[keep]
    if len(c) < 2:
        return np.repeat(c[:1], n_steps, axis=0), np.zeros(n_steps)
    seg = np.linalg.norm(np.diff(c, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    # only the reachable part matters: horizon distance plus a braking distance to spare
    reach_m = speed_max_m_s * dt_s * n_steps + speed_max_m_s**2 / accel_max_m_s2 + 0.5
    stops_at_end = s[-1] <= reach_m
    if not stops_at_end:
        cut = int(np.searchsorted(s, reach_m)) + 1
        c, s, seg = c[:cut], s[:cut], seg[: cut - 1]
    v_lim = np.full(len(c), speed_max_m_s)
    if len(c) >= 3:
        kappa = _curvature(c, seg)
        v_lim[1:-1] = np.minimum(speed_max_m_s, np.sqrt(accel_max_m_s2 / np.maximum(kappa, 1e-9)))
    v = v_lim.copy()
    v[0] = min(start_speed_m_s, speed_max_m_s)
    for i in range(1, len(v)):  # forward: accelerate at most accel_max
        v[i] = min(v[i], np.sqrt(v[i - 1] ** 2 + 2 * accel_max_m_s2 * seg[i - 1]))
    if stops_at_end:
        v[-1] = 0.0
    for i in range(len(v) - 2, -1, -1):  # backward: brake to rest at the end
        v[i] = min(v[i], np.sqrt(v[i + 1] ** 2 + 2 * accel_max_m_s2 * seg[i]))
    dt_seg = 2 * seg / np.maximum(v[:-1] + v[1:], 1e-9)
    t = np.concatenate([[0.0], np.cumsum(dt_seg)])
    t_query = dt_s * np.arange(1, n_steps + 1)
    # constant acceleration within each segment (exact for the profile's v^2-linear pieces)
    seg_i = np.clip(np.searchsorted(t, t_query, side="right") - 1, 0, len(seg) - 1)
    tau = np.minimum(t_query - t[seg_i], dt_seg[seg_i])
    acc = (v[seg_i + 1] ** 2 - v[seg_i] ** 2) / np.maximum(2 * seg[seg_i], 1e-12)
    s_query = np.minimum(s[seg_i] + v[seg_i] * tau + 0.5 * acc * tau**2, s[seg_i + 1])
    s_query = np.where(t_query >= t[-1], s[-1], s_query)  # holds the end after arrival
    pos = np.stack([np.interp(s_query, s, c[:, 0]), np.interp(s_query, s, c[:, 1])], axis=1)
    return pos, s_query


def _curvature(c: np.ndarray, seg: np.ndarray) -> np.ndarray:
    """Curvature (1/m) at interior points from the turning angle over the mean segment length."""
    d0 = np.diff(c, axis=0)
    a, b = d0[:-1], d0[1:]
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    dot = np.einsum("ij,ij->i", a, b)
    angle = np.abs(np.arctan2(cross, dot))
    return angle / np.maximum(0.5 * (seg[:-1] + seg[1:]), 1e-9)
