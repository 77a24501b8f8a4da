"""The context-generative provider: planning-map semantics, the persistent belief, re-prediction
cadence, windows, the ``truth`` reference, errors.

Contexts come from grid ray casts (the sensor's beams, no MuJoCo) on the ``dead_end`` preset.
Most tests use the cheap ``nearest`` predictor or the ``truth`` reference; one runs the committed
diffusion checkpoint through a whole ``ItbrGuidance.update``; two check what ``update`` reports.
~3 s (~7 s on loaded cores).
"""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest

from cgsim.control.reference import ScriptedGuidance, step_reference
from cgsim.errors import ConfigError
from cgsim.mapping.context import ContextMap
from cgsim.mapping.observation import Observation
from cgsim.mapping.raycast import raycast_grid
from cgsim.planning import ItbrGuidance, load_planner_config
from cgsim.planning.cg_belief import FusedBelief, SampleBelief
from cgsim.planning.cg_provider import (
    CgProviderConfig,
    ContextGenerativeProvider,
    ReachField,
    make_cg_provider,
    prediction_windows,
)
from cgsim.planning.maps import PredictingProvider
from cgsim.predict import make_predictor
from cgsim.tables import from_table
from cgsim.types import Beams2D, DroneState, GuidanceOutput
from cgsim.world.presets import load_world

ANGLES = np.linspace(0.0, 2 * np.pi, 360, endpoint=False)


@pytest.fixture(scope="module")
def world():
    return load_world("dead_end")


def _scan(world, context: ContextMap, xy) -> Beams2D:
    o = np.asarray(xy, float)
    r, hit = raycast_grid(world.map, o, ANGLES, 4.0)
    end = o + r[:, None] * np.stack([np.cos(ANGLES), np.sin(ANGLES)], axis=1)
    context.integrate_beams(o, end, hit)
    return Beams2D(o, end, hit)


def _observation(world, xs, t_s=0.0) -> Observation:
    ctx = ContextMap.like(world.map)
    y = world.start_xy[1]
    beams = None
    for x in xs:
        beams = _scan(world, ctx, (x, y))
    return Observation(ctx, beams, t_s=t_s)


def _window_mask(shape, regions) -> np.ndarray:
    mask = np.zeros(shape, bool)
    for region in regions:
        mask[region] = True
    return mask


@pytest.mark.parametrize("belief", ["sample", "fused"])
def test_planning_map_cells(world, belief):
    """Observed cells are the context (rel 1); predicted cells are soft; the rest is cn."""
    provider = make_cg_provider(predictor="nearest", k=2, reliability_max=0.45, belief=belief)
    provider.reset(world)
    obs = _observation(world, np.arange(3.0, 13.6, 0.5))  # inside the U's mouth
    pm = provider.planning_map(obs, world)
    ctx, pred = obs.context, provider.last_prediction
    known = ctx.known
    assert np.array_equal(pred.predicted, _window_mask(ctx.shape, pred.regions) & ~known)
    assert np.array_equal(pm.occupancy[known] >= 0.5, ctx.occupied[known])
    assert np.all(pm.reliability[known] == 1.0)
    outside = ~pred.predicted & ~known
    assert outside.any()
    assert np.all(pm.occupancy[outside] == 0) and np.all(pm.reliability[outside] == 0)
    inside = pred.predicted
    assert np.array_equal(pm.occupancy[inside] >= 0.5, pred.prob[inside] >= 0.5)
    # reliability = reliability_max x the fraction of samples that agree: nearest's two samples
    # are the same map, so every predicted cell has full agreement, never a "certain" obstacle
    np.testing.assert_allclose(pm.reliability[inside], 0.45, atol=1e-6)
    # nearest-fill extends the seen arms into unknown cells: some predicted obstacles exist
    n_pred_obst = int((pm.occupancy[inside] >= 0.5).sum())
    assert n_pred_obst >= 500  # measured 2866 (the back wall copied into the cells behind it)
    belief_map = provider.belief_map()
    assert belief_map.shape == world.map.shape
    assert np.array_equal(belief_map, pm.occupancy >= 0.5)
    kind = SampleBelief if belief == "sample" else FusedBelief
    assert isinstance(provider.belief, kind)


