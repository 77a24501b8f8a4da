"""The ``twin`` reference: the posterior over a dead-end family world and its open/closed twin."""

from __future__ import annotations

import numpy as np
import pytest

from cgsim.errors import ConfigError
from cgsim.mapping.context import FREE, OCCUPIED, ContextMap
from cgsim.planning.config import load_planner_config
from cgsim.predict import make_predictor
from cgsim.predict.base import ReferencePredictor
from cgsim.predict.registry import predictor_names, reference_names
from cgsim.world.families import DEAD_END_FAMILY, FAMILY_SEEDS
from cgsim.world.gen.dead_end_family import DeadEndFamilyParams, dead_end_family_layout
from cgsim.world.generators import generate
from cgsim.world.grid import OccupancyMap

RES = 0.2


def family_map(want_closed: bool) -> OccupancyMap:
    """The first family test world (U shape) that is closed (or open), as the builder names it."""
    params = DeadEndFamilyParams(resolution_m=RES)
    for seed in FAMILY_SEEDS[DEAD_END_FAMILY].test:
        facts = dead_end_family_layout(seed, params)
        if facts.closed == want_closed and facts.shape == "u":
            m = generate(DEAD_END_FAMILY, seed, resolution_m=RES)
            assert m.name == f"{DEAD_END_FAMILY}(seed={seed})"
            return m
    raise AssertionError("no such test world")


def seen(truth: OccupancyMap, cells: np.ndarray) -> ContextMap:
    """A context that observed ``cells`` (H, W bool) as they are in ``truth``."""
    ctx = ContextMap(truth.shape, truth.resolution_m)
    ctx.state[cells] = np.where(truth.occupied[cells], OCCUPIED, FREE)
    return ctx


def differing(twin) -> np.ndarray:
    return twin._maps[0] != twin._maps[1]


@pytest.mark.parametrize("closed", [True, False])
def test_the_twin_differs_only_at_the_back(closed):
    truth = family_map(closed)
    twin = make_predictor("twin", truth=truth)
    diff = differing(twin)
    assert diff.any()
    facts = twin.facts
    rows, cols = np.nonzero(diff)
    centres = np.stack([(cols + 0.5) * RES, (rows + 0.5) * RES], 1)
    inward = np.asarray(facts.inward_xy)
    along = (centres - np.asarray(facts.mouth_xy)) @ inward
    # every differing cell lies at the back wall's depth: arms, lips and clutter are shared
    assert along.min() >= facts.depth_m - 2 * RES
    assert along.max() <= facts.depth_m + facts.wall_m + 2 * RES
    # the closed one of the pair holds the wall there
    closed_map = twin._maps[0] if closed else twin._maps[1]
    assert closed_map[diff].all()


@pytest.mark.parametrize("closed", [True, False])
def test_unseen_back_gives_the_prior_and_seen_back_the_truth(closed):
    truth = family_map(closed)
    twin = make_predictor("twin", truth=truth, closed_fraction=0.3)
    diff = differing(twin)
    blind = seen(truth, ~diff & (np.arange(truth.shape[1])[None, :] < 5))
    prior_true = 0.3 if closed else 0.7
    assert twin.posterior_true(blind) == pytest.approx(prior_true)
    pred = twin.predict(blind, k=200, rng=np.random.default_rng(1))
    share_true = np.mean([np.array_equal(s, truth.occupied) for s in pred.samples])
    assert share_true == pytest.approx(prior_true, abs=0.1)
    wall_prob = pred.prob[diff]
    closed_prob = 0.3
    assert np.allclose(wall_prob, closed_prob, atol=1e-6)
    # once the back is in sight the posterior is the truth in every sample
    looked = seen(truth, diff)
    assert twin.posterior_true(looked) > 0.999
    pred = twin.predict(looked, k=8, rng=np.random.default_rng(1))
    assert all(np.array_equal(s, truth.occupied) for s in pred.samples)


def test_one_wrong_cell_does_not_flip_the_posterior():
    truth = family_map(True)
    twin = make_predictor("twin", truth=truth)
    diff = differing(twin)
    looked = seen(truth, diff)
    one = tuple(np.argwhere(diff)[0])
    looked.state[one] = FREE  # one misread cell of a wall seen whole
    assert twin.posterior_true(looked) > 0.99


def test_twin_is_a_reference_with_a_clear_error_off_the_family():
    assert "twin" in reference_names() and "twin" not in predictor_names()
    twin = make_predictor("twin")
    assert isinstance(twin, ReferencePredictor)
    ctx = ContextMap((10, 10), RES)
    with pytest.raises(ConfigError, match="has no true map"):
        twin.predict(ctx)
    with pytest.raises(ConfigError, match="not a world of the 'dead_end_family' family"):
        twin.reset(OccupancyMap(np.zeros((10, 10), bool), RES, name="dead_end(seed=1)"))
    other = family_map(True)
    moved = OccupancyMap(np.roll(other.occupied, 3, axis=1), RES, name=other.name)
    with pytest.raises(ConfigError, match="default parameters"):
        twin.reset(moved)
    for bad in ({"closed_fraction": 1.0}, {"closed_fraction": "half"}, {"cell_error": 0.5}):
        with pytest.raises(ConfigError, match=next(iter(bad))):
            make_predictor("twin", **bad)


@pytest.mark.parametrize("name", ["cg_twin", "cg_twin_consensus", "cg_twin_sample"])
def test_twin_presets_load(name):
    cfg = load_planner_config(name)
    assert cfg.provider_options["predictor"] == "twin"
