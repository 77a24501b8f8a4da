"""A tiny training run lowers the loss; training resumes from its checkpoint; the config reader."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from cgsim.errors import ConfigError
from cgsim.paths import PROJECT_DIR
from cgsim.predict.config import (
    ModelConfig,
    PredictorConfig,
    SamplerConfig,
    from_dict,
    load_config,
    to_dict,
)
from cgsim.predict.dataset import cut_tiles
from cgsim.predict.model import DenoiserUNet
from cgsim.predict.sources import SourceMap
from cgsim.predict.train import augment, diffusion_loss, reveal_patches


def corridor_tiles(n: int) -> tuple[np.ndarray, np.ndarray]:
    occ = np.ones((96, 96), bool)
    occ[10:86, 20:40] = False  # two corridors joined at the top: structure worth learning
    occ[10:86, 56:76] = False
    occ[66:86, 20:76] = False
    src = SourceMap("corridors", "test", occ, 0.2)
    return cut_tiles(src, n, 32, 0.2, np.random.default_rng(0))  # small tiles: a fast test


def fixed_loss(net, truth, ctx) -> float:
    g = torch.Generator().manual_seed(123)  # the same noise and times before and after
    with torch.no_grad():
        return float(diffusion_loss(net, truth, ctx, 0.1, generator=g))


def test_few_steps_lower_the_loss():
    torch.manual_seed(0)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    truth_np, ctx_np = corridor_tiles(12)
    truth = torch.as_tensor(truth_np, dtype=torch.float32)
    net = DenoiserUNet(ModelConfig(base_channels=8))
    before = fixed_loss(net, truth, ctx_np)
    opt = torch.optim.Adam(net.parameters(), lr=3e-3)
    rng = np.random.default_rng(0)
    for _ in range(25):
        t_np, c_np = augment(truth_np, ctx_np, rng)
        loss = diffusion_loss(net, torch.as_tensor(t_np, dtype=torch.float32), c_np, 0.1)
        opt.zero_grad()
        loss.backward()
        opt.step()
    after = fixed_loss(net, truth, ctx_np)
    torch.set_num_threads(threads)
    assert after < 0.8 * before  # measured 0.69 -> 0.36


def test_augment_applies_the_same_transform_to_truth_and_context():
    truth = np.zeros((6, 8, 8), bool)
    truth[:, 0, 1] = True
    ctx = np.where(truth, 1, -1).astype(np.int8)
    t, c = augment(truth, ctx, np.random.default_rng(0))
    assert np.array_equal(c == 1, t) and (t.sum(axis=(1, 2)) == 1).all()
    assert len({tuple(np.argwhere(x)[0]) for x in t}) > 1  # not all the same transform


def test_reveal_patches_copy_the_truth_into_a_share_of_the_contexts():
    """``train.reveal_prob``: some tiles also start with revealed square patches of the truth (the
    initial-context study's prior knowledge); the others and every known cell are left alone."""
    rng = np.random.default_rng(0)
    truth = rng.random((200, 32, 32)) < 0.3
    ctx = np.full(truth.shape, -1, np.int8)
    ctx[:, :4] = truth[:, :4]  # a sensed strip
    out = reveal_patches(truth, ctx, np.random.default_rng(1), 0.3, 0.8, 5)
    changed = (out != ctx).any(axis=(1, 2))
    assert 0.2 < changed.mean() < 0.4  # measured 0.3
    known = out >= 0
    assert np.array_equal(out[known] == 1, truth[known])  # revealed cells are the truth
    assert np.array_equal(out[:, :4], ctx[:, :4])
    revealed = (known & (ctx < 0)).sum(axis=(1, 2))[changed] / (32 * 28)
    assert revealed.max() > 0.5 and revealed.min() > 0  # fractions up to 0.8 of the tile
    assert np.array_equal(out, reveal_patches(truth, ctx, np.random.default_rng(1), 0.3, 0.8, 5))
    assert np.array_equal(reveal_patches(truth, ctx, rng, 0.0, 0.8, 5), ctx)


def test_committed_train_config_loads_and_round_trips():
    cfg = load_config(PROJECT_DIR / "models/predictor/train.toml")
    assert (cfg.train.steps, cfg.train.threads, cfg.train.lr) == (6000, 1, 2e-3)
    assert cfg.model == ModelConfig() and cfg.sampler == SamplerConfig()
    assert from_dict(to_dict(cfg)) == cfg
    assert load_config(None) == PredictorConfig()
    assert cfg.train.reveal_prob == 0.0  # the shipped recipe reveals nothing
    reveal = load_config(PROJECT_DIR / "models/predictor/train_reveal.toml")
    assert (reveal.train.reveal_prob, reveal.train.steps) == (0.3, 16000)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('[train]\nlr = "fast"\n', "field 'train.lr' = 'fast': must be a number"),
        ("[train]\nthreads = 0\n", "field 'train.threads' = 0: must be >= 1"),
        ("[train]\nckpt_every = 0\n", "field 'train.ckpt_every' = 0: must be >= 1"),
        ("[train]\nreveal_prob = 1.5\n", "field 'train.reveal_prob' = 1.5: must be <= 1"),
        ('[train]\nsteps = "ten"\n', "field 'train.steps' = 'ten': must be an integer"),
        ("[sampler]\nsteps = 51\n", "field 'sampler.steps' = 51: must be <= 50"),
        ("[sampler]\neta = nan\n", "field 'sampler.eta' = nan: must be a finite number"),
        ("[sampler]\nstride = 80\n", "field 'sampler.stride' = 80: must be <= model.tile = 64"),
        ("[model]\ntile = 60\n", "field 'model.tile' = 60: must be a multiple of 8"),
        ("[modle]\ntile = 64\n", "unknown field(s) ['modle']"),
        ("[train]\nsped = 1\n", "unknown field(s) in [train] ['sped']"),
        ("train = 3\n", "field 'train' = 3: must be a table"),
    ],
)
def test_bad_config_names_file_and_field(tmp_path: Path, text: str, message: str):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError) as err:
        load_config(path)
    assert str(err.value).startswith(f"{path}: ") and message in str(err.value)


def test_changed_config_is_checked_again():
    cfg = PredictorConfig()
    cfg.train.steps = 0  # as ``cgsim predictor train --steps 0`` does
    with pytest.raises(ConfigError, match="--steps: field 'train.steps' = 0: must be >= 1"):
        cfg.validate("--steps")
    with pytest.raises(ConfigError, match="predictor config: field 'sampler.eta' = 2.0"):
        SamplerConfig(eta=2.0)
    with pytest.raises(ConfigError, match="no such predictor config file"):
        load_config("no/such/train.toml")
