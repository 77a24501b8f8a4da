"""CG-Q_t against CN-Q_t on a dead end: as many successes, and a shorter path where it was.

The paper's claim is that CG flies shorter. With the shipped predictor and RRT* checked by the grid
search the gain shows on one dead-end preset, ``dead_end_wide`` (2.7 % shorter over 10 seeds in the
`dead_ends` study, the only generated preset where cg is shorter by more than 0.2 %: the predictor
does not foresee a trap it has not seen), so this file holds what is measured: cg succeeds as often
as cn there and its paired mean path is shorter by at least a margin. A ``cg_truth`` flight (the
ceiling reference: the true map in cg's windows) holds that the planner and the persistent belief
deliver when the prediction is right. ``cn`` and ``cg`` fly the same seeds (real MuJoCo flights, run
in parallel by the sweep machinery on 2 workers); flights are deterministic per seed, so the numbers
are reproducible and a regression shows as a number. Path lengths are compared over the seeds both
planners finish (paired), so a failure of one does not bias the other's mean.
Budget: PRESETS x SEEDS x 2 = 20 flights, ~250 s of CPU (cg flights dominate: ~40 diffusion
predictions of ~0.06-0.1 s each per flight), ~2 min on 2 free cores, ~5 min on loaded ones.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cgsim.experiments.config import load_sweep_config
from cgsim.experiments.results import read_rows
from cgsim.experiments.runner import SweepOptions, run_sweep
from cgsim.planning import ItbrGuidance, load_planner_config
from cgsim.run.episode import EpisodeConfig, run_episode
from cgsim.world.presets import load_world

pytestmark = pytest.mark.slow

PRESETS = ["dead_end_wide"]
"""The preset where cg flies shorter than cn (paired over seeds 0-9: cg 37.11 m vs cn 38.16 m with
the shipped predictor and planners; with RRT* unchecked, the release before, 36.9 m vs 39.8 m).
One preset keeps this file within its budget."""
SEEDS = 10
MIN_PAIRED_GAIN_M = 0.5
"""cg's paired mean path must be shorter than cn's by at least this (measured 1.05 m, 95 % CI
[0.14, 1.88] m, with the shipped predictor and planners; 1.24 m not going to look. With RRT*
unchecked, the release before, it was 2.95 m: cn's RRT* then missed gaps the grid check finds,
and most of that gain was cn's loss, not cg's foresight)."""

STUDY = """name = "cg_regression"
planners = ["cn", "cg"]
seeds = {seeds}
initial_context = [0.0]
sensor = "planar_360"
logs = false
{worlds}
"""


@pytest.fixture(scope="module")
def rows(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("cg_regression")
    worlds = "\n".join(f'[[worlds]]\npreset = "{name}"\n' for name in PRESETS)
    study = tmp / "study.toml"
    study.write_text(STUDY.format(seeds=SEEDS, worlds=worlds))
    out = tmp / "results.jsonl"
    summary = run_sweep(load_sweep_config(study), SweepOptions(out=out, workers=2, progress=False))
    assert summary.errors == 0
    return read_rows(out)


def _table(rows: list[dict]) -> dict[str, dict[str, dict[int, dict]]]:
    """world -> planner -> seed -> row."""
    out: dict[str, dict[str, dict[int, dict]]] = {}
    for r in rows:
        c = r["config"]
        out.setdefault(c["world"], {}).setdefault(c["planner"], {})[c["seed"]] = r
    return out


def _print(table) -> None:
    print("\nworld               planner  success  paired mean path (m)  mean SPL")
    for world, by_planner in sorted(table.items()):
        both = _paired_seeds(by_planner)
        for planner in ("cn", "cg"):
            runs = by_planner[planner]
            succ = sum(r["outcome"] == "goal" for r in runs.values())
            path = np.mean([runs[s]["summary"]["path_length_m"] for s in both]) if both else np.nan
            spl = np.mean([r["summary"]["spl"] for r in runs.values()])
            print(f"{world:20s}{planner:9s}{succ:3d}/{len(runs):<5d}{path:14.2f}{spl:16.3f}")


def _paired_seeds(by_planner) -> list[int]:
    cn, cg = by_planner["cn"], by_planner["cg"]
    return sorted(s for s in cn if s in cg and cn[s]["outcome"] == cg[s]["outcome"] == "goal")


def test_cg_succeeds_at_least_as_often_as_cn(rows):
    table = _table(rows)
    _print(table)
    for world, by_planner in table.items():
        assert len(by_planner["cn"]) == len(by_planner["cg"]) == SEEDS, world
        succ = {
            p: sum(r["outcome"] == "goal" for r in by_planner[p].values()) for p in ("cn", "cg")
        }
        assert succ["cg"] >= succ["cn"], (world, succ)  # measured dead_end_wide: 10/10 vs 10/10


def test_cg_mean_path_is_shorter_than_cn(rows):
    for world, by_planner in _table(rows).items():
        both = _paired_seeds(by_planner)
        assert len(both) >= SEEDS - 2, (world, both)  # measured: all 10
        length = {
            p: float(np.mean([by_planner[p][s]["summary"]["path_length_m"] for s in both]))
            for p in ("cn", "cg")
        }
        # measured dead_end_wide (cg going to look): cg 37.11 m, cn 38.16 m
        assert length["cn"] - length["cg"] >= MIN_PAIRED_GAIN_M, (world, length)


def test_cg_with_a_perfect_predictor_flies_near_the_shortest_path():
    """The ceiling reference ``cg_truth`` (the true map in cg's windows, kept by the belief) on
    ``dead_end_deep``: the planner delivers when the prediction is right. One flight, ~2 s."""
    world = load_world("dead_end_deep")
    guidance = ItbrGuidance(load_planner_config("cg_truth"))
    result = run_episode(world, guidance, EpisodeConfig(seed=0), planner_name="cg_truth")
    summary = result.summary()
    assert summary["outcome"] == "goal"
    # measured 23.71 m against a 23.04 m shortest path (SPL 0.972); cn flies 34.00 m
    assert summary["spl"] >= 0.9, summary
    assert summary["path_length_m"] < 27.0, summary


def test_a_perfect_predictor_cut_at_2_m_past_the_context_gains_part_of_the_way():
    """The ceiling by reach (docs/cg.md): ``cg_truth`` with the true map only within 2 m of an
    observed cell, on the same ``dead_end_deep`` flight, lies between cn and the whole-window
    reference: foresight 2 m past the 4 m sensor is worth part of the gain. One flight, ~3 s."""
    config = load_planner_config("cg_truth")
    config = dataclasses.replace(
        config, provider_options={**config.provider_options, "predicted_reach_m": 2.0}
    )
    world = load_world("dead_end_deep")
    result = run_episode(world, ItbrGuidance(config), EpisodeConfig(seed=0), planner_name="r2")
    summary = result.summary()
    assert summary["outcome"] == "goal"
    # measured 29.76 m; the whole window 23.71 m, cn 34.00 m (same seed and machine)
    assert 26.0 < summary["path_length_m"] < 33.5, summary


def test_with_the_8_m_lidar_the_dead_end_is_no_trap_for_cn():
    """The sensor-range study (docs/cg.md): the sensor preset reaches the flight, and with twice
    the range cn sees the U in time to go round it, so little is left for any predictor to gain
    (over the four presets, 10 seeds: the oracle 9.4 % shorter than cn at 8 m, 30.9 % at 4 m).
    Two flights of ``dead_end_deep``, seed 0, ~8 s."""
    world = load_world("dead_end_deep")
    paths = {}
    for sensor in ("planar_360", "planar_360_8m"):
        guidance = ItbrGuidance(load_planner_config("cn"))
        config = EpisodeConfig(seed=0, sensor=sensor)
        summary = run_episode(world, guidance, config, planner_name="cn").summary()
        assert summary["outcome"] == "goal", (sensor, summary)
        paths[sensor] = summary["path_length_m"]
    # measured 34.00 m and 26.23 m; the oracle 22.52 m, the shortest path 23.04 m
    assert paths["planar_360_8m"] < 28.5, paths
    assert paths["planar_360"] - paths["planar_360_8m"] > 5.0, paths
