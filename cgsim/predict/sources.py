"""Which maps the predictor trains on, read with the world's loaders at the flying scale.

Every map is resampled to the flying scale (``cell_m``, 0.2 m/cell) before tiles are cut, so the
network sees streets, rooms and walls at the size the drone meets them. The maps are read by the
world's loaders (:mod:`cgsim.world.formats`) at their family's scale (:mod:`cgsim.world.scales`:
Moving AI metres per cell, HouseExpo's median-free-width rule) and resampled with the one rule of
:func:`cgsim.world.ops.resample`, so the training data and the simulator cannot disagree.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cgsim.errors import MapFormatError
from cgsim.world.build import build_map
from cgsim.world.families import FamilyTask, family_task
from cgsim.world.formats import MapFormat
from cgsim.world.ops import resample
from cgsim.world.schema import MapSpec

REAL_FORMATS: dict[str, tuple[str, MapFormat]] = {
    ".map": ("movingai", "auto"),
    ".png": ("houseexpo", "houseexpo"),
}
"""File suffix -> (family, loader format) of the benchmark maps trained on."""


@dataclass(frozen=True)
class SourceMap:
    """One map resampled to the flying scale."""

    name: str  # file stem or generator id, used by the split
    family: str  # 'movingai', 'houseexpo' or 'generated:<kind>'
    occupied: np.ndarray  # (H, W) bool at cell_m, [iy, ix], row 0 = south
    native_cell_m: float
    task: FamilyTask | None = None
    """A family world's own start and goal: its approach contexts fly that task."""


def load_real_map(path: Path, cell_m: float) -> SourceMap:
    """Read a Moving AI ``.map`` or HouseExpo ``.png`` and resample it to ``cell_m``."""
    path = Path(path)
    if path.suffix not in REAL_FORMATS:
        raise MapFormatError(f"{path}: unknown map type {path.suffix!r} (want .map or .png)")
    family, fmt = REAL_FORMATS[path.suffix]
    native = build_map(MapSpec(file=str(path), format=fmt))
    occupied = resample(native, cell_m).occupied
    return SourceMap(path.stem, family, occupied, native.resolution_m)


def real_map_files(maps_dir: Path) -> list[Path]:
    """All benchmark map files under ``maps_dir`` (movingai/*.map, houseexpo/*.png), sorted."""
    maps_dir = Path(maps_dir)
    return sorted(maps_dir.glob("movingai/*.map")) + sorted(maps_dir.glob("houseexpo/*.png"))


def generated_map(kind: str, seed: int, cell_m: float) -> SourceMap:
    """A map from the world generators, generated at ``cell_m``."""
    m = build_map(MapSpec(generator=kind, seed=seed, resolution_m=cell_m))
    task = family_task(kind, seed, cell_m)
    return SourceMap(f"{kind}-{seed}", f"generated:{kind}", m.occupied, m.resolution_m, task)
