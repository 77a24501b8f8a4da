"""Checkpoint round trip and the errors for missing / corrupt files."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from cgsim.errors import CheckpointError
from cgsim.mapping.context import FREE, OCCUPIED, UNKNOWN, ContextMap
from cgsim.predict.config import ModelConfig, PredictorConfig
from cgsim.predict.diffusion import DiffusionPredictor, load_checkpoint, save_checkpoint
from cgsim.predict.model import DenoiserUNet


def random_context(shape: tuple[int, int]) -> ContextMap:
    ctx = ContextMap(shape, 0.2)
    rng = np.random.default_rng(0)
    ctx.state = rng.choice([UNKNOWN, FREE, OCCUPIED], size=shape, p=[0.6, 0.3, 0.1]).astype(np.int8)
    return ctx


def test_round_trip_predicts_the_same(tmp_path):
    cfg = PredictorConfig(model=ModelConfig(base_channels=8))
    cfg.sampler.steps = 3
    torch.manual_seed(0)
    net = DenoiserUNet(cfg.model)
    save_checkpoint(tmp_path / "p.pt", net, cfg, {"step": 1})
    loaded = DiffusionPredictor.load(tmp_path / "p.pt")
    assert loaded.sampler_cfg.steps == 3
    direct = DiffusionPredictor(net, cfg.model, cfg.sampler, device=torch.device("cpu"))
    ctx = random_context((64, 64))
    a = loaded.predict(ctx, k=2, rng=np.random.default_rng(0))
    b = direct.predict(ctx, k=2, rng=np.random.default_rng(0))
    assert np.allclose(a.prob, b.prob, atol=1e-5) and np.array_equal(a.samples, b.samples)
    assert DiffusionPredictor.load(tmp_path / "p.pt", steps=5).sampler_cfg.steps == 5


def test_missing_checkpoint_says_how_to_train(tmp_path):
    with pytest.raises(CheckpointError, match="cgsim predictor train"):
        DiffusionPredictor.load(tmp_path / "nothing.pt")


@pytest.mark.parametrize("content", [b"", b"not a torch file at all", b"PK\x03\x04garbage"])
def test_corrupt_checkpoint(tmp_path, content):
    p = tmp_path / "bad.pt"
    p.write_bytes(content)
    with pytest.raises(CheckpointError, match="bad.pt.*cgsim predictor train"):
        load_checkpoint(p, torch.device("cpu"))


def test_truncated_and_foreign_checkpoints(tmp_path):
    cfg = PredictorConfig(model=ModelConfig(base_channels=8))
    save_checkpoint(tmp_path / "ok.pt", DenoiserUNet(cfg.model), cfg, {})
    data = (tmp_path / "ok.pt").read_bytes()
    (tmp_path / "cut.pt").write_bytes(data[: len(data) // 2])
    with pytest.raises(CheckpointError, match="cut.pt"):
        load_checkpoint(tmp_path / "cut.pt", torch.device("cpu"))
    torch.save({"weights": 1}, tmp_path / "other.pt")
    with pytest.raises(CheckpointError, match="format"):
        load_checkpoint(tmp_path / "other.pt", torch.device("cpu"))
    blob = torch.load(tmp_path / "ok.pt", weights_only=True)
    blob["config"]["model"]["base_channels"] = 16  # weights no longer fit
    torch.save(blob, tmp_path / "mismatch.pt")
    with pytest.raises(CheckpointError, match="does not match"):
        load_checkpoint(tmp_path / "mismatch.pt", torch.device("cpu"))


def test_a_damaged_pickle_protocol_byte_loads_quietly(tmp_path):
    """torch warns about an unusual pickle protocol and reads on; the weights' checksum decides
    (here the weights are intact), and the user sees no library warning."""
    import io
    import warnings
    import zipfile

    cfg = PredictorConfig(model=ModelConfig(base_channels=8))
    save_checkpoint(tmp_path / "ok.pt", DenoiserUNet(cfg.model), cfg, {})
    buf = io.BytesIO()
    with zipfile.ZipFile(tmp_path / "ok.pt") as src, zipfile.ZipFile(buf, "w") as out:
        for info in src.infolist():
            data = src.read(info)
            if info.filename.endswith("data.pkl"):
                data = data[:1] + bytes([10]) + data[2:]  # protocol 2 -> 10
            out.writestr(info, data)
    (tmp_path / "odd.pt").write_bytes(buf.getvalue())
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        net, _ = load_checkpoint(tmp_path / "odd.pt", torch.device("cpu"))
    ok, _ = load_checkpoint(tmp_path / "ok.pt", torch.device("cpu"))
    a, b = net.state_dict(), ok.state_dict()
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