@pytest.mark.parametrize("belief", ["sample", "fused"])
def test_predictions_persist_when_the_window_moves(world, belief):
    """A cell predicted once keeps its predicted value until observed, wherever the window goes;
    the logged layer (``predicted_occupancy``) shows that belief."""
    provider = make_cg_provider(predictor="truth", k=2, belief=belief, repredict_period_s=0.1)
    provider.reset(world)
    y = world.start_xy[1]
    ctx = ContextMap.like(world.map)
    beams = _scan(world, ctx, (3.0, y))
    provider.planning_map(Observation(ctx, beams, t_s=0.0), world)
    first = provider.last_prediction
    first_window = _window_mask(ctx.shape, first.regions)
    far_xy = (3.0, 3.0)  # the south-west corner: the next window lies elsewhere
    beams = _scan(world, ctx, far_xy)
    pm = provider.planning_map(Observation(ctx, beams, t_s=1.0), world)
    second = provider.last_prediction
    assert second.index == 1
    left_behind = first.predicted & ~_window_mask(ctx.shape, second.regions) & ~ctx.known
    truth = world.map.occupied
    assert (left_behind & truth).sum() >= 30  # measured 81 true obstacle cells left behind
    # the truth "predicts" them: they stay obstacles although no window covers them now
    assert np.all(pm.occupancy[left_behind & truth] == 1.0)
    assert np.all(pm.occupancy[left_behind & ~truth] == 0.0)
    np.testing.assert_allclose(pm.reliability[left_behind], 0.45, atol=1e-6)
    assert np.array_equal(second.prob[left_behind], truth[left_behind].astype(np.float32))
    assert np.array_equal(provider.predicted_occupancy(), second.prob)
    assert not first_window[3 * 5, 3 * 5]  # (the far point is outside the first window)
    # observed cells always win: the first window's cells that are seen now read as the context
    seen = first.predicted & ctx.known
    assert seen.any()
    assert np.array_equal(pm.occupancy[seen] >= 0.5, ctx.occupied[seen])


def test_truth_reference_predicts_the_true_map_in_its_windows(world):
    provider = make_cg_provider(predictor="truth")
    provider.reset(world)  # the provider hands the reference the world's true map
    obs = _observation(world, [3.0, 5.0])
    pm = provider.planning_map(obs, world)
    pred = provider.last_prediction
    truth = world.map.occupied
    inside = pred.predicted
    assert np.array_equal(pm.occupancy[inside] >= 0.5, truth[inside])
    assert (pm.occupancy[inside] >= 0.5).sum() >= 100  # the U ahead, unseen yet (measured 204)
    # the truth outside the windows is not used: unknown cells there are free, as for cn
    outside = ~inside & ~obs.context.known
    assert (truth & outside).any() and not (pm.occupancy[outside] > 0).any()
    with pytest.raises(ConfigError, match="no true map"):
        make_predictor("truth").predict(obs.context)


def test_predicted_reach_keeps_only_predictions_near_observed_cells(world):
    """``predicted_reach_m``: predicted obstacles farther than this from every observed cell
    are planned as unknown (free); nearer ones as before."""
    from scipy import ndimage

    obs = _observation(world, [3.0, 5.0])
    maps = {}
    for reach in (0.0, 1.0):
        provider = make_cg_provider(predictor="truth", predicted_reach_m=reach)
        provider.reset(world)
        maps[reach] = provider.planning_map(obs, world).occupancy
        unknown = ~obs.context.known
    dist_m = ndimage.distance_transform_edt(unknown) * world.map.resolution_m
    far, near = unknown & (dist_m > 1.0), unknown & (dist_m <= 1.0)
    assert (maps[0.0][far] > 0).sum() >= 50  # the unseen U, predicted (truth) everywhere
    assert not (maps[1.0][far] > 0).any()
    assert np.array_equal(maps[1.0][near], maps[0.0][near])
    assert np.array_equal(maps[1.0][~unknown], maps[0.0][~unknown])


@pytest.mark.parametrize("reach_m", [0.3, 1.0, 2.5])
def test_reach_field_equals_the_whole_transform_as_the_context_grows(world, reach_m):
    """The windowed, capped reach mask passes the same cells as the test on a whole distance
    transform of the context, scan after scan; a context that lost cells (a new flight) starts
    again from a whole transform."""
    field = ReachField(reach_m)
    ctx = ContextMap.like(world.map)
    y = world.start_xy[1]
    for x in (2.0, 2.4, 3.5, 5.0, 5.1, 7.5, 9.0):
        _scan(world, ctx, (x, y + 0.3 * np.sin(x)))
        expected = ctx.distance_to_observed_m() <= reach_m
        np.testing.assert_array_equal(field.mask(ctx), expected)
    fresh = ContextMap.like(world.map)
    _scan(world, fresh, (4.0, y))
    np.testing.assert_array_equal(field.mask(fresh), fresh.distance_to_observed_m() <= reach_m)
    assert ReachField(0.0).mask(fresh) is True


