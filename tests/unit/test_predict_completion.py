"""The ``completion`` reference: a true structure drawn whole once ``min_sensed_cells`` of its
cells are sensed, the predictor contract as ``truth`` keeps it, and its planner preset."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cgsim.errors import ConfigError
from cgsim.mapping.context import FREE, OCCUPIED, UNKNOWN, ContextMap
from cgsim.planning.cg_provider import CgProviderConfig, make_cg_provider
from cgsim.planning.config import load_planner_config
from cgsim.predict import make_predictor
from cgsim.predict.base import ReferencePredictor
from cgsim.predict.registry import predictor_names, reference_names
from cgsim.tables import from_table
from cgsim.world.grid import OccupancyMap


def u_map() -> OccupancyMap:
    """A 30 x 30 map: a U (arms rows 5 and 15, cols 5-20; back col 20) and a post at (25, 25)."""
    occ = np.zeros((30, 30), bool)
    occ[5, 5:21] = occ[15, 5:21] = True
    occ[5:16, 20] = True
    occ[25, 25] = True
    return OccupancyMap(occ, 0.2)


def sensed(truth: OccupancyMap, n_arm_cells: int) -> ContextMap:
    """Free floor west of the U, and the first ``n_arm_cells`` cells of its arms (tips first)."""
    ctx = ContextMap(truth.shape, truth.resolution_m)
    ctx.state[:, :5] = FREE
    cells = [(row, col) for col in range(5, 21) for row in (5, 15)][:n_arm_cells]
    for cell in cells:
        ctx.state[cell] = OCCUPIED
    return ctx


@pytest.mark.parametrize(("n_sensed", "drawn"), [(4, False), (5, True)])
def test_a_structure_is_drawn_whole_from_five_sensed_cells(n_sensed, drawn):
    truth = u_map()
    ctx = sensed(truth, n_sensed)
    pred = make_predictor("completion", truth=truth).predict(ctx, k=3)
    unknown = ctx.state == UNKNOWN
    u_cells = truth.occupied.copy()
    u_cells[25, 25] = False
    # the U's unseen cells (back wall included) are all or nothing; the unsensed post never
    assert np.array_equal(
        pred.samples[:, unknown & u_cells], np.full((3, (unknown & u_cells).sum()), drawn)
    )
    assert not pred.samples[:, 25, 25].any() and pred.prob[25, 25] == 0.0
    # nothing but the true structure: every other unknown cell free, probabilities 0 or 1
    assert not pred.samples[:, unknown & ~truth.occupied].any()
    assert set(np.unique(pred.prob)) <= {0.0, 1.0}
    assert np.array_equal(pred.prob, pred.samples[0].astype(np.float32))


def test_min_sensed_cells_is_an_option():
    truth = u_map()
    ctx = sensed(truth, 19)
    for need, drawn in ((19, True), (20, False)):
        pred = make_predictor("completion", min_sensed_cells=need, truth=truth).predict(ctx, k=1)
        assert bool(pred.samples[0, 10, 20]) is drawn  # the back wall's middle
    for bad in (0, 2.5, True):
        with pytest.raises(ConfigError, match="min_sensed_cells"):
            make_predictor("completion", min_sensed_cells=bad)


@pytest.mark.parametrize("region", [None, (slice(3, 20), slice(10, 28))])
def test_contract_as_truth_keeps_it(region):
    truth = u_map()
    ctx = sensed(truth, 8)
    ctx.state[10, 2] = OCCUPIED  # an observed cell the truth does not have: kept as observed
    ctx.state[5, 6] = FREE  # ... and one the other way round
    completion = make_predictor("completion")
    assert isinstance(completion, ReferencePredictor)
    with pytest.raises(ConfigError, match="no true map"):
        completion.predict(ctx)
    completion.reset(truth)
    out = completion.predict(ctx, region=region, k=3, rng=np.random.default_rng(1))
    rows, cols = region or (slice(0, 30), slice(0, 30))
    h, w = rows.stop - rows.start, cols.stop - cols.start
    assert out.prob.shape == (h, w) and out.samples.shape == (3, h, w)
    assert out.prob.dtype == np.float32 and out.samples.dtype == bool
    assert out.region == (rows, cols)
    known, occ = ctx.known[rows, cols], ctx.occupied[rows, cols]
    assert np.array_equal(out.samples[:, known], np.broadcast_to(occ[known], (3, known.sum())))
    assert np.array_equal(out.prob[known], occ[known].astype(np.float32))
    # deterministic: any seed, or none, gives the same K identical samples
    again = completion.predict(ctx, region=region, k=3, rng=np.random.default_rng(99))
    assert np.array_equal(again.samples, out.samples) and np.array_equal(again.prob, out.prob)
    assert (out.samples == out.samples[:1]).all()
    with pytest.raises(ConfigError, match="k"):
        completion.predict(ctx, k=0)
    with pytest.raises(ConfigError, match="same grid"):
        completion.predict(ContextMap((31, 30), 0.2))


def test_registered_as_a_reference_never_as_a_result():
    assert "completion" in reference_names()
    assert "completion" not in predictor_names()


def test_cg_completion_preset_is_cg_with_the_completion_reference():
    cg, ref = load_planner_config("cg"), load_planner_config("cg_completion")
    assert "reference" in ref.description.lower()
    opts = from_table(CgProviderConfig, ref.provider_options, "test", "provider_options")
    assert opts == CgProviderConfig(predictor="completion")  # 5 sensed cells, the model's reach
    # cg's options but the predictor and the reach: the whole window, where cg caps it at 1 m
    # (the cap would drop the back wall)
    cg_opts = from_table(CgProviderConfig, cg.provider_options, "test", "provider_options")
    assert cg_opts.predicted_reach_m == 1.0
    assert make_cg_provider(**ref.provider_options).reach_m == 0.0
    as_cg = dataclasses.replace(
        cg_opts,
        predictor="completion",
        predictor_options={},
        predicted_reach_m=opts.predicted_reach_m,
    )
    assert as_cg == opts
    same = dataclasses.replace(
        ref, name=cg.name, description=cg.description, provider_options=cg.provider_options
    )
    assert same == cg  # nothing else differs: sampler, reward, RRT* and its look rule
