"""Damaged predictor checkpoints are refused, naming the file: non-finite weights, flipped bytes
(a checksum of the weights inside every new checkpoint, and a sha256 sidecar beside the shipped
one), a stale sidecar; and a diverged run never writes one. The shipped checkpoint loads."""

from __future__ import annotations

import hashlib
import shutil

import numpy as np
import pytest
import torch

from cgsim.cli import main
from cgsim.errors import CheckpointError
from cgsim.predict.config import ModelConfig, PredictorConfig
from cgsim.predict.diffusion import (
    CHECKPOINT,
    DiffusionPredictor,
    load_checkpoint,
    read_checkpoint,
    save_checkpoint,
    sidecar_path,
    weights_sha256,
)
from cgsim.predict.model import DenoiserUNet

CPU = torch.device("cpu")


def tiny() -> tuple[DenoiserUNet, PredictorConfig]:
    cfg = PredictorConfig(model=ModelConfig(base_channels=8))
    torch.manual_seed(0)
    return DenoiserUNet(cfg.model), cfg


def flip_bytes(data: bytes, n: int, seed: int = 0) -> bytes:
    """``n`` bytes inverted at random places in the second half (where the tensors lie)."""
    out = bytearray(data)
    rng = np.random.default_rng(seed)
    for i in rng.choice(np.arange(len(data) // 2, len(data)), size=n, replace=False):
        out[i] ^= 0xFF
    return bytes(out)


def test_the_shipped_checkpoint_loads_and_matches_its_sidecar() -> None:
    side = sidecar_path(CHECKPOINT)
    assert side.is_file(), "models/predictor/predictor.pt.sha256 is missing"
    digest, name = side.read_text().split()
    assert name == "predictor.pt"
    assert digest == hashlib.sha256(CHECKPOINT.read_bytes()).hexdigest()
    DiffusionPredictor.load()


def test_flipped_bytes_in_a_copy_of_the_shipped_checkpoint_are_refused(tmp_path) -> None:
    copy = tmp_path / "predictor.pt"
    copy.write_bytes(flip_bytes(CHECKPOINT.read_bytes(), 2000))
    shutil.copy(sidecar_path(CHECKPOINT), sidecar_path(copy))
    with pytest.raises(CheckpointError, match="do not match the checksum in .*predictor.pt.sha256"):
        load_checkpoint(copy, CPU)


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
def test_non_finite_weights_are_refused_at_load(tmp_path, bad) -> None:
    net, cfg = tiny()
    path = tmp_path / "p.pt"
    save_checkpoint(path, net, cfg, {})
    blob = torch.load(path, weights_only=True)
    name = sorted(blob["model"])[3]
    blob["model"][name].view(-1)[:5] = bad
    blob.pop("weights_sha256")  # as an old checkpoint without the inner checksum
    torch.save(blob, path)
    with pytest.raises(CheckpointError, match=f"p.pt: weight '{name}' has 5 of .* NaN or Inf"):
        DiffusionPredictor.load(path)


def test_a_diverged_run_writes_no_checkpoint(tmp_path) -> None:
    net, cfg = tiny()
    path = tmp_path / "p.pt"
    save_checkpoint(path, net, cfg, {"step": 1})
    before = path.read_bytes()
    with torch.no_grad():
        next(net.parameters()).fill_(float("nan"))
    with pytest.raises(CheckpointError, match="not written"):
        save_checkpoint(path, net, cfg, {"step": 2})
    assert path.read_bytes() == before and not path.with_suffix(".tmp").exists()


def test_flipped_weight_bytes_fail_the_inner_checksum(tmp_path) -> None:
    net, cfg = tiny()
    path = tmp_path / "p.pt"
    save_checkpoint(path, net, cfg, {})
    assert not sidecar_path(path).exists()  # new checkpoints carry their checksum inside
    blob = torch.load(path, weights_only=True)
    assert blob["weights_sha256"] == weights_sha256(net.state_dict())
    name = sorted(blob["model"])[0]
    blob["model"][name].view(-1)[0] += 1e-3  # one weight changed, the checksum kept
    torch.save(blob, path)
    with pytest.raises(CheckpointError, match="p.pt: the weights do not match their checksum"):
        load_checkpoint(path, CPU)


def test_2000_flipped_bytes_anywhere_are_refused(tmp_path) -> None:
    net, cfg = tiny()
    path = tmp_path / "p.pt"
    save_checkpoint(path, net, cfg, {})
    data = path.read_bytes()
    for seed in range(3):
        path.write_bytes(flip_bytes(data, 2000, seed))
        with pytest.raises(CheckpointError, match="p.pt"):
            load_checkpoint(path, CPU)


def test_a_sidecar_is_kept_in_step_and_a_replaced_file_can_be_resealed(tmp_path, capsys) -> None:
    net, cfg = tiny()
    path = tmp_path / "p.pt"
    save_checkpoint(path, net, cfg, {"step": 1})
    assert main(["predictor", "checksum", str(path), "--write"]) == 0
    assert sidecar_path(path).is_file()
    save_checkpoint(path, net, cfg, {"step": 2})  # e.g. training over the shipped one
    read_checkpoint(path, CPU)  # the sidecar followed the new bytes
    other = tmp_path / "other.pt"
    save_checkpoint(other, tiny()[0], cfg, {"step": 9})
    shutil.copy(other, path)  # replaced by hand: the sidecar no longer fits
    assert main(["predictor", "checksum", str(path)]) == 2
    assert "predictor checksum" in capsys.readouterr().err  # says how to reseal
    assert main(["predictor", "checksum", str(path), "--write"]) == 0
    assert load_checkpoint(path, CPU)[1].model.base_channels == 8


def test_checksum_write_refuses_a_damaged_file(tmp_path) -> None:
    net, cfg = tiny()
    path = tmp_path / "p.pt"
    save_checkpoint(path, net, cfg, {})
    blob = torch.load(path, weights_only=True)
    blob["model"][sorted(blob["model"])[0]].view(-1)[0] = float("nan")
    torch.save(blob, path)
    assert main(["predictor", "checksum", str(path), "--write"]) == 2
    assert not sidecar_path(path).exists()  # never seals a bad file
