"""The diffusion predictor: conditional DDIM sampling over sliding 64x64 windows.

Every window of the requested region and every one of the K samples goes through the network in
one batch per reverse step (``steps`` network evaluations per sample, 8 by default). Observed
cells are re-imposed each step (RePaint-style replacement) and copied into the result.

``prob`` is the network's first-step output (at pure noise it sees only the context, so its
sigmoid is the occupancy probability it was trained to be calibrated for), averaged over the
batch; the samples are the thresholded clean-map predictions of the last step.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from cgsim.errors import CheckpointError
from cgsim.mapping.context import ContextMap
from cgsim.paths import PREDICTOR_DIR
from cgsim.predict import windows
from cgsim.predict.base import Prediction, Region, check_k, finalize, resolve_region
from cgsim.predict.config import ModelConfig, PredictorConfig, SamplerConfig, from_dict
from cgsim.predict.model import DenoiserUNet, alpha_bar
from cgsim.world.grid import OccupancyMap
from cgsim.world.ops import resample

CHECKPOINT = PREDICTOR_DIR / "predictor.pt"
TRAIN_HINT = "train one with `cgsim predictor train` (see docs/predictor.md)"


def default_device() -> torch.device:
    return torch.device("cuda" if torch.cuda.is_available() else "cpu")


def context_tensors(
    state: np.ndarray | torch.Tensor, device: torch.device
) -> tuple[torch.Tensor, torch.Tensor]:
    """(value, known) floats from int8 states (..., H, W): value +1 occ, -1 free, 0 unknown."""
    s = torch.as_tensor(state, device=device)
    known = (s >= 0).float()
    value = torch.where(s > 0, 1.0, torch.where(s == 0, -1.0, 0.0))
    return value, known


@torch.inference_mode()
def sample_tiles(
    net: DenoiserUNet,
    state: np.ndarray,
    k: int,
    cfg: SamplerConfig,
    generator: torch.Generator,
    device: torch.device,
) -> tuple[np.ndarray, np.ndarray]:
    """Sample ``k`` completions of each context tile (N, T, T).

    Returns ``(prob (N, T, T), soft (N, K, T, T))``: the first-step probability averaged over the
    K chains, and the last step's clean-map probabilities of each chain.
    """
    n, t_h, t_w = state.shape
    value, known = context_tensors(state, device)
    value = value.repeat_interleave(k, 0)
    known = known.repeat_interleave(k, 0)
    b = n * k
    ts = torch.linspace(1.0, 0.0, cfg.steps + 1, device=device)
    x = torch.randn(b, t_h, t_w, generator=generator, device=device)
    prob_first = None
    for i in range(cfg.steps):
        t, s = ts[i], ts[i + 1]
        ab_t, ab_s = alpha_bar(t), alpha_bar(s)
        if cfg.replace_known:
            noise = torch.randn(b, t_h, t_w, generator=generator, device=device)
            x = torch.where(known > 0, ab_t.sqrt() * value + (1 - ab_t).sqrt() * noise, x)
        p = torch.sigmoid(net(x, value, known, t.expand(b)))
        if prob_first is None:
            prob_first = p
        x0 = 2.0 * p - 1.0
        if i == cfg.steps - 1:
            break
        eps = (x - ab_t.sqrt() * x0) / (1 - ab_t).sqrt()
        sigma = cfg.eta * ((1 - ab_s) / (1 - ab_t) * (1 - ab_t / ab_s)).clamp(min=0).sqrt()
        z = torch.randn(b, t_h, t_w, generator=generator, device=device)
        x = ab_s.sqrt() * x0 + (1 - ab_s - sigma**2).clamp(min=0).sqrt() * eps + sigma * z
    assert prob_first is not None  # cfg.steps >= 1
    prob = prob_first.view(n, k, t_h, t_w).mean(1)
    return prob.cpu().numpy(), p.view(n, k, t_h, t_w).cpu().numpy()


class DiffusionPredictor:
    """The learned predictor behind the ``MapPredictor`` interface."""

    name = "diffusion"

    def __init__(
        self,
        net: DenoiserUNet,
        model_cfg: ModelConfig,
        sampler_cfg: SamplerConfig,
        device: torch.device | None = None,
        match_scale: bool = True,
    ):
        self.device = device or default_device()
        self.net = net.to(self.device).eval()
        self.model_cfg = model_cfg
        self.sampler_cfg = sampler_cfg
        self.match_scale = match_scale
        """Resample contexts at another resolution to the training scale (off: scale study)."""

    @classmethod
    def load(
        cls, path: str | Path | None = None, device: torch.device | None = None, **overrides
    ) -> DiffusionPredictor:
        """Load a checkpoint (default: the committed one); sampler fields may be overridden."""
        net, cfg = load_checkpoint(path or CHECKPOINT, device or torch.device("cpu"))
        for key, value in overrides.items():
            if key == "match_scale":
                continue
            setattr(cfg.sampler, key, value)
        cfg.validate(f"predictor sampler overrides {overrides}")
        return cls(net, cfg.model, cfg.sampler, device, overrides.get("match_scale", True))

    def predict(
        self,
        context: ContextMap,
        region: Region | None = None,
        k: int = 4,
        rng: np.random.Generator | None = None,
    ) -> Prediction:
        region = resolve_region(context.shape, region)
        k = check_k(k)
        rng = rng if rng is not None else np.random.default_rng()
        gen = torch.Generator(device=self.device).manual_seed(int(rng.integers(2**62)))
        ratio = context.resolution_m / self.sampler_cfg.cell_m
        if self.match_scale and abs(ratio - 1.0) > 0.01:
            prob, samples = self._predict_rescaled(context, region, k, gen)
        else:
            prob, samples = self._predict_grid(context.state, region, k, gen)
        return finalize(context, region, prob, samples)

    def _predict_grid(
        self, state: np.ndarray, region: Region, k: int, gen: torch.Generator
    ) -> tuple[np.ndarray, np.ndarray]:
        tile, stride = self.model_cfg.tile, self.sampler_cfg.stride
        rows, cols = region
        ys = windows.window_starts(rows.start, rows.stop, state.shape[0], tile, stride)
        xs = windows.window_starts(cols.start, cols.stop, state.shape[1], tile, stride)
        starts = [(y, x) for y in ys for x in xs]
        tiles = windows.cut(state, tile, starts, fill=-1)
        prob_t, soft_t = sample_tiles(self.net, tiles, k, self.sampler_cfg, gen, self.device)
        prob = windows.blend(prob_t, starts, state.shape, tile)[rows, cols]
        soft = windows.blend(soft_t, starts, state.shape, tile)[:, rows, cols]
        return prob, soft > 0.5

    def _predict_rescaled(
        self, context: ContextMap, region: Region, k: int, gen: torch.Generator
    ) -> tuple[np.ndarray, np.ndarray]:
        """Predict at the training scale, then map back (nearest cell) to the context's grid."""
        native, cell = context.resolution_m, self.sampler_cfg.cell_m
        # the one resample rule of the world package (any overlap): a coarse cell is known when
        # any of its fine cells is observed, occupied when any is
        known = resample(OccupancyMap(context.known, native), cell).occupied
        occ = resample(OccupancyMap(context.occupied, native), cell).occupied
        state = np.where(known, occ.astype(np.int8), np.int8(-1))
        h, w = state.shape
        prob_c, samp_c = self._predict_grid(state, (slice(0, h), slice(0, w)), k, gen)
        rows, cols = region
        iy = np.minimum((np.arange(rows.start, rows.stop) + 0.5) * native / cell, h - 1).astype(int)
        ix = np.minimum((np.arange(cols.start, cols.stop) + 0.5) * native / cell, w - 1).astype(int)
        return prob_c[np.ix_(iy, ix)], samp_c[:, iy[:, None], ix[None, :]]


