"""The ITBR sampler: importance weights, the default policy's spread and the action limits."""

import numpy as np
import pytest

from cgsim.planning.config import SigmaConfig
from cgsim.planning.sampler import (
    DefaultPolicy,
    effective_sample_size,
    importance_weights,
    limit_accel,
    rollout,
    sigma_schedule,
)


def test_weights_sum_to_one_and_ignore_constant_shift():
    rng = np.random.default_rng(0)
    j = rng.normal(0.0, 50.0, size=100)
    w = importance_weights(j, beta=0.04)
    assert w.sum() == pytest.approx(1.0, abs=1e-12)
    assert np.all(w > 0)
    np.testing.assert_allclose(importance_weights(j + 1e4, 0.04), w, rtol=1e-9)
    np.testing.assert_allclose(importance_weights(j - 3e5, 0.04), w, rtol=1e-9)


def test_weights_survive_huge_returns():
    w = importance_weights(np.array([-1e9, 0.0, 1e9]), beta=0.04)  # naive exp overflows
    assert np.all(np.isfinite(w)) and w[2] == pytest.approx(1.0)


def test_a_beta_near_the_float_limit_gives_one_hot_weights_not_nan():
    j = np.array([3.0, 7.5, -2.0, 7.4])
    w = importance_weights(j, beta=1e308)  # beta * J overflows; beta * (J - max J) does not
    assert np.all(np.isfinite(w)) and w.tolist() == [0.0, 1.0, 0.0, 0.0]


def test_large_beta_picks_the_best_sample():
    j = np.array([3.0, 7.5, -2.0, 7.4])
    w = importance_weights(j, beta=1e4)
    assert int(np.argmax(w)) == 1
    assert w[1] > 1 - 1e-12
    # and a tiny beta is nearly uniform: ESS close to L
    assert effective_sample_size(importance_weights(j, beta=1e-6)) > 3.999


def _policy(h: int = 30) -> DefaultPolicy:
    mean = np.tile([0.9, 0.0], (h, 1))
    return DefaultPolicy(np.zeros(2), mean, sigma_schedule(SigmaConfig(), h), 0.1)


def test_samples_respect_speed_and_accel_limits():
    pol = _policy()
    actions = pol.sample_actions(2000, np.random.default_rng(1), speed_max_m_s=1.0)
    speed = np.linalg.norm(actions, axis=-1)
    assert speed.max() <= 1.0 + 1e-9
    assert (speed > 0.999).mean() > 0.2  # mean 0.9 m/s + noise: the clip is active (0.41)
    np.testing.assert_allclose(actions[0], pol.mean_actions)  # sample 0 is the mean
    limited = limit_accel(actions, np.zeros(2), accel_max_m_s2=1.0, dt_s=0.1)
    dv = np.linalg.norm(np.diff(limited, axis=1, prepend=np.zeros((2000, 1, 2))), axis=-1)
    assert dv.max() <= 0.1 + 1e-9
    assert np.linalg.norm(limited, axis=-1).max() <= 1.0 + 1e-9


def test_covariance_grows_along_the_horizon():
    sig = sigma_schedule(SigmaConfig(start_m_s=0.02, end_m_s=0.3), 30)
    assert sig[0] == pytest.approx(0.02) and sig[-1] == pytest.approx(0.3)
    assert np.all(np.diff(sig) > 0)
    pol = DefaultPolicy(np.zeros(2), np.zeros((30, 2)), sig, 0.1)
    pos = rollout(pol.start_xy, pol.sample_actions(4000, np.random.default_rng(2), 10.0), 0.1)
    var = pos[1:].var(axis=0).mean(axis=1)  # (H,) empirical per-axis variance, mean excluded
    assert np.all(np.diff(var[::5]) > 0)
    assert var[0] < 1e-5 < var[-1]  # measured 4e-6 at k=0, 3.5e-2 at the horizon
    np.testing.assert_allclose(np.sqrt(var), pol.position_std(), rtol=0.1)


def test_rollout_integrates_actions():
    acts = np.ones((2, 5, 2)) * [0.5, -1.0]
    pos = rollout(np.array([1.0, 2.0]), acts, 0.2)
    np.testing.assert_allclose(pos[:, -1], [[1.5, 1.0], [1.5, 1.0]])


# --- beta matched to an ESS band, and the spread of the default sigma ----------------------------
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from cgsim.errors import ConfigError  # noqa: E402
from cgsim.planning.config import SamplerConfig  # noqa: E402
from cgsim.planning.sampler import ess_weights  # noqa: E402


@settings(max_examples=60, deadline=None)
@given(
    scale=st.floats(1e-3, 1e4),
    shape=st.sampled_from(["normal", "uniform", "outliers", "two_levels"]),
    seed=st.integers(0, 2**16),
    band=st.sampled_from([(10.0, 40.0), (5.0, 15.0), (20.0, 30.0)]),
    beta=st.floats(1e-4, 10.0),
)
def test_ess_mode_lands_in_the_band_for_any_spread_of_j(scale, shape, seed, band, beta):
    rng = np.random.default_rng(seed)
    if shape == "normal":
        j = rng.normal(0.0, 1.0, 100)
    elif shape == "uniform":
        j = rng.uniform(-1.0, 1.0, 100)
    elif shape == "outliers":  # a few collided samples far below the rest
        j = rng.normal(0.0, 0.05, 100)
        j[rng.choice(100, 7, replace=False)] = -40.0
    else:  # a few clearly better ones, the rest equal
        j = np.where(rng.random(100) < 0.3, 1.0, 0.0) + rng.normal(0.0, 1e-3, 100)
    j = j * scale - 50.0 * scale
    w, beta_eff = ess_weights(j, beta, band)
    ess = effective_sample_size(w)
    assert band[0] - 1e-9 <= ess <= band[1] + 1e-9, (ess, beta_eff)
    assert w.sum() == pytest.approx(1.0) and np.all(np.isfinite(w))
    np.testing.assert_allclose(w, importance_weights(j, beta_eff), rtol=1e-6, atol=1e-300)


