"""The retrained predictor's split: no world that a flight or a study uses is in training.

Parses every world preset (worlds/*.toml) and every study (cgsim/experiments/studies/*.toml,
including the real-map suite and the Berlin courtyards), collects the map files they name and the
generator seeds they use, and checks that none of them is in the training part of
models/predictor/split_approach.toml, by file and by seed.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

import pytest

from cgsim.paths import PREDICTOR_DIR, PROJECT_DIR, shared_maps_dir
from cgsim.predict.dataset import Split, load_split
from cgsim.predict.sources import real_map_files

SPLIT = PREDICTOR_DIR / "split_approach.toml"
FLOWN = sorted((PROJECT_DIR / "worlds").glob("*.toml")) + sorted(
    (PROJECT_DIR / "cgsim" / "experiments" / "studies").glob("*.toml")
)


def used_worlds(paths: list[Path]) -> tuple[set[str], set[tuple[str, int]]]:
    """(map file stems, (generator kind, seed) pairs) named anywhere in these TOML files."""
    stems: set[str] = set()
    seeds: set[tuple[str, int]] = set()

    def visit(node: Any) -> None:
        if isinstance(node, dict):
            if isinstance(node.get("file"), str):
                stems.add(Path(node["file"].removeprefix("shared:")).stem)
            if isinstance(node.get("generator"), str):
                seeds.add((node["generator"], int(node.get("seed", 0))))
            for value in node.values():
                visit(value)
        elif isinstance(node, list):
            for value in node:
                visit(value)

    for path in paths:
        visit(tomllib.loads(path.read_text()))
    return stems, seeds


def leaks(split: Split, stems: set[str], seeds: set[tuple[str, int]]) -> list[str]:
    """What of the used worlds the split would train on (empty when the split is clean).

    Seeds are compared across kinds: a training map of another kind from a preset's seed is
    still refused, so the rule needs no knowledge of which kinds resemble which."""
    out = sorted(stems & set(split.real_train))
    out += [f"{kind}-{seed}" for kind, seed in sorted(seeds) if seed in split.generated_train_seeds]
    return out


def test_flights_and_studies_name_the_worlds_the_split_must_avoid():
    """The parse finds what the issue lists: Berlin (city tiles, courtyards), the room maps, 30
    HouseExpo plans, and the generated presets' seeds."""
    stems, seeds = used_worlds(FLOWN)
    assert {"Berlin_0_1024", "room-32-32-4", "room-64-64-8", "room-64-64-16"} <= stems
    assert sum(len(s) == 32 for s in stems) == 30  # HouseExpo plans are named by their hash
    assert ("dead_end", 0) in seeds and ("street_blocks", 7) in seeds
    assert len(seeds) == 9  # measured: 4 dead_end, 2 forest, 1 rooms, 2 street_blocks


def test_no_flown_world_is_trained_on():
    split = load_split(SPLIT)
    stems, seeds = used_worlds(FLOWN)
    assert leaks(split, stems, seeds) == []
    assert not set(split.real_train) & set(split.real_val)
    assert set(split.generated_train_seeds).isdisjoint(split.generated_val_seeds)
    # the files a flight uses are validation files: scored, never trained on
    shared = {p.stem for p in real_map_files(shared_maps_dir())}
    assert stems & shared <= set(split.real_val)


def test_the_leak_check_can_fail():
    """The same check on the shipped split (trained on Berlin and on seeds 0-59) reports it."""
    shipped = load_split(PREDICTOR_DIR / "split.toml")
    found = leaks(shipped, *used_worlds(FLOWN))
    assert "Berlin_0_1024" in found and "dead_end-0" in found and "street_blocks-7" in found


def test_split_covers_the_shared_maps_and_keeps_the_shipped_validation_files():
    """Every shared map file is assigned; the shipped checkpoint's validation files stay in
    validation, so both checkpoints can be scored on files neither trained on."""
    split = load_split(SPLIT)
    shipped = load_split(PREDICTOR_DIR / "split.toml")
    assert set(shipped.real_val) <= set(split.real_val)
    assert "dead_end" not in split.generated_kinds  # its default U is the dead_end preset's
    assert "traps" in split.generated_kinds
    files = real_map_files(shared_maps_dir())
    if not files:
        pytest.skip(f"shared maps not found at {shared_maps_dir()}")
    assert {p.stem for p in files} == set(split.real_train) | set(split.real_val)


def test_training_config_uses_the_split_writes_under_logs_and_fits_20_mb():
    from cgsim.predict.config import load_config
    from cgsim.predict.model import DenoiserUNet, n_params

    cfg = load_config(PREDICTOR_DIR / "train_approach.toml")
    assert Path(cfg.data.split_file).name == SPLIT.name
    for folder in (cfg.data.cache_dir, cfg.train.run_dir, cfg.train.out_dir):
        assert Path(folder).parts[0] == "logs", folder  # never the shipped models/predictor
    # the lean checkpoint holds the EMA weights as float32 (plus a small config)
    assert 4 * n_params(DenoiserUNet(cfg.model)) <= 20e6  # measured 5.5 MB (1.38 M parameters)
