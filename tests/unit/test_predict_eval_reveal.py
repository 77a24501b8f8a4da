"""`cgsim predictor eval --reveal`: validation tiles with revealed patches, the same for every
predictor scored on them."""

from __future__ import annotations

import numpy as np

from cgsim.predict.dataset import TileSet
from cgsim.predict.evaluate import with_revealed


def _tiles(n: int = 20) -> TileSet:
    rng = np.random.default_rng(0)
    truth = rng.random((n, 32, 32)) < 0.3
    context = np.full(truth.shape, -1, np.int8)
    context[:, :, :3] = truth[:, :, :3]  # a sensed strip
    return TileSet(truth, context, np.array(["real"] * n), np.array(["t"] * n))


def test_reveals_the_fraction_of_every_tile_with_true_values():
    ts = _tiles()
    got = with_revealed(ts, 0.3, 4, seed=0)
    known = got.context >= 0
    assert np.array_equal(got.context[known] == 1, ts.truth[known])
    assert np.array_equal(got.context[:, :, :3], ts.context[:, :, :3])  # sensed cells kept
    revealed = (known & (ts.context < 0)).mean(axis=(1, 2))
    assert (revealed > 0.15).all()  # every tile, about the fraction (minus the sensed strip)
    assert ts.context[:, :, 3:].max() == -1  # the input is not changed


def test_same_seed_same_patches_and_zero_reveals_nothing():
    ts = _tiles()
    a, b = with_revealed(ts, 0.2, 4, seed=3), with_revealed(ts, 0.2, 4, seed=3)
    assert np.array_equal(a.context, b.context)
    assert with_revealed(ts, 0.0, 4, seed=3) is ts
