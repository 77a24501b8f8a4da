"""The cg belief on its own: persistence over windows, the committed sample's consistency, fused
probabilities, and agreement as the fraction of samples that back the belief's value.

Predictions are built by hand (a ``Prediction`` is plain arrays), so each case states exactly
what the K samples say. Pure numpy, well under a second.
"""

from __future__ import annotations

import numpy as np
import pytest

from cgsim.planning.cg_belief import FusedBelief, OnlineCalibration, SampleBelief
from cgsim.predict.base import Prediction

SHAPE = (10, 12)
WIN_A = (slice(0, 10), slice(0, 6))
WIN_B = (slice(0, 10), slice(6, 12))


def _prediction(region, samples, prob=None) -> Prediction:
    samples = np.asarray(samples, bool)
    prob = samples.mean(axis=0) if prob is None else np.asarray(prob, np.float32)
    return Prediction(prob=prob.astype(np.float32), samples=samples, region=region)


def _wall(col: int, k: int = 1, width: int = 6) -> np.ndarray:
    """(k, 10, width) samples with a wall along column ``col`` of the window."""
    s = np.zeros((k, 10, width), bool)
    s[:, :, col] = True
    return s


def test_sample_belief_persists_when_the_window_moves():
    belief = SampleBelief(SHAPE)
    known = np.zeros(SHAPE, bool)
    belief.update(_prediction(WIN_A, _wall(2, k=3)), known)
    belief.update(_prediction(WIN_B, np.zeros((3, 10, 6), bool)), known)
    obstacles = belief.obstacles()
    assert obstacles[:, 2].all() and obstacles.sum() == 10  # window A's wall is still there
    assert belief.predicted.all()
    assert np.all(belief.agreement()[:, 2] == 1.0)  # all 3 samples backed it
    np.testing.assert_array_equal(belief.occupancy(), obstacles.astype(np.float32))


def test_sample_belief_keeps_the_sample_consistent_with_what_it_committed_to():
    belief = SampleBelief(SHAPE)
    known = np.zeros(SHAPE, bool)
    belief.update(_prediction(WIN_A, _wall(2)), known)  # committed: a wall at column 2
    # three new samples: two without the wall (the majority: 10 contradictions each), one with
    # it and half a new wall (5 contradictions)
    samples = np.zeros((3, 10, 6), bool)
    samples[1, :, 2] = True
    samples[1, :5, 4] = True
    belief.update(_prediction(WIN_A, samples), known)
    obstacles = belief.obstacles()
    assert obstacles[:, 2].all() and obstacles[:5, 4].all()  # sample 1, as a whole
    assert obstacles.sum() == 15
    np.testing.assert_allclose(belief.agreement()[:, 2], 1 / 3)  # one sample of three backs it
    np.testing.assert_allclose(belief.agreement()[:, 0], 1.0)  # all call column 0 free


def test_sample_belief_starts_from_the_sample_closest_to_the_majority():
    belief = SampleBelief(SHAPE)
    samples = np.zeros((3, 10, 6), bool)
    samples[0, :, 1] = True  # an outlier wall
    samples[1, :5, 3] = samples[2, :5, 3] = True  # two samples agree on half a wall
    belief.update(_prediction(WIN_A, samples), np.zeros(SHAPE, bool))
    obstacles = belief.obstacles()
    assert obstacles[:5, 3].all() and obstacles.sum() == 5
    np.testing.assert_allclose(belief.agreement()[:5, 3], 2 / 3)


def test_observed_cells_are_not_committed_and_stay_untouched():
    belief = SampleBelief(SHAPE)
    known = np.zeros(SHAPE, bool)
    known[:, 2] = True  # column 2 observed before the prediction
    belief.update(_prediction(WIN_A, _wall(2, k=2)), known)
    assert not belief.predicted[:, 2].any() and not belief.obstacles()[:, 2].any()
    # a cell committed earlier, observed since: a later prediction leaves its entry alone
    belief.update(_prediction(WIN_B, _wall(1, k=2)), np.zeros(SHAPE, bool))
    seen = known.copy()
    seen[:, 7] = True
    belief.update(_prediction(WIN_B, np.zeros((2, 10, 6), bool)), seen)
    assert belief.obstacles()[:, 7].all()  # the provider reads such cells from the context


def test_fused_belief_blends_and_persists():
    belief = FusedBelief(SHAPE, threshold=0.5, fusion_weight=0.5)
    known = np.zeros(SHAPE, bool)
    belief.update(_prediction(WIN_A, _wall(2, k=4), prob=np.full((10, 6), 0.8)), known)
    belief.update(_prediction(WIN_B, _wall(0, k=4), prob=np.full((10, 6), 0.1)), known)
    occ = belief.occupancy()
    np.testing.assert_allclose(occ[:, :6], 0.8)  # window A persists beside window B
    np.testing.assert_allclose(occ[:, 6:], 0.1)
    prob = np.full((10, 6), 0.2, np.float32)
    belief.update(_prediction(WIN_A, np.zeros((4, 10, 6), bool), prob=prob), known)
    np.testing.assert_allclose(belief.occupancy()[:, :6], 0.5)  # 0.5 * 0.8 + 0.5 * 0.2
    assert belief.obstacles()[:, :6].all()  # at the threshold
    assert not belief.obstacles()[:, 6:].any()