def test_belief_layers_are_remade_when_the_belief_changes(world):
    """The provider keeps the belief's obstacles and soft reliability between predictions and
    makes them again after each one (or a calibration step): the same planning map as the
    belief's own arrays give."""
    provider = make_cg_provider(predictor="truth", calibrate=True, repredict_period_s=0.3)
    provider.reset(world)
    y = world.start_xy[1]
    ctx = ContextMap.like(world.map)
    for i, x in enumerate((3.0, 3.5, 4.0, 6.0, 6.5)):
        pm = provider.planning_map(Observation(ctx, _scan(world, ctx, (x, y)), t_s=0.2 * i), world)
        belief = provider.belief
        known = ctx.known
        predicted = belief.predicted & ~known & provider._within_reach
        soft = provider.config.reliability_max * belief.agreement()
        expected_occ = (ctx.occupied | (predicted & belief.obstacles())).astype(np.float32)
        expected_rel = np.where(known, 1.0, np.where(predicted, soft, 0.0)).astype(np.float32)
        np.testing.assert_array_equal(pm.occupancy, expected_occ)
        np.testing.assert_array_equal(pm.reliability, expected_rel)
    assert provider.n_predictions >= 2 and belief.version > provider.n_predictions


def test_calibration_counts_predicted_cells_as_the_drone_observes_them(world):
    """``calibrate = true``: cells a prediction covered and a later scan observed are counted
    once, with what the scan found; with the truth predictor every count agrees with its bin."""
    provider = make_cg_provider(predictor="truth", calibrate=True, repredict_period_s=100.0)
    provider.reset(world)
    y = world.start_xy[1]
    ctx = ContextMap.like(world.map)
    provider.planning_map(Observation(ctx, _scan(world, ctx, (3.0, y)), t_s=0.0), world)
    calibration = provider.belief.calibration
    assert calibration.total.sum() == 0  # nothing predicted was observed yet
    predicted_before = provider.belief.predicted & ~ctx.known
    provider.planning_map(Observation(ctx, _scan(world, ctx, (6.0, y)), t_s=0.5), world)
    newly_seen = predicted_before & ctx.known
    assert calibration.total.sum() == newly_seen.sum() > 0
    assert calibration.occupied.sum() == (newly_seen & ctx.occupied).sum()
    assert calibration.occupied[:9].sum() == 0 and calibration.occupied[9] == calibration.total[9]
    provider.planning_map(Observation(ctx, _scan(world, ctx, (6.0, y)), t_s=0.6), world)
    assert calibration.total.sum() == newly_seen.sum()  # the same cells again: not recounted
    assert make_cg_provider(predictor="truth").belief is None  # (built on the first map)


def test_cg_truth_preset_is_cg_with_the_truth_predictor():
    cg, ref = load_planner_config("cg"), load_planner_config("cg_truth")
    assert "reference" in ref.description.lower()
    assert ref.provider == cg.provider
    opts = {
        name: from_table(CgProviderConfig, c.provider_options, "test", "provider_options")
        for name, c in (("cg", cg), ("cg_truth", ref))
    }
    assert opts["cg_truth"].predictor == "truth"
    # cg.toml states the defaults in full, runs the diffusion sampler with 4 steps and counts
    # predicted obstacles only within 1 m of the sensed area; the ceiling counts them everywhere
    assert opts["cg"] == CgProviderConfig(predictor_options={"steps": 4}, predicted_reach_m=1.0)
    assert opts["cg_truth"] == CgProviderConfig(predictor="truth")
    # nothing else differs (sampler, reward, RRT*, ...) but go and look: the ceiling trusts its
    # perfect prediction (look_ratio 0), cg goes to look at the odds of the wall in its way
    assert (ref.rrt.look_ratio, cg.rrt.look_ratio) == (0.0, 1.0)
    assert (ref.rrt.look_odds, cg.rrt.look_odds) == ("even", "reliability")
    as_cg = dataclasses.replace(
        ref,
        name=cg.name,
        description=cg.description,
        provider_options=cg.provider_options,
        rrt=dataclasses.replace(ref.rrt, look_ratio=cg.rrt.look_ratio, look_odds="reliability"),
    )
    assert as_cg == cg


