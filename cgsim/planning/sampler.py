"""The default policy Q_t and the ITBR sampler: Gaussian action sequences and importance weights.

Q_t is a Gaussian over velocity-action sequences of a single integrator, x_{k+1} = x_k + u_k dt,
centred on the mean path's actions, with independent per-axis noise whose standard deviation
grows along the horizon (so the position covariance is small at the current state and grows to
the horizon). With ``sigma.correlation`` rho > 0 the noise of one axis is an AR(1) sequence
along the horizon, n_k = rho n_{k-1} + sqrt(1 - rho^2) sigma_k e_k (its marginal std is sigma_k
for a constant sigma and lags a growing one): a sample then leans consistently to one side
instead of jittering about the mean, so its position spread grows ~linearly instead of ~sqrt
along the horizon. The bounded-rational posterior is P*(u) ~ Q_t(u) exp(beta J(u)); with samples
from Q_t its importance weights are w_k = exp(beta J_k) / sum_j exp(beta J_j), with beta fixed or
chosen per replan so that the effective sample size 1 / sum w^2 lands in a target band
(:func:`ess_weights`).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from cgsim.planning.config import SigmaConfig


def sigma_schedule(cfg: SigmaConfig, horizon_steps: int, scale: float = 1.0) -> np.ndarray:
    """(H,) action standard deviation per step (m/s), from ``start`` growing to ``end``."""
    frac = np.arange(horizon_steps) / max(1, horizon_steps - 1)
    return scale * (cfg.start_m_s + (cfg.end_m_s - cfg.start_m_s) * frac**cfg.exponent)


@dataclass
class DefaultPolicy:
    """Q_t: a Gaussian over action sequences around the mean path."""

    start_xy: np.ndarray  # (2,) world, m
    mean_actions: np.ndarray  # (H, 2) m/s
    sigma: np.ndarray  # (H,) m/s, per axis
    dt_s: float
    correlation: float = 0.0
    """rho of the AR(1) noise along the horizon (0: independent steps)."""

    @classmethod
    def from_mean_positions(
        cls,
        start_xy: np.ndarray,
        mean_xy: np.ndarray,
        sigma: np.ndarray,
        dt_s: float,
        correlation: float = 0.0,
    ) -> DefaultPolicy:
        """Q_t whose mean rollout passes through ``mean_xy`` (H, 2) at t = dt, 2 dt, ..."""
        prev = np.vstack([np.asarray(start_xy, float)[None, :], mean_xy[:-1]])
        return cls(np.asarray(start_xy, float), (mean_xy - prev) / dt_s, sigma, dt_s, correlation)

    @property
    def horizon_steps(self) -> int:
        return int(self.mean_actions.shape[0])

    def noise_matrix(self) -> np.ndarray:
        """(H, H) lower-triangular A with noise = A e per axis (e standard normal).

        A[k, i] = rho^(k - i) c_i sigma_i, c_0 = 1, c_i = sqrt(1 - rho^2): the AR(1) recursion
        unrolled (a diagonal matrix of sigma for rho = 0).
        """
        return _noise_matrix(tuple(np.asarray(self.sigma, float).tolist()), float(self.correlation))

    def position_std(self) -> np.ndarray:
        """(H,) per-axis standard deviation of the position x_k (before speed clipping)."""
        if self.correlation == 0.0:
            return np.sqrt(np.cumsum(self.sigma**2)) * self.dt_s
        # x_k - mean_k = dt * sum_{j <= k} n_j = dt * (cumsum of A's rows) e
        pos = np.cumsum(self.noise_matrix(), axis=0) * self.dt_s
        return np.sqrt(np.sum(pos**2, axis=1))

    def sample_actions(
        self, n: int, rng: np.random.Generator, speed_max_m_s: float, include_mean: bool = True
    ) -> np.ndarray:
        """(n, H, 2) action sequences drawn from Q_t, each action clipped to the speed limit."""
        e = rng.standard_normal((n, self.horizon_steps, 2))
        if self.correlation == 0.0:
            noise = e * self.sigma[None, :, None]  # independent steps (the paper's Q_t)
        else:
            noise = self.noise_matrix() @ e  # (H, H) @ (n, H, 2): each axis along the horizon
        if include_mean:
            noise[0] = 0.0
        return clip_speed(self.mean_actions[None] + noise, speed_max_m_s)


@lru_cache(maxsize=64)
def _noise_matrix(sigma: tuple[float, ...], rho: float) -> np.ndarray:
    """The (read-only) AR(1) noise matrix of :meth:`DefaultPolicy.noise_matrix`, cached: the
    schedule only changes near the goal, where it shrinks."""
    h = len(sigma)
    k = np.arange(h)
    lag = k[:, None] - k[None, :]
    decay = np.where(lag >= 0, rho ** np.maximum(lag, 0), 0.0)
    c = np.full(h, np.sqrt(1.0 - rho**2))
    c[0] = 1.0
    out = decay * (c * np.asarray(sigma))[None, :]
    out.flags.writeable = False
    return out


def clip_speed(actions: np.ndarray, speed_max_m_s: float) -> np.ndarray:
    """Scale every action (..., 2) whose norm exceeds ``speed_max_m_s`` back onto the limit."""
    speed = np.linalg.norm(actions, axis=-1, keepdims=True)
    return actions * np.minimum(1.0, speed_max_m_s / np.maximum(speed, 1e-12))


def limit_accel(
    actions: np.ndarray, start_vel_xy: np.ndarray, accel_max_m_s2: float, dt_s: float
) -> np.ndarray:
    """Actions (..., H, 2) whose step-to-step change is at most ``accel_max * dt`` in norm.

    Each action is moved towards its sample value from the previous (filtered) action, starting at
    the current velocity, so every rollout is flyable from the current state; a convex
    combination of such sequences (the weighted mean) respects the same limit. Computed and
    returned in float64.
    """
    # each (x, y) pair viewed as one complex number: a third of the array operations per step,
    # the same arithmetic (hypot for the norm; a complex times a real multiplies each part)
    z = np.ascontiguousarray(actions, dtype=np.float64).view(np.complex128)[..., 0]
    out = np.empty_like(z)
    start = np.broadcast_to(np.asarray(start_vel_xy, np.float64), z.shape[:-1] + (2,))
    prev = np.ascontiguousarray(start).view(np.complex128)[..., 0].copy()
    dv_max = accel_max_m_s2 * dt_s
    for k in range(z.shape[-1]):
        dv = z[..., k] - prev
        scale = np.minimum(1.0, dv_max / np.maximum(np.hypot(dv.real, dv.imag), 1e-12))
        prev += dv * scale
        out[..., k] = prev
    return out.view(np.float64).reshape(z.shape + (2,))


def rollout(start_xy: np.ndarray, actions: np.ndarray, dt_s: float) -> np.ndarray:
    """Positions (..., H, 2) after each action of a single integrator started at ``start_xy``."""
    return np.asarray(start_xy)[..., None, :] + np.cumsum(actions, axis=-2) * dt_s


def importance_weights(returns: np.ndarray, beta: float) -> np.ndarray:
    """Normalised w_k = exp(beta J_k) (log-sum-exp: the max is subtracted before ``exp``)."""
    j = np.asarray(returns, dtype=float)
    # beta (J - max J) rather than beta J - max(beta J): a huge beta then gives -inf, never
    # inf - inf = NaN, and the weights become one-hot on the best sample
    with np.errstate(over="ignore", invalid="ignore"):
        z = beta * (j - j.max())
    z = np.where(np.isnan(z), -np.inf, z)
    z[np.argmax(j)] = 0.0
    w = np.exp(z)
    return w / w.sum()


def effective_sample_size(weights: np.ndarray) -> float:
    """1 / sum w^2: how many samples the weighted mean effectively rests on."""
    return float(1.0 / np.sum(np.square(weights)))


def ess_weights(
    returns: np.ndarray,
    beta: float,
    ess_band: tuple[float, float],
    max_iterations: int = 60,
) -> tuple[np.ndarray, float]:
    """Weights exp(beta_eff J) whose effective sample size lies in ``ess_band`` = (lo, hi).

    ``beta`` is kept while its ESS is already in the band; otherwise beta_eff is found by
    bisection on log(beta) (the ESS falls monotonically with beta), starting from the bracket
    [1e-3, 1e3] / std(J). Returns (weights, beta_eff). A band the returns cannot reach is
    approached as closely as they allow: equal returns stay uniform (ESS = L, beta kept), and
    ties at the maximum bound the ESS from below by their number (beta_eff = the bracket's top).
    Deterministic: it depends on the returns only.
    """
    j = np.asarray(returns, dtype=float)
    lo, hi = float(ess_band[0]), float(ess_band[1])
    w = importance_weights(j, beta)
    ess = effective_sample_size(w)
    if lo <= ess <= hi:
        return w, float(beta)
    spread = float(j.std())
    if not np.isfinite(spread) or spread <= 0.0:
        return w, float(beta)
    z = (j - j.max()) / spread  # <= 0, unit spread: beta_eff = t / std(J)
    log_lo, log_hi = np.log(1e-3), np.log(1e3)
    # ESS(t) decreases with t: too many effective samples -> sharpen, too few -> flatten
    if ess > hi:
        log_lo = min(max(np.log(beta * spread), log_lo), log_hi)
    else:
        log_hi = max(min(np.log(beta * spread), log_hi), log_lo)
    t = float(np.exp(log_hi))
    for _ in range(max_iterations):
        t = float(np.exp(0.5 * (log_lo + log_hi)))
        e = np.exp(t * z)
        w = e / e.sum()
        ess = effective_sample_size(w)
        if ess > hi:
            log_lo = np.log(t)
        elif ess < lo:
            log_hi = np.log(t)
        else:
            break
    else:  # unreachable band: the closer end of the bracket
        t = float(np.exp(log_hi if ess > hi else log_lo))
        e = np.exp(t * z)
        w = e / e.sum()
    return w, t / spread
