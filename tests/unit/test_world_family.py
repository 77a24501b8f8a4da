"""The dead-end family: disjoint seed splits that training and studies keep to, and the worlds'
geometry (deterministic, connected, the straight way meets the structure, closed vs open)."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from cgsim.errors import ConfigError
from cgsim.paths import PREDICTOR_DIR, PROJECT_DIR
from cgsim.world.families import DEAD_END_FAMILY, FAMILY_SEEDS, SeedSplit, family_world_spec
from cgsim.world.gen.dead_end_family import (
    DeadEndFamilyParams,
    DeadEndFamilyWorld,
    dead_end_family_layout,
    dead_end_family_world,
)
from cgsim.world.gen.traps import rasterise
from cgsim.world.generators import MIN_GAP_M, generate
from cgsim.world.grid import OccupancyMap
from cgsim.world.ops import inflate

SPLIT = PREDICTOR_DIR / "split_family.toml"
TRAIN_CONFIG = PREDICTOR_DIR / "train_family.toml"
FLOWN_DIRS = ("worlds", "planners", "cgsim")
"""Where presets and studies live (studies anywhere under the package)."""
SEEDS = FAMILY_SEEDS[DEAD_END_FAMILY]


def flown_tomls() -> list[Path]:
    return sorted(p for d in FLOWN_DIRS for p in (PROJECT_DIR / d).rglob("*.toml"))


def generated_worlds(tables: list[Any]) -> set[tuple[str, int]]:
    """(generator kind, seed) of every generated map these parsed TOML tables name."""
    found: set[tuple[str, int]] = set()

    def visit(node: Any) -> None:
        if isinstance(node, dict):
            if isinstance(node.get("generator"), str):
                found.add((node["generator"], int(node.get("seed", 0))))
            for value in node.values():
                visit(value)
        elif isinstance(node, list):
            for value in node:
                visit(value)

    for table in tables:
        visit(table)
    return found


def untested_family_seeds(worlds: set[tuple[str, int]]) -> list[int]:
    """Family seeds flown outside the test range."""
    return sorted(s for kind, s in worlds if kind == DEAD_END_FAMILY and s not in SEEDS.test)


# --- seed splits ----------------------------------------------------------------------------


def test_seed_ranges_are_disjoint_and_the_check_can_fail() -> None:
    for split in FAMILY_SEEDS.values():
        parts = [set(split.train), set(split.val), set(split.test)]
        assert all(parts)
        assert not parts[0] & parts[1] and not parts[0] & parts[2] and not parts[1] & parts[2]
    assert SEEDS.part_of(SEEDS.test.start) == "test" and SEEDS.part_of(-1) is None
    with pytest.raises(ConfigError, match="overlaps"):
        SeedSplit(train=range(0, 10), val=range(9, 12), test=range(20, 30))


def test_family_split_trains_on_train_seeds_and_validates_on_val_seeds() -> None:
    from cgsim.predict.config import load_config
    from cgsim.predict.dataset import load_split

    split = load_split(SPLIT)
    assert DEAD_END_FAMILY in split.generated_kinds
    assert set(split.generated_train_seeds) <= set(SEEDS.train)
    assert set(split.generated_val_seeds) <= set(SEEDS.val)
    cfg = load_config(TRAIN_CONFIG)
    assert Path(cfg.data.split_file).name == SPLIT.name
    for folder in (cfg.data.cache_dir, cfg.train.run_dir, cfg.train.out_dir):
        assert Path(folder).parts[0] == "logs", folder  # never the shipped models/predictor


def test_presets_and_studies_fly_test_seeds_only() -> None:
    paths = flown_tomls()
    assert {"dead_end.toml", "dead_ends.toml", "cg.toml"} <= {p.name for p in paths}
    worlds = generated_worlds([tomllib.loads(p.read_text()) for p in paths])
    assert ("dead_end", 0) in worlds  # the walk finds the presets' generators
    assert untested_family_seeds(worlds) == []
    # no world flown, of any kind, takes a seed the family trains or validates on
    assert not {s for _, s in worlds} & (set(SEEDS.train) | set(SEEDS.val))


def test_the_study_check_can_fail() -> None:
    study = {"worlds": [{"map": {"generator": DEAD_END_FAMILY, "seed": SEEDS.train.start}}]}
    assert untested_family_seeds(generated_worlds([study])) == [SEEDS.train.start]


# --- the generator --------------------------------------------------------------------------


def test_same_seed_same_world_and_seeds_differ() -> None:
    seed = SEEDS.test.start
    a, b = generate(DEAD_END_FAMILY, seed), generate(DEAD_END_FAMILY, seed)
    assert np.array_equal(a.occupied, b.occupied)
    assert dead_end_family_world(seed) == dead_end_family_world(seed)
    others = [generate(DEAD_END_FAMILY, seed + k).occupied for k in range(1, 6)]
    assert min(np.mean(a.occupied != o) for o in others) > 0.01  # measured 0.035-0.073


def _cell(m: OccupancyMap, xy: tuple[float, float]) -> tuple[int, int]:
    ix, iy = m.world_to_cell(np.asarray(xy))
    return int(iy), int(ix)


def _frame_mask(world: DeadEndFamilyWorld, m: OccupancyMap, rects: list) -> np.ndarray:
    return rasterise(rects, np.asarray(world.mouth_xy), world.angle_rad, m.shape, m.resolution_m)


@pytest.mark.parametrize("seed", range(0, 40))
def test_world_is_connected_and_the_straight_way_meets_the_structure(seed: int) -> None:
    from cgsim.grid.search import cell_path

    world = dead_end_family_world(seed)
    m = generate(DEAD_END_FAMILY, seed)
    free = ~inflate(m, 0.3)  # the drone's radius plus margin, as the flights plan
    start, goal = _cell(m, world.start_xy), _cell(m, world.goal_xy)
    assert cell_path(free, start, goal) is not None, world.variant
    # the mouth faces the start: the start lies in front of it, the goal behind the back
    inward = np.asarray(world.inward_xy)
    assert np.dot(np.subtract(world.start_xy, world.mouth_xy), inward) < -4.0
    beyond = np.dot(np.subtract(world.goal_xy, world.mouth_xy), inward)
    assert beyond > world.depth_m + world.wall_m
    # the straight way enters the mouth and crosses the interior
    mid = world.before_mouth_xy(-world.depth_m / 2)
    v = np.dot(np.subtract(mid, world.mouth_xy), [-inward[1], inward[0]])
    assert abs(v) < world.width_m / 2 - world.lip_m
    length = math.dist(world.start_xy, world.goal_xy)
    t = np.linspace(0, 1, int(length / 0.02))
    line = np.asarray(world.start_xy) + np.outer(t, np.subtract(world.goal_xy, world.start_xy))
    hit = m.is_occupied_world(line)
    assert not hit[t * length < world.mouth_along_m - 0.3].any()  # nothing before the mouth
    if world.closed:  # first met at the back wall
        first_m = t[np.argmax(hit)] * length - world.mouth_along_m
        assert hit.any() and world.depth_m - 0.5 < first_m < world.depth_m + world.wall_m + 0.5
    if world.back == "none":
        assert not hit.any()


@pytest.mark.parametrize("seed", range(0, 40))
def test_closed_structures_trap_and_open_ones_let_through(seed: int) -> None:
    """With the mouth (and an L's open side) walled up, the interior reaches the goal only
    through an open structure's back: closed means no way through."""
    world = dead_end_family_world(seed)
    m = generate(DEAD_END_FAMILY, seed)
    hw, wall = world.width_m / 2, world.wall_m
    blocks = [(-0.6, -hw - wall - 0.6, 0.0, hw + wall + 0.6)]  # across the mouth
    if world.shape == "l":  # and along the armless side
        side = [r for r in world.walls if r[0] == 0.0 and r[2] == world.depth_m]
        v0 = side[0][1] if side and side[0][1] > 0 else None
        blocks.append(
            (-0.6, hw, world.depth_m + wall + 0.6, hw + 0.6)
            if v0 is None
            else (-0.6, -hw - 0.6, world.depth_m + wall + 0.6, -hw)
        )
    walled = m.with_occupied(m.occupied | _frame_mask(world, m, blocks))
    free = ~inflate(walled, 0.3)
    from scipy import ndimage

    labels, _ = ndimage.label(free)
    inside = labels[_cell(m, world.before_mouth_xy(-world.depth_m / 2))]
    assert inside > 0
    assert (inside == labels[_cell(m, world.goal_xy)]) == (not world.closed), world.variant


def test_closed_fraction_is_met() -> None:
    for fraction in (0.5, 0.2):
        p = DeadEndFamilyParams(closed_fraction=fraction)
        closed = np.mean([dead_end_family_layout(s, p).closed for s in SEEDS.test[:200]])
        assert abs(closed - fraction) < 0.08, closed  # measured 0.46 (0.5), 0.185 (0.2)
    for fraction in (0.0, 1.0):
        p = DeadEndFamilyParams(closed_fraction=fraction)
        assert {dead_end_family_layout(s, p).closed for s in range(50)} == {bool(fraction)}


def test_every_shape_and_back_occurs() -> None:
    worlds = [dead_end_family_layout(s, DeadEndFamilyParams()) for s in SEEDS.test[:200]]
    variants = {w.variant for w in worlds}
    assert {"u", "l", "courtyard", "open_u", "open_l", "street"} <= variants
    assert {w.back for w in worlds} == {"wall", "gap", "none"}
    assert min(w.gap_m for w in worlds if w.back == "gap") >= 1.6  # mouth_min_m


def test_gaps_admit_the_drone() -> None:
    """Inflating by half the minimum gap less a cell splits no free region (as for every kind)."""
    from scipy import ndimage

    for seed in range(30):
        m = generate(DEAD_END_FAMILY, seed)
        n_free = ndimage.label(~m.occupied)[1]
        n_inflated = ndimage.label(~inflate(m, MIN_GAP_M / 2 - 0.1))[1]
        assert n_inflated == n_free, f"seed {seed}: {n_free} free regions -> {n_inflated}"


def test_world_spec_flies_the_task_and_bad_params_raise() -> None:
    from cgsim.run.endpoints import check_endpoints
    from cgsim.world.build import build_world

    seed = SEEDS.test.start
    world = build_world(family_world_spec(seed))
    check_endpoints(world)
    assert world.start_xy == dead_end_family_world(seed).start_xy
    with pytest.raises(ConfigError, match="field 'closed_fraction' = 1.5"):
        generate(DEAD_END_FAMILY, 0, closed_fraction=1.5)
    with pytest.raises(ConfigError, match="field 'depth_max_m'"):
        dead_end_family_world(0, depth_min_m=5.0, depth_max_m=4.0)
    with pytest.raises(ConfigError, match="do not fit"):
        generate(DEAD_END_FAMILY, 0, size_m=12.0)