def test_ess_mode_keeps_beta_inside_the_band_and_handles_flat_returns():
    j = np.random.default_rng(3).normal(0.0, 1.0, 100)
    # a beta already in the band is kept as is
    w0 = importance_weights(j, 1.2)  # ESS ~ L exp(-beta^2 var J) for normal J
    assert 10 <= effective_sample_size(w0) <= 40
    w, beta_eff = ess_weights(j, 1.2, (10.0, 40.0))
    assert beta_eff == 1.2 and np.array_equal(w, w0)
    # equal returns cannot be told apart: uniform weights, ESS = L
    w, beta_eff = ess_weights(np.full(100, -3.0), 0.04, (10.0, 40.0))
    np.testing.assert_allclose(w, 0.01)
    assert beta_eff == 0.04
    # 60 tied best samples: the ESS cannot drop below 60; it gets as close as it can
    j = np.r_[np.zeros(60), -np.ones(40)]
    w, _ = ess_weights(j, 0.04, (10.0, 40.0))
    assert effective_sample_size(w) == pytest.approx(60.0, rel=1e-6)


def test_fixed_mode_reproduces_the_papers_exp_beta_j_weights():
    from cgsim.planning import ItbrGuidance
    from cgsim.planning.config import ItbrConfig

    j = np.random.default_rng(4).normal(-30.0, 8.0, 100)
    expected = np.exp(0.04 * j) / np.exp(0.04 * j).sum()
    np.testing.assert_allclose(importance_weights(j, 0.04), expected, rtol=1e-12)
    cfg = ItbrConfig(sampler=SamplerConfig(beta_mode="fixed", beta=0.04))
    assert cfg.sampler.beta == 0.04 and cfg.sampler.beta_mode == "fixed"
    assert ItbrGuidance(cfg).last_beta == 0.04


def test_ess_target_is_checked():
    with pytest.raises(ConfigError, match="ess_target"):
        SamplerConfig(ess_target=(40.0, 10.0))
    with pytest.raises(ConfigError, match="ess_target"):
        SamplerConfig(num_samples=20, ess_target=(10.0, 40.0))
    with pytest.raises(ConfigError, match="beta_mode"):
        SamplerConfig(beta_mode="soft")  # type: ignore[arg-type]


@pytest.mark.parametrize("speed", [0.0, 0.5, 1.0])
def test_default_sigma_spreads_samples_at_least_0_3_m_at_the_horizon(speed):
    """Per-axis std of the sampled positions at the 3 s horizon, after the speed and acceleration
    limits, flying straight at ``speed`` (measured 0.33 m at 1 m/s, 0.45 m hovering); the paper's
    sigma gives 0.08-0.10 m."""
    cfg, h = SigmaConfig(), 30
    mean = np.tile([speed, 0.0], (h, 1))

    def spread(sigma_cfg: SigmaConfig) -> float:
        pol = DefaultPolicy(
            np.zeros(2), mean, sigma_schedule(sigma_cfg, h), 0.1, sigma_cfg.correlation
        )
        acts = pol.sample_actions(2000, np.random.default_rng(5), speed_max_m_s=1.0)
        acts = limit_accel(acts, np.array([speed, 0.0]), accel_max_m_s2=1.0, dt_s=0.1)
        end = rollout(pol.start_xy, acts, 0.1)[1:, -1]
        return float(np.sqrt(end.var(axis=0).mean()))

    assert spread(cfg) >= 0.3
    paper = SigmaConfig(start_m_s=0.02, end_m_s=0.3, correlation=0.0)
    assert spread(paper) < 0.11


def test_correlated_noise_matches_its_position_std():
    sig = sigma_schedule(SigmaConfig(), 30)
    pol = DefaultPolicy(np.zeros(2), np.zeros((30, 2)), sig, 0.1, correlation=0.9)
    acts = pol.sample_actions(4000, np.random.default_rng(6), speed_max_m_s=100.0)
    noise_std = acts[1:].std(axis=(0, 2))  # marginal per-step std: sigma_k smoothed (lags it)
    np.testing.assert_allclose(noise_std, np.linalg.norm(pol.noise_matrix(), axis=1), rtol=0.08)
    const = DefaultPolicy(np.zeros(2), np.zeros((30, 2)), np.full(30, 0.4), 0.1, 0.9)
    np.testing.assert_allclose(np.linalg.norm(const.noise_matrix(), axis=1), 0.4)
    pos = rollout(pol.start_xy, acts, 0.1)[1:]
    np.testing.assert_allclose(pos.std(axis=(0, 2)), pol.position_std(), rtol=0.08)
    # rho = 0 is the independent (paper's) noise, the same draws
    flat = DefaultPolicy(np.zeros(2), np.zeros((30, 2)), sig, 0.1, correlation=0.0)
    np.testing.assert_allclose(flat.noise_matrix(), np.diag(sig))
