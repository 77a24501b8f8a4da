"""Contracts of every predictor: shapes, probabilities, observed cells kept, sliding windows."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch

from cgsim.errors import ConfigError
from cgsim.mapping.context import FREE, OCCUPIED, UNKNOWN, ContextMap
from cgsim.predict import BaseRatePrior, NearestInpaint, UnknownAsFree, make_predictor
from cgsim.predict.config import ModelConfig, SamplerConfig
from cgsim.predict.diffusion import DiffusionPredictor
from cgsim.predict.model import DenoiserUNet
from cgsim.predict.windows import window_starts


def tiny_diffusion(steps: int = 2) -> DiffusionPredictor:
    torch.manual_seed(0)
    net = DenoiserUNet(ModelConfig(base_channels=8))
    return DiffusionPredictor(net, ModelConfig(base_channels=8), SamplerConfig(steps=steps))


def random_context(shape=(100, 77), seed=0, resolution=0.2) -> ContextMap:
    rng = np.random.default_rng(seed)
    ctx = ContextMap(shape, resolution)
    ctx.state = rng.choice([UNKNOWN, FREE, OCCUPIED], size=shape, p=[0.6, 0.3, 0.1]).astype(np.int8)
    return ctx


PREDICTORS = [UnknownAsFree(), BaseRatePrior(), NearestInpaint(), tiny_diffusion()]


@pytest.mark.parametrize("pred", PREDICTORS, ids=lambda p: p.name)
@pytest.mark.parametrize(
    "region", [None, (slice(10, 90), slice(5, 70)), (slice(40, 50), slice(60, 77))]
)
def test_contract_on_odd_sized_map(pred, region):
    ctx = random_context()  # 100 x 77: not a multiple of 64 -> several overlapping windows
    out = pred.predict(ctx, region=region, k=3, rng=np.random.default_rng(1))
    rows, cols = region or (slice(0, 100), slice(0, 77))
    h, w = rows.stop - rows.start, cols.stop - cols.start
    assert out.prob.shape == (h, w) and out.samples.shape == (3, h, w)
    assert out.samples.dtype == bool
    assert np.isfinite(out.prob).all() and out.prob.min() >= 0.0 and out.prob.max() <= 1.0
    known, occ = ctx.known[rows, cols], ctx.occupied[rows, cols]
    assert np.array_equal(out.samples[:, known], np.broadcast_to(occ[known], (3, known.sum())))
    assert np.array_equal(out.prob[known], occ[known].astype(np.float32))
    assert out.region == (rows, cols)


def test_diffusion_small_map_and_batch_of_windows():
    pred = tiny_diffusion()
    small = random_context((30, 41), seed=2)  # smaller than a tile: padded with unknown
    out = pred.predict(small, k=2, rng=np.random.default_rng(0))
    assert out.samples.shape == (2, 30, 41)
    # samples differ where unknown (independent chains), are equal where observed
    unknown = ~small.known
    assert (out.samples[0][unknown] != out.samples[1][unknown]).any()


def test_diffusion_seeded_rng_reproducible():
    pred, ctx = tiny_diffusion(), random_context((64, 64))
    a = pred.predict(ctx, k=2, rng=np.random.default_rng(5))
    b = pred.predict(ctx, k=2, rng=np.random.default_rng(5))
    assert np.array_equal(a.samples, b.samples) and np.allclose(a.prob, b.prob)


def test_diffusion_rescales_other_resolution():
    pred = tiny_diffusion()
    ctx = random_context((50, 70), resolution=0.1)  # predicted at 0.2 m, mapped back
    out = pred.predict(ctx, region=(slice(5, 45), slice(10, 60)), k=2)
    assert out.samples.shape == (2, 40, 50)
    known = ctx.known[5:45, 10:60]
    assert np.array_equal(out.samples[0][known], ctx.occupied[5:45, 10:60][known])


def test_diffusion_rescaled_prediction_runs_only_the_regions_windows(monkeypatch):
    """A 0.1 m context 30.6 m wide is 153 coarse cells (3 x 3 windows); a 128-cell region (one
    tile at 0.2 m) needs one window per sample, not the whole map's nine."""
    import cgsim.predict.diffusion as diffusion

    batches = []
    real = diffusion.sample_tiles

    def counting(net, tiles, k, cfg, gen, device):
        batches.append(tiles.shape[0])
        return real(net, tiles, k, cfg, gen, device)

    monkeypatch.setattr(diffusion, "sample_tiles", counting)
    pred, ctx = tiny_diffusion(), random_context((306, 306), resolution=0.1)
    region = (slice(100, 228), slice(150, 278))
    out = pred.predict(ctx, region=region, k=2, rng=np.random.default_rng(0))
    assert batches == [1] and out.samples.shape == (2, 128, 128)
    known = ctx.known[region]
    assert np.array_equal(out.samples[1][known], ctx.occupied[region][known])
    pred.predict(ctx, k=2, rng=np.random.default_rng(0))  # the whole map: every window
    assert batches[-1] == 9


