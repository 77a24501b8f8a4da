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

    def update(self, prediction: Prediction, known: np.ndarray) -> None:
        """Fold one window's prediction in; ``known`` (H, W) marks the cells observed now."""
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

    def update(self, prediction: Prediction, known: np.ndarray) -> None:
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

    def occupancy(self) -> np.ndarray:
        return (self.predicted & self.committed).astype(np.float32)

    def obstacles(self) -> np.ndarray:
        return self.predicted & self.committed

    def agreement(self) -> np.ndarray:
        return self._agreement


class FusedBelief:
    """Blended probabilities: p <- (1 - a) p + a p_new on cells predicted before, p_new else."""

    def __init__(self, shape: tuple[int, int], threshold: float, fusion_weight: float):
        self.predicted = np.zeros(shape, bool)
        self.threshold = float(threshold)
        self.fusion_weight = float(fusion_weight)
        self._prob = np.zeros(shape, np.float32)
        self._vote = np.zeros(shape, np.float32)
        """The samples' obstacle vote, blended like the probability."""

    def update(self, prediction: Prediction, known: np.ndarray) -> None:
        region = prediction.region
        unknown = ~known[region]
        seen_before = self.predicted[region]
        vote = prediction.samples.mean(axis=0, dtype=np.float32)
        a = np.where(seen_before, self.fusion_weight, 1.0).astype(np.float32)
        for arr, new in ((self._prob, prediction.prob), (self._vote, vote)):
            old = arr[region]
            arr[region] = np.where(unknown, (1.0 - a) * old + a * new, old)
        self.predicted[region] |= unknown

    def occupancy(self) -> np.ndarray:
        return np.where(self.predicted, self._prob, 0.0).astype(np.float32)

    def obstacles(self) -> np.ndarray:
        return self.predicted & (self._prob >= self.threshold)

    def agreement(self) -> np.ndarray:
        agree = np.where(self.obstacles(), self._vote, 1.0 - self._vote)
        return np.where(self.predicted, agree, 0.0).astype(np.float32)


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
