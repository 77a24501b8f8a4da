"""The cg belief on its own: persistence over windows, the committed sample's consistency, fused
probabilities, and agreement as the fraction of samples that back the belief's value.

Predictions are built by hand (a ``Prediction`` is plain arrays), so each case states exactly
what the K samples say. Pure numpy, well under a second.
"""

from __future__ import annotations

import numpy as np

from cgsim.planning.cg_belief import FusedBelief, SampleBelief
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
