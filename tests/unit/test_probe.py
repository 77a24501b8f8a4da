"""The approach probe: the trap and its mouth on the dead-end presets, approach contexts, and the
recall / precision it reports, checked against predictors whose answers are known (the true map,
unknown-as-free) and the nearest-cell fill. Grid ray casts only (no MuJoCo, no torch); ~1 s.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from cgsim.errors import ConfigError
from cgsim.predict import make_predictor
from cgsim.predict.probe import (
    DEAD_ENDS,
    ApproachProbeConfig,
    approach_context,
    approach_probe,
    find_trap,
    probe_world,
    run_approach_probe,
)
from cgsim.world.presets import load_world, match_presets

FAST = ApproachProbeConfig(seeds=1, k=2)


@pytest.fixture(scope="module")
def worlds():
    return {name: load_world(name) for name in DEAD_ENDS}


def test_the_dead_end_presets_are_probed():
    assert sorted(DEAD_ENDS) == match_presets("dead_end*")


@pytest.mark.parametrize("name", DEAD_ENDS)
def test_trap_and_mouth(worlds, name):
    world = worlds[name]
    trap = find_trap(world)
    start = np.asarray(world.start_xy)
    # the mouth lies on the start-goal line (same row here), west of every wall cell
    assert trap.mouth_xy[1] == pytest.approx(start[1])
    cols = np.flatnonzero(trap.walls.any(axis=0))
    mouth_col = world.map.frame.world_to_cell(trap.mouth_xy)[0]
    assert mouth_col == cols[0]
    # a U: walls across the line at the back, and arms along it on both sides
    rows = np.flatnonzero(trap.walls.any(axis=1))
    assert rows[0] < world.map.frame.world_to_cell(start)[1] < rows[-1]
    assert trap.walls.sum() >= 150  # measured 156-222 cells
    # the scored region holds the whole trap
    assert trap.walls[trap.region].sum() == trap.walls.sum()


def test_approach_context_sees_more_of_the_trap_closer_to_it(worlds):
    world = worlds["dead_end_deep"]
    trap = find_trap(world)
    start = np.asarray(world.start_xy)
    unit = (trap.mouth_xy - start) / np.linalg.norm(trap.mouth_xy - start)
    unseen = []
    for d in (4.0, 3.0, 2.0):
        ctx = approach_context(world, trap.mouth_xy - d * unit, FAST)
        ix, iy = world.map.frame.world_to_cell(start)
        assert ctx.known[iy, ix]  # scanned from the start on
        unseen.append(int((trap.walls & ~ctx.known).sum()))
    assert unseen[0] > unseen[2] > 0  # closer: more wall seen, the back wall still hidden


def test_truth_predicts_every_unseen_wall_exactly(worlds):
    truth = make_predictor("truth")
    world = worlds["dead_end"]
    truth.reset(world.map)
    result = probe_world(truth, world, FAST)
    for scores in [result["pooled"], *result["by_distance_m"].values()]:
        assert scores["unseen_wall_cells"] > 0
        assert scores["recall_mean"] == scores["recall_sample"] == 1.0
        assert scores["precision_mean"] == scores["precision_sample"] == 1.0
    assert list(result["by_distance_m"]) == ["4", "3", "2"]
    seen = [result["by_distance_m"][d]["seen_wall_fraction"] for d in ("4", "3", "2")]
    wall = result["wall_cells"]
    unseen = [result["by_distance_m"][d]["unseen_wall_cells"] for d in ("4", "3", "2")]
    assert seen == [round(1 - u / wall, 4) for u in unseen]  # seen + unseen = the whole trap
    assert 0 <= seen[0] < seen[2] < 0.5  # little of the U is seen before its mouth (4 m: none)


def test_unknown_as_free_predicts_no_wall(worlds):
    out = approach_probe(make_predictor("unknown_as_free"), [worlds["dead_end_wide"]], FAST)
    scores = out["all"]
    assert scores["recall_mean"] == scores["recall_sample"] == 0.0
    assert scores["precision_mean"] is None  # nothing predicted: precision undefined, not 0
    assert scores["predictions"] == 3  # 3 distances x 1 seed


def test_nearest_fill_over_all_dead_ends(worlds):
    """The inpainting baseline extends the arms it has seen: some recall, low precision."""
    out = approach_probe(make_predictor("nearest"), [worlds[n] for n in DEAD_ENDS], FAST)
    assert set(out["worlds"]) == set(DEAD_ENDS)
    pooled = out["all"]
    assert pooled["predictions"] == 4 * 3
    assert pooled["unseen_wall_cells"] == sum(
        w["pooled"]["unseen_wall_cells"] for w in out["worlds"].values()
    )
    assert 0.02 < pooled["recall_mean"] < 0.3  # measured 0.064
    assert 0.02 < pooled["precision_mean"] < 0.5  # measured 0.120
    assert pooled["recall_sample"] == pooled["recall_mean"]  # its samples are its mean


def test_a_distance_beyond_the_start_is_an_error(worlds):
    with pytest.raises(ConfigError, match="distances_m"):
        probe_world(
            make_predictor("nearest"),
            worlds["dead_end"],
            ApproachProbeConfig(distances_m=(30.0,), seeds=1),
        )


def test_contexts_inside_the_trap_see_more_of_it(worlds):
    """Distances at the mouth (0) and past it (negative): the context holds more of the trap's
    wall than 2 m before it, and the truth still scores 100 %."""
    world = worlds["dead_end"]
    cfg = ApproachProbeConfig(distances_m=(2.0, 0.0, -1.5), seeds=1)
    truth = make_predictor("truth")
    truth.reset(world.map)
    out = probe_world(truth, world, cfg)["by_distance_m"]
    seen = [out[k]["seen_wall_fraction"] for k in ("2", "0", "-1.5")]
    assert seen[0] < seen[1] < seen[2]
    assert out["-1.5"]["recall_mean"] == 1.0 and out["-1.5"]["precision_mean"] == 1.0


def test_a_distance_that_stops_inside_an_obstacle_is_an_error(worlds):
    with pytest.raises(ConfigError, match=r"inside an obstacle.*distances_m"):
        probe_world(
            make_predictor("nearest"),
            worlds["dead_end"],
            ApproachProbeConfig(distances_m=(-20.0,), seeds=1),
        )


def test_probe_of_the_diffusion_model_with_the_cg_presets_sampler_steps(tmp_path):
    report = run_approach_probe(
        k=2, out_dir=tmp_path, presets=("dead_end",), distances_m=(2.0,), sampler_steps=4
    )
    assert report["sampler_steps"] == 4
    assert (tmp_path / "approach_probe.json").exists()
    assert 0.0 <= report["all"]["recall_sample"] <= 1.0


def test_scores_by_distance_from_the_context_partition_the_unseen_cells(worlds):
    truth = make_predictor("truth")
    world = worlds["dead_end_deep"]
    truth.reset(world.map)
    result = probe_world(truth, world, FAST)
    bands = result["by_reach_m"]
    assert list(bands) == ["0-1", "1-2", "2-3", "3-4", ">4"]
    assert (
        sum(b["unseen_wall_cells"] for b in bands.values())
        == (result["pooled"]["unseen_wall_cells"])
    )
    assert all(b["predictions"] == result["pooled"]["predictions"] for b in bands.values())
    for band in bands.values():
        if band["unseen_wall_cells"]:
            assert band["recall_mean"] == band["precision_mean"] == 1.0
    free = approach_probe(make_predictor("unknown_as_free"), [world], FAST)["all"]["by_reach_m"]
    assert [b["recall_mean"] for b in free.values() if b["unseen_wall_cells"]] == [0.0] * 5


def test_reach_bands_must_increase(worlds):
    cfg = replace(FAST, reach_bands_m=(2.0, 1.0))
    with pytest.raises(ConfigError, match="reach_bands_m"):
        probe_world(make_predictor("nearest"), worlds["dead_end"], cfg)


def test_a_longer_sensor_range_reaches_the_wide_traps_arms_from_outside(worlds):
    world = [worlds["dead_end_wide"]]  # arms 5.5 m either side of the approach line
    free = make_predictor("unknown_as_free")
    standard = approach_probe(free, world, replace(FAST, distances_m=(4.0, 2.0)))
    long_range = approach_probe(free, world, replace(FAST, distances_m=(4.0, 2.0), max_range_m=8.0))
    assert standard["max_range_m"] == 4.0 and long_range["max_range_m"] == 8.0
    assert standard["all"]["seen_wall_fraction"] == 0.0  # out of a 4 m sensor's reach
    assert long_range["all"]["seen_wall_fraction"] > 0.1
    assert long_range["all"]["unseen_wall_cells"] < standard["all"]["unseen_wall_cells"]


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("max_range_m", 0.0, "field 'max_range_m' = 0.0: must be > 0"),
        ("k", 0, "field 'k' = 0: must be >= 1"),
        ("threshold", 1.5, "field 'threshold' = 1.5: must be <= 1"),
        ("step_m", float("nan"), "field 'step_m' = nan: must be a finite number"),
    ],
)
def test_bad_probe_settings_are_config_errors_naming_the_field(field, value, message):
    with pytest.raises(ConfigError, match=f"^approach probe: {message}"):
        ApproachProbeConfig(**{field: value})
