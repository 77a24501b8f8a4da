"""Resuming predictor training: continues from the checkpoint, reproducibly, and stays loadable.

A tiny model (8 channels, 32-cell tiles) on a tiny data set (generated worlds only, 2 seeds for
training and 1 for validation per kind, 3 tiles each) so the whole file runs in seconds. Every
path the training writes (run_dir, out_dir, cache_dir, the split file) lives under tmp_path.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
import torch
from support.predictor_configs import write_tiny_config

from cgsim.cli import main
from cgsim.errors import CheckpointError
from cgsim.mapping.context import FREE, OCCUPIED, ContextMap
from cgsim.predict import train as train_mod
from cgsim.predict.config import PredictorConfig, load_config
from cgsim.predict.diffusion import DiffusionPredictor
from cgsim.predict.train import train


def write_config(root: Path, steps: int, ckpt_every: int) -> Path:
    train = (
        f"steps = {steps}\nbatch = 4\nckpt_every = {ckpt_every}\nthreads = 1\n"
        f'out_dir = "{root}/out"\nrun_dir = "{root}/run"'
    )
    return write_tiny_config(root, train)


def tiny_config(root: Path, steps: int, ckpt_every: int) -> PredictorConfig:
    return load_config(write_config(root, steps, ckpt_every))


@pytest.fixture(autouse=True)
def _cpu_training(monkeypatch):
    # bit-identical losses are a CPU guarantee (cuDNN's backward kernels are not deterministic)
    monkeypatch.setattr(train_mod, "default_device", lambda: torch.device("cpu"))
    threads = torch.get_num_threads()  # train() sets the thread count for the process
    yield
    torch.set_num_threads(threads)


def train_then_resume(root: Path) -> tuple[list[float], list[float], int, int]:
    """4 steps (checkpoints at 2, 4), then a fresh resume to 7 (checkpoints at 6, 7)."""
    first = train(tiny_config(root, steps=4, ckpt_every=2), progress=False)
    second = train(tiny_config(root, steps=7, ckpt_every=2), resume=True, progress=False)
    return first.losses, second.losses, first.steps, second.steps


def test_resume_continues_from_the_checkpoint_and_is_reproducible(tmp_path):
    losses_a1, losses_a2, steps_a1, steps_a2 = train_then_resume(tmp_path / "a")
    assert (steps_a1, steps_a2) == (4, 7)
    assert len(losses_a1) == 2  # checkpoints at steps 2 and 4
    # resumed at step 4, not 0: the two earlier interval losses are kept, two new (6, 7) added
    assert losses_a2[:2] == losses_a1 and len(losses_a2) == 4
    blob = torch.load(tmp_path / "a/run/last.pt", weights_only=True)
    assert blob["step"] == 7 and blob["losses"] == losses_a2
    assert all(np.isfinite(losses_a2))

    # the same seeds in a second folder give bit-identical losses, before and after the resume
    losses_b1, losses_b2, _, _ = train_then_resume(tmp_path / "b")
    assert losses_b1 == losses_a1 and losses_b2 == losses_a2

    # the lean checkpoint in out_dir loads and predicts
    pred = DiffusionPredictor.load(tmp_path / "a/out/predictor.pt")
    ctx = ContextMap((40, 40), 0.2)  # all unknown; the west half observed
    ctx.state[:, :20] = FREE
    ctx.state[:, 18:20] = OCCUPIED
    out = pred.predict(ctx, k=2, rng=np.random.default_rng(0))
    assert out.prob.shape == (40, 40) and out.samples.shape == (2, 40, 40)
    assert np.all(out.prob[:, :18] == 0.0) and np.all(out.prob[:, 18:20] == 1.0)
    unknown = out.prob[:, 20:]
    assert np.isfinite(unknown).all() and 0.0 < unknown.mean() < 1.0


def test_resume_equals_an_uninterrupted_run(tmp_path, monkeypatch):
    """A run resumed from its step-3 checkpoint reproduces the uninterrupted 6-step run."""
    cfg = tiny_config(tmp_path, steps=6, ckpt_every=3)
    run_ckpt = tmp_path / "run/last.pt"
    saved = tmp_path / "last_step3.pt"
    real_save = train_mod._save

    def save_and_keep_step3(*args) -> None:  # keep the mid-run checkpoint the end overwrites
        real_save(*args)
        if args[4] == 3:
            shutil.copy(run_ckpt, saved)

    monkeypatch.setattr(train_mod, "_save", save_and_keep_step3)
    straight = train(cfg, progress=False)
    monkeypatch.setattr(train_mod, "_save", real_save)
    shutil.copy(saved, run_ckpt)
    resumed = train(tiny_config(tmp_path, steps=6, ckpt_every=3), resume=True, progress=False)
    assert resumed.steps == straight.steps == 6
    assert resumed.losses == straight.losses  # both intervals bit-identical (CPU, 1 thread)
    assert resumed.val_brier == straight.val_brier


def test_resume_without_a_checkpoint_says_how_to_start(tmp_path):
    with pytest.raises(CheckpointError, match="without --resume"):
        train(tiny_config(tmp_path, steps=2, ckpt_every=1), resume=True, progress=False)


def test_cli_train_then_resume(tmp_path, capsys):
    config = write_config(tmp_path, steps=2, ckpt_every=2)
    assert main(["predictor", "train", "--config", str(config)]) == 0
    assert main(["predictor", "train", "--config", str(config), "--steps", "3", "--resume"]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert '"steps": 3' in out[-1]
    blob = torch.load(tmp_path / "run/last.pt", weights_only=True)
    assert blob["step"] == 3 and len(blob["losses"]) == 2  # intervals ending at steps 2 and 3
    assert (tmp_path / "out/predictor.pt").is_file()


def test_init_starts_a_new_run_from_another_checkpoints_weights(tmp_path):
    first = tmp_path / "first"
    train(tiny_config(first, steps=4, ckpt_every=2), progress=False)
    start = torch.load(first / "out/predictor.pt", weights_only=True)["model"]

    def almost_frozen(root: Path) -> PredictorConfig:  # a learning rate too small to move weights
        path = write_config(root, steps=2, ckpt_every=2)
        path.write_text(path.read_text().replace("batch = 4", "batch = 4\nlr = 1e-12"))
        return load_config(path)

    tuned = train(
        almost_frozen(tmp_path / "tuned"), init_from=first / "out/predictor.pt", progress=False
    )
    assert tuned.steps == 2  # a new run: its own step count, not the first run's 4
    got = torch.load(tmp_path / "tuned/out/predictor.pt", weights_only=True)["model"]
    assert all(torch.allclose(got[k], start[k], atol=1e-6) for k in start)
    # without --init the same run starts from fresh weights
    train(almost_frozen(tmp_path / "fresh"), progress=False)
    fresh = torch.load(tmp_path / "fresh/out/predictor.pt", weights_only=True)["model"]
    assert not all(torch.allclose(fresh[k], start[k], atol=1e-6) for k in start)


def test_init_refuses_another_network_and_resume(tmp_path, capsys):
    first = tmp_path / "first"
    train(tiny_config(first, steps=1, ckpt_every=1), progress=False)
    other = write_config(tmp_path / "other", steps=1, ckpt_every=1)
    other.write_text(other.read_text().replace("base_channels = 8", "base_channels = 16"))
    with pytest.raises(CheckpointError, match=r"same network: its field 'config.model'"):
        train(load_config(other), init_from=first / "out/predictor.pt", progress=False)
    assert not (tmp_path / "other/cache").exists()  # refused before any data was built

    config = write_config(tmp_path / "both", steps=1, ckpt_every=1)
    argv = ["predictor", "train", "--config", str(config), "--resume", "--init", "x.pt"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--resume and --init exclude each other" in err[0]
