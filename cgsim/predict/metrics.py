"""Scores of a prediction against the true map.

Counts are pooled over tiles (obstacle IoU = total intersection / total union), so tiles with
few obstacles do not dominate. Each score is reported over the unobserved cells only and over
the whole tile (the paper's M_Acc). Hard maps come three ways: the probability thresholded at
0.5 (``mean``), the per-cell majority of the K samples (``vote``), and each sample on its own
(``sample``, pooled over samples), and the probability above a threshold calibrated on
training tiles (``thresh``, see ``calibrate_threshold``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

HARD_MODES = ("mean", "vote", "sample", "thresh")
THRESHOLDS = np.round(np.arange(0.05, 0.96, 0.05), 2)


@dataclass
class _Counts:
    n: float = 0.0
    correct: float = 0.0
    inter: float = 0.0
    union: float = 0.0

    def add(self, pred: np.ndarray, truth: np.ndarray, sel: np.ndarray) -> None:
        p, t = pred[..., sel], truth[sel]
        self.n += p.size
        self.correct += float(np.count_nonzero(p == t))
        self.inter += float(np.count_nonzero(p & t))
        self.union += float(np.count_nonzero(p | t))


@dataclass
class Scores:
    """Accumulates counts over tiles; ``summary()`` gives the JSON-ready numbers."""

    brier_sum: dict[str, float] = field(default_factory=lambda: {"unobserved": 0.0, "all": 0.0})
    cells: dict[str, float] = field(default_factory=lambda: {"unobserved": 0.0, "all": 0.0})
    counts: dict[tuple[str, str], _Counts] = field(default_factory=dict)
    tiles: int = 0
    threshold: float = 0.5
    """Probability above which a cell counts as occupied in the ``thresh`` mode."""

    def add(
        self, truth: np.ndarray, known: np.ndarray, prob: np.ndarray, samples: np.ndarray
    ) -> None:
        """One tile: truth (H,W) bool, known (H,W) bool, prob (H,W), samples (K,H,W) bool."""
        self.tiles += 1
        hard = {
            "mean": prob > 0.5,
            "vote": samples.mean(0) > 0.5,
            "sample": samples,
            "thresh": prob > self.threshold,
        }
        for where, sel in (("unobserved", ~known), ("all", np.ones_like(known))):
            self.brier_sum[where] += float(((prob - truth)[sel] ** 2).sum())
            self.cells[where] += float(np.count_nonzero(sel))
            for mode, pred in hard.items():
                self.counts.setdefault((where, mode), _Counts()).add(pred, truth, sel)

    def summary(self) -> dict:
        out: dict = {"tiles": self.tiles, "threshold": self.threshold}
        for where in ("unobserved", "all"):
            d = {"brier": self.brier_sum[where] / max(self.cells[where], 1)}
            for mode in HARD_MODES:
                c = self.counts.get((where, mode), _Counts())
                d[f"acc_{mode}"] = c.correct / max(c.n, 1)
                d[f"iou_{mode}"] = c.inter / max(c.union, 1)
            out[where] = {k: round(v, 4) for k, v in d.items()}
        return out


def calibrate_threshold(probs: list[np.ndarray], truths: list[np.ndarray]) -> float:
    """The threshold in ``THRESHOLDS`` with the best pooled IoU over the given unobserved cells."""
    p = np.concatenate([x.ravel() for x in probs])
    t = np.concatenate([x.ravel() for x in truths])
    best, best_iou = 0.5, -1.0
    union_floor = 1
    for thr in THRESHOLDS:
        pred = p > thr
        iou = float(np.count_nonzero(pred & t)) / max(int(np.count_nonzero(pred | t)), union_floor)
        if iou > best_iou:
            best, best_iou = float(thr), iou
    return best
