"""The real-map suite (studies/real_maps.toml) and the hard presets (worlds/*.toml)."""

from __future__ import annotations

import math

import pytest

from cgsim.experiments.case_finder import case_path_m, clearance_field_m
from cgsim.experiments.config import load_sweep_config
from cgsim.experiments.real_maps import CLEARANCE_M, DETOUR_MIN, OCCUPIED_RANGE, STUDY_PATH
from cgsim.paths import shared_maps_dir
from cgsim.world.build import build_world
from cgsim.world.presets import load_world

HARD_PRESETS = ("corridor_diagonal", "doors_narrow", "goal_near_wall")
needs_maps = pytest.mark.skipif(
    not (shared_maps_dir() / "movingai").is_dir(),
    reason=f"the shared benchmark maps folder {shared_maps_dir()} is absent (CGSIM_SHARED_MAPS)",
)


def _clearance_at(world, xy):
    m = world.map
    (ix, iy) = m.world_to_cell(xy)
    return float(clearance_field_m(m.occupied, m.resolution_m)[iy, ix])


def test_study_parses_with_mixed_families():
    config = load_sweep_config(STUDY_PATH)
    assert len(config.worlds) >= 60
    families = {w.family for w in config.worlds}
    assert families == {"city", "rooms", "house"}
    assert config.seeds == [0] and {"oracle", "cn"} <= set(config.planners)
    for fam in families:
        members = [w for w in config.worlds if w.family == fam]
        held = [w for w in members if w.name.startswith("heldout_")]
        assert all(w.name.startswith(("heldout_", "tune_")) for w in members)
        assert abs(len(held) - len(members) / 2) <= 1, fam
    # one case per tile or plan, never the same place twice
    places = [(w.map.file, w.map.resolution_m, w.map.crop) for w in config.worlds]
    assert len(set(places)) == len(places)
    for w in config.worlds:
        assert w.map.resample_m == 0.1 and w.description


@pytest.mark.slow  # builds every real-map world
@needs_maps
def test_every_case_is_fair_on_its_built_world():
    for spec in load_sweep_config(STUDY_PATH).worlds:
        world = build_world(spec)
        m = world.map
        assert m.resolution_m == pytest.approx(0.1)
        assert OCCUPIED_RANGE[0] <= m.occupied.mean() <= OCCUPIED_RANGE[1], spec.name
        if spec.family != "house":
            assert m.shape == (128, 128), spec.name  # 12.8 m tiles
        for xy in (world.start_xy, world.goal_xy):
            assert _clearance_at(world, xy) >= CLEARANCE_M - 1e-9, spec.name
        path = case_path_m(m.occupied, m.resolution_m, world.start_xy, world.goal_xy, CLEARANCE_M)
        straight = math.dist(world.start_xy, world.goal_xy)
        assert math.isfinite(path), spec.name
        assert path / 1.0824 >= DETOUR_MIN * straight - 0.01, spec.name


@pytest.mark.parametrize("name", HARD_PRESETS)
def test_hard_presets_build_with_clear_ends(name):
    world = load_world(name)
    m = world.map
    for xy in (world.start_xy, world.goal_xy):
        assert _clearance_at(world, xy) >= 0.15
    path = case_path_m(m.occupied, m.resolution_m, world.start_xy, world.goal_xy, 0.15)
    assert math.isfinite(path)


def test_goal_near_wall_is_near_a_wall():
    world = load_world("goal_near_wall")
    assert _clearance_at(world, world.goal_xy) < 0.4
