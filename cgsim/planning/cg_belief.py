"""The context-generative policy's belief about unobserved cells, kept over the whole world.

A prediction covers one window of the map at a time; the belief remembers every cell any window
predicted, so nothing reverts to "unknown = free" when the window moves on. Observed cells are
not the belief's business: the provider takes them from the current context, which always wins.

Two ways to keep it (``CgProviderConfig.belief``):

- ``"fused"`` (:class:`FusedBelief`, the default): each cell's P(occupied), blended over the
  predictions that covered it (the newest weighted by ``fusion_weight``); an obstacle where it
  reaches the confidence threshold.
- ``"sample"`` (:class:`SampleBelief`): one committed completion, a *sample* of a complete map as
  the paper plans on. Each prediction's K samples are scored against what the belief committed to
  before on cells that are still unobserved; the most consistent one (ties: the one closest to the
  samples' majority) replaces the belief inside the window. A sample closes a U whose depth the
  predictor is unsure of, where the mean over samples spreads the back wall thin; it also keeps
  every obstacle the sample hallucinated until the drone sees the cell.

``FusedBelief`` can also learn, during the flight, how far to trust the predictor on *this* map
(:class:`OnlineCalibration`): each predicted cell the drone later observes says whether its
probability came true, and the obstacle test uses the calibrated probability. A predictor that
fills unseen streets with a city's blocks is corrected by the first streets it gets wrong.

Both keep the *agreement* of each cell: the fraction of the K samples that give the cell the
value the belief holds (a predicted obstacle that every sample calls free has agreement 0). The
provider scales it into the planning map's reliability.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from cgsim.predict.base import Prediction


class Belief(Protocol):
    """What the provider needs from a belief (whole-map arrays, ``[iy, ix]``)."""

    predicted: np.ndarray  # (H, W) bool
    """Cells some prediction covered while they were unobserved."""
    version: int
    """Goes up whenever ``obstacles`` or ``agreement`` may have changed (a reader may keep what
    it derived from them until then)."""

    def update(self, prediction: Prediction, known: np.ndarray) -> None:
        """Fold one window's prediction in; ``known`` (H, W) marks the cells observed now."""
        ...

    def observe(self, known: np.ndarray, occupied: np.ndarray) -> None:
        """Learn from predicted cells observed since the last call (the context's arrays)."""
        ...

    def occupancy(self) -> np.ndarray:
        """(H, W) float32: P(occupied) the belief holds (0 where nothing was predicted)."""
        ...

    def obstacles(self) -> np.ndarray:
        """(H, W) bool: predicted cells the belief takes as blocked."""
        ...

    def agreement(self) -> np.ndarray:
        """(H, W) float32 in [0, 1]: fraction of the K samples that agree with the belief."""
        ...


class SampleBelief:
    """A committed completion: one persistent sample, replaced window by window by the new
    sample most consistent with it."""

    def __init__(self, shape: tuple[int, int]):
        self.predicted = np.zeros(shape, bool)
        self.committed = np.zeros(shape, bool)
        """(H, W) the committed sample's occupancy on predicted cells."""
        self._agreement = np.zeros(shape, np.float32)
        self.version = 0

    def update(self, prediction: Prediction, known: np.ndarray) -> None:
        self.version += 1
        region = prediction.region
        samples = prediction.samples  # (K, h, w)
        unknown = ~known[region]
        before = self.committed[region]
        prior = self.predicted[region] & unknown
        chosen = samples[_most_consistent(samples, unknown, prior, before)]
        committed = np.where(unknown, chosen, before)
        self.committed[region] = committed
        self.predicted[region] |= unknown
        agree = (samples == committed[None]).mean(axis=0, dtype=np.float32)
        self._agreement[region] = np.where(unknown, agree, self._agreement[region])

    def observe(self, known: np.ndarray, occupied: np.ndarray) -> None:
        pass  # a committed sample is 0 / 1: nothing to calibrate

    def occupancy(self) -> np.ndarray:
        return (self.predicted & self.committed).astype(np.float32)

    def obstacles(self) -> np.ndarray:
        return self.predicted & self.committed

    def agreement(self) -> np.ndarray:
        return self._agreement


