"""The committed checkpoint beats the base-rate prior on held-out tiles (Brier, unobserved)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from cgsim.mapping.context import ContextMap
from cgsim.paths import shared_maps_dir
from cgsim.predict import BaseRatePrior
from cgsim.predict.config import project_path
from cgsim.predict.dataset import TileSet, cut_tiles, generated_tileset, load_split
from cgsim.predict.diffusion import CHECKPOINT, DiffusionPredictor, load_checkpoint
from cgsim.predict.sources import load_real_map, real_map_files

if not CHECKPOINT.is_file():
    pytest.skip(f"no committed checkpoint at {CHECKPOINT}", allow_module_level=True)


def brier_unobserved(predictor, ts: TileSet) -> float:
    rng = np.random.default_rng(0)
    err, n = 0.0, 0
    for truth, state in zip(ts.truth, ts.context, strict=True):
        ctx = ContextMap(state.shape, 0.2)
        ctx.state = state.copy()
        pred = predictor.predict(ctx, k=2, rng=rng)
        unk = ~ctx.known
        err += float(((pred.prob - truth)[unk] ** 2).sum())
        n += int(unk.sum())
    return err / n


def checkpoint_split():
    """The split the committed checkpoint was trained on (named in its own config)."""
    _, cfg = load_checkpoint(CHECKPOINT, torch.device("cpu"))
    return load_split(project_path(cfg.data.split_file))


@pytest.fixture(scope="module")
def diffusion() -> DiffusionPredictor:
    torch.set_num_threads(1)
    return DiffusionPredictor.load(device=torch.device("cpu"), steps=2)  # prob = first step


def test_beats_base_rate_on_generated_val_tiles(diffusion):
    split = checkpoint_split()
    seeds = range(split.generated_val_seeds.start, split.generated_val_seeds.start + 2)
    ts = generated_tileset(split.generated_kinds, seeds, 2, 64, 0.2, seed=3)
    if ts is None:
        pytest.skip("world generators not available")
    ours, prior = brier_unobserved(diffusion, ts), brier_unobserved(BaseRatePrior(), ts)
    assert ours < 0.97 * prior  # measured 0.135 vs 0.150 (ratio 0.905)


def test_beats_base_rate_on_real_val_tiles(diffusion):
    files = {p.stem: p for p in real_map_files(shared_maps_dir())}
    if not files:
        pytest.skip(f"shared maps not found at {shared_maps_dir()}")
    split = checkpoint_split()
    rng = np.random.default_rng(7)
    parts = [cut_tiles(load_real_map(files[n], 0.2), 2, 64, 0.2, rng) for n in split.real_val[:8]]
    truth = np.concatenate([p[0] for p in parts])
    ctx = np.concatenate([p[1] for p in parts])
    ts = TileSet(truth, ctx, np.array(["real"] * len(truth)), np.array(["val"] * len(truth)))
    ours, prior = brier_unobserved(diffusion, ts), brier_unobserved(BaseRatePrior(), ts)
    assert ours < 0.85 * prior  # measured 0.171 vs 0.237 (ratio 0.72)