def test_base_rate_is_observed_occupied_fraction():
    ctx = ContextMap((10, 10), 0.2)
    ctx.state[0, :] = OCCUPIED  # 10 occupied
    ctx.state[1:4, :] = FREE  # 30 free
    out = BaseRatePrior().predict(ctx, k=200, rng=np.random.default_rng(0))
    assert np.allclose(out.prob[5:], 0.25)
    assert abs(out.samples[:, 5:].mean() - 0.25) < 0.02  # measured 0.249
    empty = BaseRatePrior(default_rate=0.3).predict(ContextMap((4, 4), 0.2), k=1)
    assert np.allclose(empty.prob, 0.3)


def test_nearest_inpaint_copies_nearest_observed_cell():
    ctx = ContextMap((9, 9), 0.2)
    ctx.state[:, :3] = OCCUPIED  # a wall on the west
    ctx.state[:, 6:] = FREE  # free on the east
    out = NearestInpaint().predict(ctx, k=2)
    assert out.samples[:, :, 3].all() and not out.samples[:, :, 5].any()
    assert UnknownAsFree().predict(ctx, k=1).prob[:, 3:6].max() == 0.0


def test_registry_and_bad_arguments():
    assert make_predictor("nearest").name == "nearest"
    with pytest.raises(ConfigError, match="unknown predictor"):
        make_predictor("oracle")
    ctx = random_context((20, 20))
    with pytest.raises(ConfigError, match="k"):
        UnknownAsFree().predict(ctx, k=0)
    with pytest.raises(ConfigError, match="region"):
        NearestInpaint().predict(ctx, region=(slice(5, 5), slice(0, 4)))


@pytest.mark.parametrize("lo,hi,size", [(0, 100, 100), (10, 20, 300), (250, 300, 300), (0, 30, 30)])
def test_windows_cover_region(lo, hi, size):
    starts = window_starts(lo, hi, size, tile=64, stride=48)
    covered = np.zeros(max(size, 64), bool)
    for s in starts:
        assert 0 <= s and (s + 64 <= size or size < 64)
        covered[s : s + 64] = True
    assert covered[lo:hi].all()


def test_cpu_weights_are_channels_last_and_predict_as_nchw_does():
    """On CPU the network runs channels-last (faster oneDNN convolutions); only float rounding
    may separate its predictions from the default layout's."""
    pred = DiffusionPredictor.load(device=torch.device("cpu"))
    convs = [m for m in pred.net.modules() if isinstance(m, torch.nn.Conv2d)]
    assert all(c.weight.is_contiguous(memory_format=torch.channels_last) for c in convs)
    nchw = DiffusionPredictor(
        copy.deepcopy(pred.net), pred.model_cfg, pred.sampler_cfg, torch.device("cpu")
    )
    nchw.net = nchw.net.to(memory_format=torch.contiguous_format)
    assert not nchw.net.stem.weight.is_contiguous(memory_format=torch.channels_last)
    ctx = random_context((64, 64), seed=4)
    a = pred.predict(ctx, k=2, rng=np.random.default_rng(0))
    b = nchw.predict(ctx, k=2, rng=np.random.default_rng(0))
    assert np.abs(a.prob - b.prob).max() < 1e-4
    assert (a.samples == b.samples).mean() > 0.999


def test_probability_is_the_first_steps_output_whatever_the_step_count():
    """P(occupied) is the network's output at pure noise, so fewer reverse steps (the cg preset
    runs 4) change only the samples, never the probability the belief is built from."""
    ctx = random_context((64, 64), seed=5)
    eight = DiffusionPredictor.load(device=torch.device("cpu"))
    four = DiffusionPredictor.load(device=torch.device("cpu"), steps=4)
    assert (eight.sampler_cfg.steps, four.sampler_cfg.steps) == (8, 4)
    a = eight.predict(ctx, k=3, rng=np.random.default_rng(1))
    b = four.predict(ctx, k=3, rng=np.random.default_rng(1))
    assert np.array_equal(a.prob, b.prob)
    assert b.samples.shape == a.samples.shape == (3, 64, 64)
    assert not np.array_equal(a.samples, b.samples)  # the chains do take another path