def test_agreement_is_low_where_no_sample_backs_the_predicted_value():
    """The inverted case: P(occupied) >= threshold but every sample calls the cell free."""
    belief = FusedBelief(SHAPE, threshold=0.5, fusion_weight=1.0)
    prob = np.full((10, 6), 0.7, np.float32)
    samples = np.zeros((4, 10, 6), bool)
    samples[:, :, 0] = True  # column 0: all four samples say occupied
    samples[:2, :, 1] = True  # column 1: two of four
    belief.update(_prediction(WIN_A, samples, prob=prob), np.zeros(SHAPE, bool))
    agree = belief.agreement()
    assert belief.obstacles()[:, :6].all()
    np.testing.assert_allclose(agree[:, 0], 1.0)
    np.testing.assert_allclose(agree[:, 1], 0.5)
    np.testing.assert_allclose(agree[:, 2:6], 0.0)  # obstacle by P, free in every sample
    assert np.all(agree[:, 6:] == 0.0)  # never predicted
    # a predicted free cell is backed by the samples that call it free
    belief.update(_prediction(WIN_B, samples, prob=np.zeros((10, 6))), np.zeros(SHAPE, bool))
    np.testing.assert_allclose(belief.agreement()[:, 6], 0.0)  # free by P, occupied in all
    np.testing.assert_allclose(belief.agreement()[:, 8], 1.0)


def test_calibration_starts_as_the_identity_and_learns_what_came_true():
    cal = OnlineCalibration(n_bins=10, prior_cells=10.0)
    prob = np.linspace(0.0, 1.0, 21, dtype=np.float32)
    np.testing.assert_allclose(cal.apply(prob), prob, atol=1e-6)  # nothing observed yet
    # cells at 0.2-0.3 that all turned out occupied raise that bin (and, to stay monotone,
    # pool with the bins above it that it overtook)
    cal.record(np.full(90, 0.25), np.ones(90, bool))
    raised = (90 + 10 * 0.25) / 100
    table = cal.table()
    # bins 2-7 pooled: (100 x 0.925 + 10 x (0.35 + ... + 0.75)) / 150 = 0.8 < 0.85 of bin 8
    np.testing.assert_allclose(table[2:8], 0.8)
    assert raised > 0.8
    np.testing.assert_allclose(table[8:], [0.85, 0.95])
    assert np.all(np.diff(table) >= 0)
    np.testing.assert_allclose(table[:2], [0.05, 0.15])
    # 100 cells predicted at 0.8-0.9 observed free: that bin and its sparsely observed
    # neighbours drop together (pooled), weighted by the cells behind each bin
    cal = OnlineCalibration(n_bins=10, prior_cells=10.0)
    cal.record(np.full(100, 0.85), np.zeros(100, bool))
    table = cal.table()
    assert np.all(np.diff(table) >= -1e-12)
    assert table[8] < 0.25 and table[9] == pytest.approx(0.95)  # measured 0.226
    assert cal.apply(np.array([0.82], np.float32))[0] < 0.25


def test_isotonic_fit_pools_violators_by_weight():
    from cgsim.planning.cg_belief import _isotonic

    pooled = _isotonic(np.array([0.1, 0.5, 0.3]), np.array([1.0, 1.0, 3.0]))
    np.testing.assert_allclose(pooled, [0.1, 0.35, 0.35])
    np.testing.assert_allclose(_isotonic(np.array([0.1, 0.2, 0.3]), np.ones(3)), [0.1, 0.2, 0.3])


def test_fused_belief_calibrated_drops_predictions_that_the_drone_saw_were_wrong():
    """A predictor that calls every unseen cell 0.7 occupied on a map where they are free: once
    the drone has seen enough of them free, the rest stop being obstacles."""
    cal = OnlineCalibration(n_bins=10, prior_cells=10.0)
    belief = FusedBelief(SHAPE, threshold=0.5, fusion_weight=1.0, calibration=cal)
    plain = FusedBelief(SHAPE, threshold=0.5, fusion_weight=1.0)
    known = np.zeros(SHAPE, bool)
    prob = np.full((10, 6), 0.7, np.float32)
    samples = np.ones((4, 10, 6), bool)
    for b in (belief, plain):
        b.update(_prediction(WIN_A, samples, prob=prob), known)
        b.update(_prediction(WIN_B, samples, prob=prob), known)
        assert b.obstacles().all()
    seen = known.copy()
    seen[:, :4] = True  # 40 predicted cells observed, all free
    occupied = np.zeros(SHAPE, bool)
    for b in (belief, plain):
        b.observe(seen, occupied)
    assert belief.occupancy()[0, 4] < 0.5
    assert not belief.obstacles()[:, 4:].any()  # the unseen rest: no longer obstacles
    assert plain.obstacles()[:, 4:].all()  # without calibration nothing changes
    np.testing.assert_allclose(plain.occupancy()[:, 4:], 0.7)
    # observed cells are counted once: observing the same cells again changes nothing
    before = cal.table().copy()
    belief.observe(seen, occupied)
    np.testing.assert_array_equal(cal.table(), before)