def save_checkpoint(path: str | Path, net: DenoiserUNet, cfg: PredictorConfig, extra: dict) -> None:
    """Write weights + config (+ ``extra``: step, optimiser, metrics) atomically."""
    from cgsim.predict.config import to_dict

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    torch.save(
        {"format": "cgsim-predictor-1", "config": to_dict(cfg), "model": net.state_dict(), **extra},
        tmp,
    )
    tmp.replace(path)


def load_checkpoint(path: str | Path, device: torch.device) -> tuple[DenoiserUNet, PredictorConfig]:
    """Weights and config from ``path``; missing or corrupt -> ``CheckpointError``."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: no predictor checkpoint; {TRAIN_HINT}")
    try:
        blob = torch.load(path, map_location=device, weights_only=True)
    except Exception as exc:  # torch raises many types for a truncated/garbled file
        raise CheckpointError(
            f"{path}: corrupt predictor checkpoint ({_first_line(exc)}); {TRAIN_HINT}"
        ) from exc
    if not isinstance(blob, dict) or blob.get("format") != "cgsim-predictor-1":
        raise CheckpointError(
            f"{path}: not a cgsim predictor checkpoint (field 'format'); {TRAIN_HINT}"
        )
    try:
        cfg = from_dict(blob["config"], where=f"{path} [config]")
        net = DenoiserUNet(cfg.model)
        net.load_state_dict(blob["model"])
    except Exception as exc:
        raise CheckpointError(
            f"{path}: checkpoint does not match the model ({_first_line(exc)}); {TRAIN_HINT}"
        ) from exc
    return net.to(device), cfg


def _first_line(exc: Exception) -> str:
    lines = str(exc).strip().splitlines()
    return (lines[0] if lines else type(exc).__name__)[:160]
