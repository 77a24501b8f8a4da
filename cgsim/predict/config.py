"""Typed configs of the diffusion predictor: network, sampler, data and training.

A training config is a TOML file with tables ``[model]``, ``[sampler]``, ``[data]`` and
``[train]``, read by :func:`cgsim.tables.from_table`: any key left out keeps its default; an
unknown key, a wrong type or an out-of-range value raises ``ConfigError`` naming file and field.
The model and sampler configs are stored inside the checkpoint, so a checkpoint loads alone.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cgsim.errors import ConfigError
from cgsim.paths import PROJECT_DIR
from cgsim.tables import Checked, from_table, read_toml, setting, to_table


class _Table(Checked):
    """A table of a predictor config (checked when built in code too)."""

    where = "predictor config"


@dataclass
class ModelConfig(_Table):
    """The conditional denoising UNet."""

    prefix = "model"

    tile: int = setting(64, ge=16)
    """Edge of a square tile in cells."""
    base_channels: int = setting(32, ge=4)
    """Channels at the first (half-resolution) level; x2 and x3 deeper."""
    time_dim: int = setting(64, ge=1)


@dataclass
class SamplerConfig(_Table):
    """Reverse diffusion (DDIM on the occupancy logits' x0 prediction)."""

    prefix = "sampler"

    steps: int = setting(8, ge=1, le=50)
    """Network evaluations per sample (<= 50)."""
    eta: float = setting(1.0, ge=0, le=1)
    """DDIM stochasticity: 0 = deterministic from the initial noise, 1 = DDPM-like."""
    cell_m: float = setting(0.2, gt=0)
    """Metres per cell the model was trained at; contexts at another scale are resampled."""
    stride: int = setting(48, ge=1)
    """Sliding-window stride in cells (windows overlap by tile - stride)."""
    replace_known: bool = True
    """RePaint-style: re-noise the observed cells from the context at every step."""


@dataclass
class DataConfig(_Table):
    """The training and validation tiles."""

    prefix = "data"

    split_file: str = "models/predictor/split.toml"
    cache_dir: str = "logs/predictor_cache"
    """Relative paths are taken from the project folder."""
    tiles_per_area: float = setting(6.0, ge=0)
    """Train tiles cut per tile-sized area of each real map."""
    min_tiles_per_map: int = setting(8, ge=0)
    max_tiles_per_map: int = setting(400, ge=0)
    tiles_per_generated_map: int = setting(12, ge=0)
    val_tiles_per_map: int = setting(24, ge=0)
    """Validation tiles per real validation map (generated: tiles_per_generated_map)."""
    seed: int = setting(0, ge=0, le=2**64 - 1)


@dataclass
class TrainConfig(_Table):
    """Optimisation."""

    prefix = "train"

    steps: int = setting(4000, ge=1)
    batch: int = setting(32, ge=1)
    lr: float = setting(2e-3, gt=0)
    weight_decay: float = setting(1e-4, ge=0)
    known_weight: float = setting(0.1, ge=0)
    """Loss weight of observed cells relative to unobserved ones."""
    ckpt_every: int = setting(250, ge=1)
    reveal_prob: float = setting(0.0, ge=0, le=1)
    """Share of training tiles whose context also gets square patches of the truth revealed, as
    the flights of the initial-context study start with (0: none)."""
    reveal_max_fraction: float = setting(0.8, ge=0, le=1)
    """Such a tile reveals a uniform random fraction of its cells up to this."""
    reveal_patch_m: float = setting(3.0, gt=0)
    """Side of a revealed patch, metres (the flights' ``reveal_initial_context`` default)."""
    seed: int = setting(0, ge=0, le=2**64 - 1)
    threads: int = setting(2, ge=1)
    out_dir: str = "logs/predictor"
    """Where the lean checkpoint (weights + config) goes, as ``predictor.pt``. Not the shipped
    ``models/predictor`` by default: replacing that one takes ``--overwrite`` or ``--out``."""
    run_dir: str = "logs/predictor_train"
    """Where resumable checkpoints (with optimiser state) and the loss log go."""


@dataclass
class PredictorConfig:
    """Everything about the diffusion predictor, from its data to its sampler."""

    model: ModelConfig = field(default_factory=ModelConfig)
    sampler: SamplerConfig = field(default_factory=SamplerConfig)
    data: DataConfig = field(default_factory=DataConfig)
    train: TrainConfig = field(default_factory=TrainConfig)

    def validate(self, where: str = "predictor config") -> PredictorConfig:
        """Check every field again (after code changed some, e.g. sampler overrides); self."""
        from_dict(to_dict(self), where)
        return self


def from_dict(raw: dict[str, Any], where: str = "predictor config") -> PredictorConfig:
    """A config from parsed TOML (a table per part), with the checks across parts."""
    cfg = from_table(PredictorConfig, raw, where)
    m, s, d = cfg.model, cfg.sampler, cfg.data
    if m.tile % 8:
        raise ConfigError(f"{where}: field 'model.tile' = {m.tile!r}: must be a multiple of 8")
    if s.stride > m.tile:
        raise ConfigError(
            f"{where}: field 'sampler.stride' = {s.stride!r}: must be <= model.tile = {m.tile}"
        )
    if d.max_tiles_per_map < d.min_tiles_per_map:
        raise ConfigError(
            f"{where}: field 'data.max_tiles_per_map' = {d.max_tiles_per_map!r}: must be >= "
            f"data.min_tiles_per_map = {d.min_tiles_per_map}"
        )
    return cfg


def project_path(path: str | Path) -> Path:
    """A config path: absolute as given, relative ones from the project folder."""
    path = Path(path)
    return path if path.is_absolute() else PROJECT_DIR / path


def load_config(path: str | Path | None) -> PredictorConfig:
    """Defaults, overridden by the TOML file at ``path`` when given."""
    if path is None:
        return PredictorConfig().validate()
    return from_dict(read_toml(path, "predictor config"), where=str(path))


def to_dict(cfg: PredictorConfig) -> dict[str, Any]:
    return to_table(cfg)