class FusedBelief:
    """Blended probabilities: p <- (1 - a) p + a p_new on cells predicted before, p_new else;
    with ``calibration``, the obstacle test reads the calibrated probability."""

    def __init__(
        self,
        shape: tuple[int, int],
        threshold: float,
        fusion_weight: float,
        calibration: OnlineCalibration | None = None,
    ):
        self.predicted = np.zeros(shape, bool)
        self.threshold = float(threshold)
        self.fusion_weight = float(fusion_weight)
        self.calibration = calibration
        self._prob = np.zeros(shape, np.float32)
        self._vote = np.zeros(shape, np.float32)
        """The samples' obstacle vote, blended like the probability."""
        self._scored = np.zeros(shape, bool)
        """Predicted cells whose observation the calibration has counted."""
        self.version = 0

    def update(self, prediction: Prediction, known: np.ndarray) -> None:
        self.version += 1
        region = prediction.region
        unknown = ~known[region]
        seen_before = self.predicted[region]
        vote = prediction.samples.mean(axis=0, dtype=np.float32)
        a = np.where(seen_before, self.fusion_weight, 1.0).astype(np.float32)
        for arr, new in ((self._prob, prediction.prob), (self._vote, vote)):
            old = arr[region]
            arr[region] = np.where(unknown, (1.0 - a) * old + a * new, old)
        self.predicted[region] |= unknown

    def observe(self, known: np.ndarray, occupied: np.ndarray) -> None:
        if self.calibration is None:
            return
        # a cell's probability stops changing once it is observed (update skips known cells), so
        # what is counted is the belief's last word on it before the sensor saw it
        new = self.predicted & known & ~self._scored
        if new.any():
            self.calibration.record(self._prob[new], occupied[new])
            self._scored |= new
            self.version += 1  # the calibrated probabilities move

    def occupancy(self) -> np.ndarray:
        return np.where(self.predicted, self._belief_prob(), 0.0).astype(np.float32)

    def obstacles(self) -> np.ndarray:
        return self.predicted & (self._belief_prob() >= self.threshold)

    def _belief_prob(self) -> np.ndarray:
        """The fused probability, calibrated when a calibration is kept (every cell)."""
        return self._prob if self.calibration is None else self.calibration.apply(self._prob)

    def agreement(self) -> np.ndarray:
        agree = np.where(self.obstacles(), self._vote, 1.0 - self._vote)
        return np.where(self.predicted, agree, 0.0).astype(np.float32)


class OnlineCalibration:
    """How often the predictor's probabilities come true on the map being flown.

    Probabilities fall into ``n_bins`` equal bins; each bin's calibrated value is the observed
    occupied fraction of its cells, shrunk towards the bin's centre by ``prior_cells`` pseudo-cells
    (so a handful of observations moves it little), then fitted non-decreasing over the bins (a
    higher predicted probability never means less likely occupied; weighted isotonic regression,
    so a well-observed bin pulls its sparsely observed neighbours along); a probability is moved
    by its bin's correction. Counted cells are the ones the sensor reaches: a predicted block's
    surface, not its inside, so a wrongly predicted street weighs more than a rightly predicted
    building; the bias is towards trusting predictions less.
    """

    def __init__(self, n_bins: int, prior_cells: float):
        self.n_bins = int(n_bins)
        self.prior_cells = float(prior_cells)
        self.centres = (np.arange(self.n_bins, dtype=np.float64) + 0.5) / self.n_bins
        self.total = np.zeros(self.n_bins)
        self.occupied = np.zeros(self.n_bins)

    def _bins(self, prob: np.ndarray) -> np.ndarray:
        return np.clip((prob * self.n_bins).astype(np.int64), 0, self.n_bins - 1)

    def record(self, prob: np.ndarray, occupied: np.ndarray) -> None:
        """Count cells predicted at ``prob`` that were then observed ``occupied`` (1-D arrays)."""
        bins = self._bins(np.asarray(prob))
        self.total += np.bincount(bins, minlength=self.n_bins)
        hits = np.asarray(occupied, float)
        self.occupied += np.bincount(bins, weights=hits, minlength=self.n_bins)

    def table(self) -> np.ndarray:
        """(n_bins,) the calibrated probability of each bin."""
        weight = self.total + self.prior_cells
        raw = (self.occupied + self.prior_cells * self.centres) / weight
        return _isotonic(raw, weight)

    def apply(self, prob: np.ndarray) -> np.ndarray:
        """``prob`` moved by its bin's correction (float32, same shape; unchanged before any
        observation, as each bin starts at its centre)."""
        shift = (self.table() - self.centres).astype(np.float32)
        return np.clip(prob + shift[self._bins(prob)], 0.0, 1.0).astype(np.float32)


def _most_consistent(
    samples: np.ndarray, unknown: np.ndarray, prior: np.ndarray, committed: np.ndarray
) -> int:
    """Index of the sample that contradicts the committed cells ``prior`` least; ties go to the
    sample closest to the majority of all K on the ``unknown`` cells (the medoid)."""
    contradictions = (samples[:, prior] != committed[prior]).sum(axis=1)
    majority = samples.mean(axis=0) >= 0.5
    off_majority = (samples[:, unknown] != majority[unknown]).sum(axis=1)
    score = contradictions.astype(np.int64) * (int(unknown.sum()) + 1) + off_majority
    return int(np.argmin(score))


def _isotonic(values: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """The non-decreasing sequence nearest ``values`` in weighted least squares (pool adjacent
    violators)."""
    blocks: list[list[float]] = []  # [mean, weight, count]
    for v, w in zip(values.tolist(), weights.tolist(), strict=True):
        blocks.append([v, w, 1])
        while len(blocks) > 1 and blocks[-2][0] > blocks[-1][0]:
            v2, w2, n2 = blocks.pop()
            v1, w1, n1 = blocks.pop()
            blocks.append([(v1 * w1 + v2 * w2) / (w1 + w2), w1 + w2, n1 + n2])
    return np.concatenate([np.full(int(n), m) for m, _, n in blocks])