def test_cg_preset_predictor_samples_with_the_presets_step_count():
    options = load_planner_config("cg").provider_options
    provider = make_cg_provider(**options)
    assert provider.predictor.sampler_cfg.steps == options["predictor_options"]["steps"] == 4


def test_repredicts_on_area_or_period_only(world):
    provider = make_cg_provider(
        predictor="nearest", k=1, repredict_area_m2=5.0, repredict_period_s=1.0
    )
    provider.reset(world)
    obs = _observation(world, [3.0])
    provider.planning_map(obs, world)
    assert provider.n_predictions == 1
    for t in (0.1, 0.5, 0.9):  # same context, before the period: reused
        provider.planning_map(Observation(obs.context, obs.last_scan, t_s=t), world)
    assert provider.n_predictions == 1
    provider.planning_map(Observation(obs.context, obs.last_scan, t_s=1.0), world)
    assert provider.n_predictions == 2
    area0 = obs.context.explored_area_m2
    _scan(world, obs.context, (6.0, world.start_xy[1]))  # a scan 3 m on adds >> 5 m^2
    assert obs.context.explored_area_m2 - area0 > 5.0
    provider.planning_map(Observation(obs.context, obs.last_scan, t_s=1.1), world)
    assert provider.n_predictions == 3
    provider.reset(world)
    assert provider.n_predictions == 0 and provider.last_prediction is None
    assert provider.belief_map() is None


def test_observed_cells_follow_the_current_context_between_predictions(world):
    provider = make_cg_provider(
        predictor="nearest", k=1, repredict_area_m2=1e9, repredict_period_s=100.0
    )
    provider.reset(world)
    obs = _observation(world, [3.0, 3.5])
    provider.planning_map(obs, world)
    pred = provider.last_prediction
    # a cell the prediction called free becomes observed occupied: it shows without re-predicting
    free_pred = np.argwhere(pred.predicted & ~obs.context.known & (pred.prob < 0.5))
    iy, ix = free_pred[len(free_pred) // 2]
    obs.context.state[iy, ix] = 1
    pm = provider.planning_map(Observation(obs.context, obs.last_scan, t_s=0.5), world)
    assert provider.n_predictions == 1 and provider.last_prediction is pred
    assert pm.occupancy[iy, ix] == 1.0 and pm.reliability[iy, ix] == 1.0


def test_windows_towards_goal_inside_the_map(world):
    ctx = ContextMap.like(world.map)  # 120 x 120 cells, 0.2 m
    goal = np.asarray(world.goal_xy)
    cfg = CgProviderConfig(predictor="nearest", n_windows=2, behind_fraction=0.25)
    (r1, c1), (r2, c2) = prediction_windows(ctx, np.array([8.0, 12.0]), goal, cfg)
    # drone at cell x 40: first window starts 16 cells behind it, second 48 cells further on
    assert (c1.start, c1.stop) == (24, 88) and (r1.start, r1.stop) == (28, 92)
    assert (c2.start, c2.stop) == (56, 120) and (r2.start, r2.stop) == (28, 92)  # clipped to map
    # a drone at the map corner: windows stay inside the map
    (r, c), *_ = prediction_windows(ctx, np.array([0.3, 0.3]), np.array([0.1, 0.1]), cfg)
    assert (r.start, c.start) == (0, 0) and (r.stop, c.stop) == (64, 64)
    # a goal closer than the offset: the window centre stops at the goal
    near = prediction_windows(ctx, np.array([10.0, 12.0]), np.array([10.4, 12.0]), cfg)
    assert near[0][1].start == round(52 - 32)


def test_window_side_is_metres_whatever_the_map_resolution():
    """One diffusion tile of ground (12.8 m): 64 cells of a 0.2 m map, 128 of a 0.1 m one."""
    cfg = CgProviderConfig(predictor="nearest")
    for res, side in [(0.2, 64), (0.1, 128), (0.05, 256)]:
        ctx = ContextMap((400, 400), res)
        ((rows, cols),) = prediction_windows(ctx, np.array([5.0, 5.0]), np.array([15.0, 5.0]), cfg)
        assert rows.stop - rows.start == side and cols.stop - cols.start == side


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"k": 0}, "cg planner: field 'provider_options.k' = 0: must be >= 1"),
        ({"k": "4"}, "field 'provider_options.k' = '4': must be an integer"),
        ({"n_windows": 3}, "field 'provider_options.n_windows' = 3: must be one of [1, 2]"),
        ({"confidence_threshold": 0.0}, "field 'provider_options.confidence_threshold' = 0.0"),
        ({"predictor": "crystal_ball"}, "field 'provider_options.predictor' = 'crystal_ball'"),
        ({"horizon": 3}, "unknown field(s) in [provider_options] ['horizon']"),
        ({"window_m": 0.5}, "field 'provider_options.window_m' = 0.5: must be >= 1"),
        ({"predicted_reach_m": -1.0}, "field 'provider_options.predicted_reach_m' = -1.0"),
        ({"calibration_prior_cells": 0}, "field 'provider_options.calibration_prior_cells' = 0"),
        ({"calibrate": "yes"}, "field 'provider_options.calibrate' = 'yes'"),
        ({"predictor_options": 7}, "field 'provider_options.predictor_options' = 7"),
        ({"belief": "mean"}, "field 'provider_options.belief' = 'mean': must be one of"),
        ({"fusion_weight": 0.0}, "field 'provider_options.fusion_weight' = 0.0: must be > 0"),
        ({"predictor": "nearest", "predictor_options": {"bogus": 1}}, "predictor_options"),
        ({"seed": -1}, "field 'provider_options.seed' = -1: must be >= 0"),  # the deep fuzz
    ],
)
def test_config_errors_name_the_field(options, message):
    with pytest.raises(ConfigError, match=re.escape(message)):
        make_cg_provider(**options)


