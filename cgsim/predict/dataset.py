"""Training and validation tiles: map crops at the flying scale with realistic observations.

Each item is a ``tile x tile`` crop of a map (``truth``, bool) and the context a sensing flight
observed (``context``, int8 UNKNOWN/FREE/OCCUPIED): a random walk through the tile, or, for the
share the split file's ``[contexts]`` table asks for, an approach towards a goal
(:mod:`cgsim.predict.approach`). Maps are split into train and validation BY FILE (real maps) or
by seed range (generated worlds), as listed in the split file. Built sets are cached as ``.npz``
under the cache folder, keyed by everything they depend on.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import numpy as np
from tqdm import tqdm

from cgsim.errors import CgsimError, ConfigError
from cgsim.mapping.context import UNKNOWN
from cgsim.paths import shared_maps_dir
from cgsim.predict.approach import ContextsConfig, approach_tile
from cgsim.predict.config import DataConfig, project_path
from cgsim.predict.masks import WalkConfig, random_walk_context
from cgsim.predict.sources import SourceMap, generated_map, load_real_map, real_map_files
from cgsim.tables import from_table, read_toml, to_table

CACHE_VERSION = 2
WALK_MARGIN_CELLS = 16  # the walk may leave the tile by this much (beams from outside it)


@dataclass
class Split:
    real_train: list[str]
    real_val: list[str]
    generated_kinds: list[str]
    generated_train_seeds: range
    generated_val_seeds: range
    contexts: ContextsConfig = dataclasses.field(default_factory=ContextsConfig)
    """How tiles are observed (walks only when the file has no ``[contexts]`` table)."""


@dataclass
class TileSet:
    truth: np.ndarray  # (N, T, T) bool
    context: np.ndarray  # (N, T, T) int8
    family: np.ndarray  # (N,) str: 'real' or 'generated'
    source: np.ndarray  # (N,) str: file stem or '<kind>-<seed>'

    def __len__(self) -> int:
        return int(self.truth.shape[0])

    def subset(self, idx: np.ndarray) -> TileSet:
        return TileSet(self.truth[idx], self.context[idx], self.family[idx], self.source[idx])


@dataclass(frozen=True)
class _RealSplit:
    train: list[str]
    val: list[str]


@dataclass(frozen=True)
class _GeneratedSplit:
    kinds: list[str]
    train_seeds: tuple[int, int]
    """Half-open seed range [start, stop)."""
    val_seeds: tuple[int, int]


@dataclass(frozen=True)
class _SplitFile:
    """A split file as written (``models/predictor/split*.toml``)."""

    real: _RealSplit
    generated: _GeneratedSplit
    contexts: ContextsConfig = dataclasses.field(default_factory=ContextsConfig)


def load_split(path: str | Path) -> Split:
    """The split file at ``path`` (the one reader of every ``split*.toml``); a bad table or field
    is a ConfigError naming the file and the field."""
    path = Path(path)
    table = from_table(_SplitFile, read_toml(path, "split"), str(path))
    real, gen = table.real, table.generated
    split = Split(
        list(real.train),
        list(real.val),
        list(gen.kinds),
        range(*gen.train_seeds),
        range(*gen.val_seeds),
        table.contexts,
    )
    overlap = set(split.real_train) & set(split.real_val)
    if overlap:
        raise ConfigError(f"{path}: files in both train and val: {sorted(overlap)}")
    return split


def cut_tiles(
    source: SourceMap,
    n: int,
    tile: int,
    cell_m: float,
    rng: np.random.Generator,
    mix: ContextsConfig | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """``n`` random tiles of ``source`` with sensing contexts: (truth (n,T,T) bool, context
    int8). ``mix.approach_fraction`` of them come from approach flights (a failed approach
    falls back to a walk), the rest from random walks."""
    mix = mix or ContextsConfig()
    occ = source.occupied
    pad_y, pad_x = max(0, tile - occ.shape[0]), max(0, tile - occ.shape[1])
    if pad_y or pad_x:  # small maps (single houses) sit in solid surroundings
        occ = np.pad(
            occ,
            ((pad_y // 2, pad_y - pad_y // 2), (pad_x // 2, pad_x - pad_x // 2)),
            constant_values=True,
        )
    h, w = occ.shape
    truths = np.zeros((n, tile, tile), bool)
    contexts = np.full((n, tile, tile), UNKNOWN, np.int8)
    walk = WalkConfig()
    free_cells = np.flatnonzero(~occ) if mix.approach_fraction > 0 else np.zeros(0, int)
    for i in range(n):
        # no draw without approaches, so walk-only sets stay as they were built before
        if free_cells.size and rng.random() < mix.approach_fraction:
            task = None if pad_y or pad_x else source.task  # padding moves the map's metres
            got = approach_tile(occ, free_cells, tile, cell_m, rng, mix.approach, task)
            if got is not None:
                truths[i], contexts[i] = got
                continue
        for _ in range(6):  # prefer tiles with some free space to fly in
            y0, x0 = int(rng.integers(0, h - tile + 1)), int(rng.integers(0, w - tile + 1))
            if (~occ[y0 : y0 + tile, x0 : x0 + tile]).mean() >= 0.15:
                break
        cy0, cx0 = max(0, y0 - WALK_MARGIN_CELLS), max(0, x0 - WALK_MARGIN_CELLS)
        cy1, cx1 = min(h, y0 + tile + WALK_MARGIN_CELLS), min(w, x0 + tile + WALK_MARGIN_CELLS)
        crop = occ[cy0:cy1, cx0:cx1]
        box = (slice(y0 - cy0, y0 - cy0 + tile), slice(x0 - cx0, x0 - cx0 + tile))
        ctx = random_walk_context(crop, cell_m, rng, walk, start_box=box)
        truths[i] = crop[box]
        if ctx is not None:
            contexts[i] = ctx.state[box]
    return truths, contexts


def _sources(split: Split, part: str, cell_m: float) -> list[tuple[str, str, int, Callable]]:
    """(family, name, size key, loader) per map; real maps are only read when tiles are cut."""
    names = set(split.real_train if part == "train" else split.real_val)
    out: list[tuple[str, str, int, Callable]] = []
    for path in real_map_files(shared_maps_dir()):
        if path.stem in names:
            out.append(
                ("real", path.stem, path.stat().st_size, partial(load_real_map, path, cell_m))
            )
    seeds = split.generated_train_seeds if part == "train" else split.generated_val_seeds
    for kind in split.generated_kinds:
        for seed in seeds:
            try:
                src = generated_map(kind, seed, cell_m)
            except CgsimError as exc:  # a generator kind not available (yet)
                warnings.warn(f"predictor data: skipping generator {kind!r}: {exc}", stacklevel=2)
                break
            out.append(("generated", src.name, int(src.occupied.sum()), partial(lambda s: s, src)))
    return out


def _n_tiles(cfg: DataConfig, family: str, src: SourceMap, tile: int, part: str) -> int:
    if family == "generated":
        return cfg.tiles_per_generated_map
    if part == "val":
        return cfg.val_tiles_per_map
    area = src.occupied.size / tile**2
    return int(
        np.clip(round(cfg.tiles_per_area * area), cfg.min_tiles_per_map, cfg.max_tiles_per_map)
    )


def build_tileset(
    cfg: DataConfig, tile: int, cell_m: float, part: str, progress: bool = True
) -> TileSet:
    """Build (or load from the cache) the ``part`` ('train' or 'val') tiles."""
    if part not in ("train", "val"):
        raise ConfigError(f"data part must be 'train' or 'val', got {part!r}")
    split = load_split(project_path(cfg.split_file))
    sources = _sources(split, part, cell_m)
    key = {
        "v": CACHE_VERSION,
        "cfg": {
            k: v for k, v in dataclasses.asdict(cfg).items() if k not in ("cache_dir", "split_file")
        },
        "tile": tile,
        "cell_m": cell_m,
        "part": part,
        "sources": [(fam, name, size) for fam, name, size, _ in sources],
    }
    if split.contexts.approach_fraction > 0:  # walk-only sets keep the cache names they had
        key["contexts"] = to_table(split.contexts)
    digest = hashlib.sha1(json.dumps(key, sort_keys=True).encode()).hexdigest()[:12]
    cache = project_path(cfg.cache_dir) / f"tiles_{part}_{digest}.npz"
    if cache.exists():
        with np.load(cache) as z:
            return TileSet(z["truth"], z["context"], z["family"], z["source"])
    rng = np.random.default_rng([cfg.seed, 0 if part == "train" else 1])
    parts_t, parts_c, fams, names = [], [], [], []
    for fam, _, _, load in tqdm(sources, desc=f"tiles ({part})", disable=not progress, leave=False):
        src = load()
        n = _n_tiles(cfg, fam, src, tile, part)
        t, c = cut_tiles(src, n, tile, cell_m, rng, split.contexts)
        parts_t.append(t)
        parts_c.append(c)
        fams += [fam] * n
        names += [src.name] * n
    if not parts_t:
        raise ConfigError(
            f"no {part} maps found (shared maps at {shared_maps_dir()} and generators)"
        )
    ts = TileSet(np.concatenate(parts_t), np.concatenate(parts_c), np.array(fams), np.array(names))
    cache.parent.mkdir(parents=True, exist_ok=True)
    tmp = cache.with_suffix(".part.npz")
    np.savez_compressed(tmp, truth=ts.truth, context=ts.context, family=ts.family, source=ts.source)
    tmp.replace(cache)
    return ts


def generated_tileset(
    kinds: list[str], seeds: range, n_per_map: int, tile: int, cell_m: float, seed: int = 0
) -> TileSet | None:
    """Tiles from the world generators only (no shared data needed); None if unavailable."""
    rng = np.random.default_rng(seed)
    parts_t, parts_c, names = [], [], []
    for kind in kinds:
        for s in seeds:
            try:
                src = generated_map(kind, s, cell_m)
            except CgsimError:
                break
            if src is None:
                return None
            t, c = cut_tiles(src, n_per_map, tile, cell_m, rng)
            parts_t.append(t)
            parts_c.append(c)
            names += [src.name] * n_per_map
    if not parts_t:
        return None
    n = len(names)
    return TileSet(
        np.concatenate(parts_t),
        np.concatenate(parts_c),
        np.array(["generated"] * n),
        np.array(names),
    )
