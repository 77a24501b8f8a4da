"""The decision probe on three worlds of the dead-end family's test seeds, against predictors
whose decisions are known: the completion reference (it draws a sensed structure whole) avoids the
closed U 1 m before its mouth in every sample and never an open one; a predictor that predicts
nothing avoids nothing. Grid ray casts and searches only (no MuJoCo, no torch); ~2 s."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cgsim.cli import main
from cgsim.errors import ConfigError
from cgsim.predict import make_predictor
from cgsim.predict.probe_decision import (
    TEST_SEEDS,
    DecisionProbeConfig,
    decision_probe,
    decision_table,
    probe_point_context,
)
from cgsim.predict.sources import generated_map
from cgsim.world.gen.dead_end_family import dead_end_family_world

WORLDS = {6003: "open_u", 6004: "u", 6006: "street"}
"""Test seeds and their variants; 6004's U is 5.2 m wide and 4.9 m deep, so 1 m before its mouth
the sensor has seen 25 of its 118 cells (the two 9 m wide U's among the first 40 test seeds show
it 1-2 cells at 1 m: too few to draw)."""
AT_1M = DecisionProbeConfig(distances_m=(1.0,), k=2)


@pytest.fixture(scope="module")
def completion_report():
    return decision_probe(make_predictor("completion"), AT_1M, list(WORLDS))


def test_the_worlds_are_test_seeds_of_the_variants_named():
    for seed, variant in WORLDS.items():
        assert seed in TEST_SEEDS
        assert dead_end_family_world(seed).variant == variant


def test_completion_avoids_the_closed_u_and_never_an_open_one(completion_report):
    at_1m = completion_report["summary"]["1"]
    assert at_1m["closed"]["samples"] == {
        "n": 2,
        "around": 2,
        "through": 0,
        "blocked": 0,
        "avoid": 1.0,
    }
    assert at_1m["closed"]["mean"]["avoid"] == 1.0
    assert at_1m["open"]["samples"] == {
        "n": 4,
        "around": 0,
        "through": 4,
        "blocked": 0,
        "avoid": 0.0,
    }
    assert at_1m["open"]["mean"]["avoid"] == 0.0
    # the plans on the whole true map decide the same way
    assert at_1m["closed"]["truth"]["avoid"] == 1.0 and at_1m["open"]["truth"]["avoid"] == 0.0
    assert set(completion_report["by_variant"]["1"]) == {"open_u", "u", "street"}
    assert completion_report["skipped"] == []
    assert "| 1 m | 100 % (2/2) | 100 % (1/1) | - | 0 % (0/4) | 0 % (0/2) |" in decision_table(
        completion_report
    )


def test_a_predictor_that_predicts_nothing_avoids_nothing():
    report = decision_probe(make_predictor("unknown_as_free"), AT_1M, list(WORLDS))
    for group in ("closed", "open"):
        for kind in ("samples", "mean"):
            assert report["summary"]["1"][group][kind]["around"] == 0
    # ... though the true map says the U is to be avoided
    assert report["summary"]["1"]["closed"]["truth"]["avoid"] == 1.0


def test_a_reach_cap_drops_the_back_wall_far_from_the_sensed_area():
    # the U's back wall lies metres past what the sensor saw: capped at 0.4 m, it is gone
    capped = DecisionProbeConfig(distances_m=(1.0,), k=1, reach_m=0.4)
    report = decision_probe(make_predictor("completion"), capped, [6004])
    assert report["summary"]["1"]["closed"]["samples"]["through"] == 1


def test_contexts_stop_where_asked_and_see_more_closer():
    seed = 6004
    occupied = generated_map("dead_end_family", seed, 0.2).occupied
    facts = dead_end_family_world(seed)
    seen = []
    for d in (4.0, 1.0):
        got = probe_point_context(occupied, facts, d, AT_1M)
        assert got is not None
        ctx, here = got
        assert np.hypot(*(here - facts.before_mouth_xy(d))) < 0.25
        assert not facts.in_interior(here[None])[0]
        seen.append(int((ctx.occupied & occupied).sum()))
    assert seen[1] > seen[0]
    inside = np.add(facts.mouth_xy, np.multiply(facts.inward_xy, facts.depth_m / 2))
    assert facts.in_interior(inside[None])[0]


def test_bad_settings_are_refused():
    with pytest.raises(ConfigError, match="distances_m"):
        DecisionProbeConfig(distances_m=(-1.0,))
    with pytest.raises(ConfigError, match="worlds"):
        DecisionProbeConfig(worlds=len(TEST_SEEDS) + 1)


def test_command_writes_json_and_table(tmp_path, capsys):
    out = tmp_path / "probe"
    argv = ["predictor", "eval", "--probe", "decision", "--predictor", "completion"]
    argv += ["--worlds", "1", "--probe-distances=1", "--k", "1", "--out", str(out)]
    argv += ["--predictor-option", "min_sensed_cells=20"]
    assert main(argv) == 0
    printed = capsys.readouterr()
    report = json.loads((out / "decision_probe.json").read_text())
    assert json.loads(printed.out) == report["summary"]
    assert report["predictor"] == "completion" and report["predictor_options"] == {
        "min_sensed_cells": 20
    }
    assert report["worlds_probed"] == 1 and "| 1 m |" in printed.err
    assert (out / "decision_probe.md").read_text().startswith("| d before mouth |")
    assert main(["predictor", "eval", "--worlds", "3"]) == 2  # needs --probe decision