def test_cg_preset_plans_with_the_diffusion_predictor(world):
    """The shipped preset: one real replan on a predicted map (diffusion checkpoint, K = 4)."""
    cfg = load_planner_config("cg")
    guidance = ItbrGuidance(cfg)
    assert isinstance(guidance.provider, ContextGenerativeProvider)
    guidance.reset(world, np.random.default_rng(0))
    obs = _observation(world, np.arange(3.0, 12.1, 0.5))
    pos = np.array([12.0, world.start_xy[1], world.altitude_m])
    state = DroneState(pos, np.array([1.0, 0, 0, 0]), np.zeros(3), np.zeros(3))
    guidance.update(0.0, state, obs)
    pred = guidance.provider.last_prediction
    assert guidance.provider.n_predictions == 1
    (region,) = pred.regions  # one window, as configured
    assert np.array_equal(
        pred.predicted, _window_mask(obs.context.shape, [region]) & ~obs.context.known
    )
    assert pred.compute_s > 0.0  # how long it takes is `cgsim bench cg`, not a test
    plan = guidance.last_plan
    assert plan is not None and np.isfinite(plan.executed_w).all()
    unknown = pred.predicted & ~obs.context.known
    assert 0.0 <= pred.prob[unknown].min() and pred.prob[unknown].max() <= 1.0


def test_guidance_output_reports_each_prediction_once(world):
    """``ItbrGuidance.update`` returns its plan, a new prediction once, and the belief map."""
    provider = make_cg_provider(predictor="nearest", k=2)
    assert isinstance(provider, PredictingProvider)
    guidance = ItbrGuidance(load_planner_config("cg"), provider=provider)
    guidance.reset(world, np.random.default_rng(0))
    obs = _observation(world, np.arange(3.0, 8.1, 0.5))
    pos = np.array([8.0, world.start_xy[1], world.altitude_m])
    state = DroneState(pos, np.array([1.0, 0, 0, 0]), np.zeros(3), np.zeros(3))
    first = guidance.update(0.0, state, obs)
    assert first.plan is guidance.last_plan is not None
    assert first.predicted_occupancy is provider.last_prediction.prob
    np.testing.assert_array_equal(first.belief_map, provider.belief_map())
    again = guidance.update(0.0, state, obs)  # nothing new seen, no time passed: no prediction
    assert provider.n_predictions == 1 and again.predicted_occupancy is None
    assert again.plan is guidance.last_plan and again.belief_map is not None


def test_guidance_without_prediction_reports_only_its_plan(world):
    guidance = ItbrGuidance(load_planner_config("cn"))
    assert not isinstance(guidance.provider, PredictingProvider)
    guidance.reset(world, np.random.default_rng(0))
    obs = _observation(world, [3.0])
    pos = np.array([*obs.last_scan.origin_xy, world.altitude_m])
    state = DroneState(pos, np.array([1.0, 0, 0, 0]), np.zeros(3), np.zeros(3))
    out = guidance.update(0.0, state, obs)
    assert out.plan is guidance.last_plan is not None
    assert out.predicted_occupancy is None and out.belief_map is None
    scripted = ScriptedGuidance(step_reference(world.start_w, np.zeros(3)))
    assert scripted.update(0.0, state, obs) == GuidanceOutput()
