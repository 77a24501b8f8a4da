"""ITBR guidance: the bounded-rational planner behind the episode's ``Guidance`` contract.

Each replan (``update``):
1. the provider builds the planning map of this default policy from the observation;
2. RRT* (+ fallback link) and a B-spline give the mean path, timed within the speed limits;
3. Q_t is a Gaussian over velocity sequences around it (sigma growing along the horizon);
4. L sampled sequences are rolled out and scored (``reward.trajectory_returns``);
5. the weighted mean (w = softmax(beta J), beta fixed or matched to an ESS band) is executed;
   python-fcl checks it (and the mean) against 3D boxes of the certain obstacles and falls back
   to the mean, or to a hover, if it hits.
``update`` returns a ``GuidanceOutput``: the plan, a new prediction of a predicting provider
(``cg``) and its belief map. ``setpoint`` evaluates the executed plan's cubic spline; the altitude
stays at the world's.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np

from cgsim.mapping.context import ContextMap
from cgsim.mapping.observation import Observation
from cgsim.planning.bspline import smooth_path, time_parametrise
from cgsim.planning.collision import BoxWorld, surely_clear, sweep_points
from cgsim.planning.config import ItbrConfig
from cgsim.planning.field_cache import FieldCache, with_start_carved
from cgsim.planning.maps import PlanningMap, PlanningMapProvider, PredictingProvider
from cgsim.planning.providers import make_provider
from cgsim.planning.reward import EvaluationMap, trajectory_returns
from cgsim.planning.rrt import (
    GridPlanner,
    MeanPath,
    cells_within,
    first_blocked,
    path_length_m,
)
from cgsim.planning.sampler import (
    DefaultPolicy,
    effective_sample_size,
    ess_weights,
    importance_weights,
    limit_accel,
    rollout,
    sigma_schedule,
)
from cgsim.planning.trajectory import PlanTrajectory
from cgsim.planning.watchdog import Firing, ProgressWatchdog
from cgsim.types import Beams2D, DroneState, GridFrame, GuidanceOutput, Setpoint
from cgsim.world.spec import World

_LOG_SPACING_M = 0.2
_TRAIL_KEEP = 600
"""Positions the watchdog's back-out may walk back along (60 s at 10 Hz: far more than
``watchdog.back_out_m`` of flying); older ones are dropped so a long flight stays flat in memory."""
# A drone already nearer a certain obstacle than its radius may fly a plan that keeps 90 % of the
# clearance it has (the slack absorbs the brake's drift); nearer than 1 cm it holds.
_ESCAPE_CLEARANCE_FRACTION = 0.9
_ESCAPE_MIN_RADIUS_M = 0.01
_MAX_WALL_P = 0.99
"""``look_odds = "reliability"``: P(right) of a predicted wall is capped below 1 (finite odds)."""
_WALL_STRETCH_M = 1.0
"""``look_odds = "reliability"``: how far along the blocked path the wall in its way is read
(through a wall and the inflation on both sides)."""


@dataclass
class ItbrPlan:
    """One replan, for logs and plots (all positions world frame, metres, at flight altitude)."""

    t_s: float
    mean_path_w: np.ndarray  # (M, 3) smoothed mean path to the goal, ~0.2 m spacing
    rrt_path_w: np.ndarray  # (P, 3) RRT* vertices (with the fallback link, if any)
    mean_traj_w: np.ndarray  # (H, 3) the mean path timed over the horizon
    samples_w: np.ndarray  # (L, H, 3) sampled trajectories
    returns: np.ndarray  # (L,) J
    weights: np.ndarray  # (L,) normalised importance weights
    executed_w: np.ndarray  # (H, 3) the executed (weighted-mean) trajectory
    rrt_found: bool
    rrt_method: str
    """'direct', 'reused', 'rrt*', 'grid' (RRT* missed, the grid search found it; with
    ``rrt.grid_check`` also: RRT*'s path was longer),
    'predicted_free' (no path on the belief map; found with predicted obstacles free),
    'look' (through predicted obstacles: cheaper to go and see them than to detour round them,
    ``rrt.look_ratio``), 'shorter' (found with predicted obstacles free, crosses none, and is
    shorter than the reused belief path),
    'fallback' (goal not connected: the straight link) or 'rest'."""
    recovery: str = ""
    """The watchdog recovery in force ('fresh', 'relax', 'back_out'), '' normally."""
    safety: str = ""
    """'' if the executed plan passed the fcl check, else what replaced it: 'mean' or 'hold'
    (a braking stop); 'escape' or 'escape_mean' when the drone, stalled, was already nearer a
    certain obstacle than its radius and that plan never comes nearer (holding would not end)."""
    mean_collides: bool = False
    ess: float = 0.0
    """Effective sample size 1 / sum w^2."""
    beta: float = 0.0
    """The inverse temperature the weights used (``sampler.beta``, or the ESS-matched one)."""
    timings: dict[str, float] = field(default_factory=dict)
    """Seconds per stage: map, rrt, bspline, sample (sample + score + weight), fcl, total."""


@dataclass
class ItbrStats:
    n_replans: int = 0
    total_time_s: float = 0.0
    max_update_s: float = 0.0
    stage_time_s: dict[str, float] = field(default_factory=dict)
    n_rrt_fallbacks: int = 0
    n_safety_fallbacks: int = 0
    n_watchdog: int = 0


class ItbrGuidance:
    """Information-theoretic bounded-rational guidance around a default policy's mean path."""

    def __init__(self, config: ItbrConfig, provider: PlanningMapProvider | None = None):
        self.config = config
        self.provider = provider or make_provider(
            config.provider, config.provider_options, where=config.source or config.name
        )
        self.replan_period_s = config.replan_period_s
        self.last_plan: ItbrPlan | None = None
        self._predicting = self.provider if isinstance(self.provider, PredictingProvider) else None
        self._reported_prediction: np.ndarray | None = None
        self.stats = ItbrStats()
        self._world: World | None = None
        self._rng = np.random.default_rng(0)
        self._traj: PlanTrajectory | None = None
        self._prev_mean: MeanPath | None = None
        self._prev_belief: MeanPath | None = None
        """With ``rrt.look_ratio``: the latest path on the belief map (flown or not)."""
        self._prev_free: MeanPath | None = None
        """The latest path planned with predicted obstacles free (going to look, or the
        fallback when the belief map has no path)."""
        self._boxes: BoxWorld | None = None
        self._fields = FieldCache(obstacle_cap_m=config.obstacle_distance_horizon_m)
        self._free_fields = FieldCache(obstacle_cap_m=config.obstacle_distance_horizon_m)
        """The fields of the belief map with its predicted obstacles free (a second search)."""
        self.last_beta = config.sampler.beta
        """The inverse temperature of the latest ``sample_and_weight``."""
        wd = config.watchdog
        self._watchdog = ProgressWatchdog(wd.stall_s, wd.stall_radius_m, wd.reset_distance_m)
        self._recovery: _Recovery | None = None
        self._trail: list[np.ndarray] = []
        """Drone positions at every update (for backing out along the flown path)."""
        self._warnings: list[str] = []
        relaxed = config.safety.drone_radius_m + wd.relaxed_clearance_m
        self._relaxed_reward = dataclasses.replace(config.reward, safe_distance_m=relaxed)
        self._relaxed_bspline = dataclasses.replace(config.bspline, clearance_m=relaxed)

    # --- Guidance ---------------------------------------------------------------------------
    def reset(self, world: World, rng: np.random.Generator) -> None:
        self._world = world
        self._rng = rng
        self.provider.reset(world)
        self._traj = PlanTrajectory.hold(0.0, world.start_w)
        self._prev_mean = self._prev_belief = self._prev_free = None
        self._fields.clear()
        self._free_fields.clear()
        m = world.map
        frame = m.frame
        self._boxes = BoxWorld(frame, world.obstacle_height_m, self.config.safety.fcl_window_m)
        self.last_plan = None
        self._reported_prediction = None
        self.stats = ItbrStats()
        self._watchdog.reset()
        self._recovery = None
        self._trail = []
        self._warnings = []

    def setpoint(self, t_s: float) -> Setpoint:
        if self._traj is None:
            raise RuntimeError("ItbrGuidance.setpoint called before reset")
        return self._traj.setpoint(t_s)

    def update(
        self, t_s: float, state: DroneState, observation: Observation | None
    ) -> GuidanceOutput:
        if self._world is None or self._traj is None:
            raise RuntimeError("ItbrGuidance.update called before reset")
        t_begin = time.perf_counter()
        world, cfg = self._world, self.config
        if observation is None:
            empty = ContextMap.like(world.map)
            observation = Observation(empty, Beams2D.empty(state.pos_w[:2]))
        start_xy, start_vel_xy = self._start(t_s, state)
        goal_xy = np.asarray(world.goal_xy, dtype=float)
        at_goal = bool(np.linalg.norm(start_xy - goal_xy) < cfg.safety.rest_radius_m)
        self._watch(t_s, state, at_goal)
        if at_goal:
            self._traj = PlanTrajectory.hold(t_s, world.goal_w)
            self._record(self._rest_plan(t_s, world), time.perf_counter() - t_begin)
            return self._output()
        recovery = self._recovery_now(t_s, state)
        if recovery is not None and recovery.target_xy is not None:
            goal_xy = recovery.target_xy  # backing out
        relaxed = recovery is not None and recovery.kind == "relax"
        timings: dict[str, float] = {}
        tick = time.perf_counter()
        pm = self.provider.planning_map(observation, world)
        evaluation = EvaluationMap.from_planning_map(pm, cfg.rrt.occupied_threshold, self._fields)
        timings["map"] = time.perf_counter() - tick

        tick = time.perf_counter()
        mean = self._mean_path(pm, evaluation, start_xy, goal_xy, recovery)
        timings["rrt"] = time.perf_counter() - tick

        tick = time.perf_counter()
        smooth = smooth_path(
            mean.path_xy,
            mean.reachable,
            evaluation.distance_m,
            evaluation.frame,
            self._relaxed_bspline if relaxed else cfg.bspline,
        )
        s_dense = np.concatenate(
            [[0.0], np.cumsum(np.linalg.norm(np.diff(smooth.curve_xy, axis=0), axis=1))]
        )
        s_link = s_dense[np.argmax(smooth.linked)] if smooth.linked.any() else np.inf
        mean_xy, mean_s = time_parametrise(
            smooth.curve_xy,
            cfg.sampler.dt_s,
            cfg.sampler.horizon_steps,
            cfg.limits.speed_max_m_s,
            cfg.limits.accel_max_m_s2,
            float(np.linalg.norm(start_vel_xy)),
        )
        linked = mean_s >= s_link
        timings["bspline"] = time.perf_counter() - tick

        tick = time.perf_counter()
        positions, actions, returns, weights, exec_xy = self.sample_and_weight(
            start_xy, start_vel_xy, goal_xy, mean_xy, linked, evaluation, relaxed
        )
        timings["sample"] = time.perf_counter() - tick

        tick = time.perf_counter()
        z = world.altitude_m
        exec_w, mean_w = _lift(exec_xy, z), _lift(mean_xy, z)
        start_w = _lift(start_xy[None, :], z)[0]
        safety, mean_collides = self._safety_check(pm, evaluation, start_w, exec_w, mean_w)
        timings["fcl"] = time.perf_counter() - tick

        start_vel_w = np.array([*start_vel_xy, 0.0])
        if safety == "hold":
            self._traj = PlanTrajectory.brake(
                t_s, start_w, start_vel_w, cfg.limits.brake_decel_m_s2, cfg.sampler.dt_s
            )
        else:
            chosen = mean_w if safety in ("mean", "escape_mean") else exec_w
            self._traj = PlanTrajectory(
                t_s, cfg.sampler.dt_s, np.vstack([start_w, chosen]), start_vel_w
            )
        plan = ItbrPlan(
            t_s=t_s,
            mean_path_w=_lift(_thin(smooth.curve_xy, _LOG_SPACING_M), z),
            rrt_path_w=_lift(mean.path_xy, z),
            mean_traj_w=mean_w,
            samples_w=np.concatenate([positions, np.full(positions.shape[:2] + (1,), z)], axis=2),
            returns=returns,
            weights=weights,
            executed_w=exec_w,
            rrt_found=mean.found,
            rrt_method=mean.method,
            safety=safety,
            mean_collides=mean_collides,
            ess=effective_sample_size(weights),
            beta=self.last_beta,
            timings=timings,
            recovery="" if recovery is None else recovery.kind,
        )
        self._record(plan, time.perf_counter() - t_begin)
        return self._output()

    def _output(self) -> GuidanceOutput:
        """The last plan, and a predicting provider's new prediction (if any) and belief."""
        plan = self.last_plan
        ess = None if plan is None or plan.rrt_method == "rest" else plan.ess
        warnings, self._warnings = tuple(self._warnings), []
        if self._predicting is None:
            return GuidanceOutput(plan=plan, ess=ess, warnings=warnings)
        prob = self._predicting.predicted_occupancy()
        new = prob is not None and prob is not self._reported_prediction
        self._reported_prediction = prob
        return GuidanceOutput(
            plan=plan,
            ess=ess,
            predicted_occupancy=prob if new else None,
            belief_map=self._predicting.belief_map(),
            warnings=warnings,
        )

    # --- the ITBR core (also benchmarked on its own) ----------------------------------------
    def sample_and_weight(
        self,
        start_xy: np.ndarray,
        start_vel_xy: np.ndarray,
        goal_xy: np.ndarray,
        mean_xy: np.ndarray,
        linked: np.ndarray,
        evaluation: EvaluationMap,
        relaxed: bool = False,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Sample L sequences from Q_t, score them, weight them; returns
        (positions (L, H, 2), actions (L, H, 2), J (L,), weights (L,), executed (H, 2)).
        ``relaxed``: the watchdog's relaxed clearance target in the reward."""
        cfg = self.config
        sc, lim = cfg.sampler, cfg.limits
        dist_goal = float(np.linalg.norm(start_xy - goal_xy))
        slow = cfg.sigma.goal_slow_radius_m
        scale = 1.0 if slow <= 0 else min(1.0, dist_goal / slow)
        sigma = sigma_schedule(cfg.sigma, sc.horizon_steps, scale)
        policy = DefaultPolicy.from_mean_positions(
            start_xy, mean_xy, sigma, sc.dt_s, cfg.sigma.correlation
        )
        actions = policy.sample_actions(
            sc.num_samples, self._rng, lim.speed_max_m_s, sc.include_mean
        )
        if sc.limit_accel:
            actions = limit_accel(actions, start_vel_xy, lim.accel_max_m_s2, sc.dt_s)
        positions = rollout(start_xy, actions, sc.dt_s)
        returns = trajectory_returns(
            positions,
            actions,
            mean_xy,
            start_xy,
            start_vel_xy,
            goal_xy,
            linked,
            evaluation,
            self._relaxed_reward if relaxed else cfg.reward,
            cfg.safety.drone_radius_m,
            lim.speed_max_m_s,
            sc.dt_s,
        )
        if sc.beta_mode == "ess":
            weights, self.last_beta = ess_weights(returns, sc.beta, sc.ess_target)
        else:
            weights, self.last_beta = importance_weights(returns, sc.beta), sc.beta
        exec_actions = np.einsum("l,lhd->hd", weights, actions)
        return positions, actions, returns, weights, rollout(start_xy, exec_actions, sc.dt_s)

    # --- helpers ------------------------------------------------------------------------------
    def _start(self, t_s: float, state: DroneState) -> tuple[np.ndarray, np.ndarray]:
        """Plan from the current reference (continuity) unless the drone has drifted from it."""
        assert self._traj is not None
        ref = self._traj.setpoint(t_s)
        pos = np.asarray(state.pos_w, float)
        if np.linalg.norm(ref.pos_w[:2] - pos[:2]) <= self.config.safety.resync_distance_m:
            return ref.pos_w[:2].copy(), ref.vel_w[:2].copy()
        return pos[:2].copy(), np.asarray(state.vel_w, float)[:2].copy()

    def _mean_path(
        self,
        pm: PlanningMap,
        evaluation: EvaluationMap,
        start_xy: np.ndarray,
        goal_xy: np.ndarray,
        recovery: _Recovery | None = None,
    ) -> MeanPath:
        """RRT* (or the direct line, the reused path, the grid search) on the belief map; when
        the goal is not connected there and the map holds predicted (uncertain) obstacles, the
        same search with them free (the paper's fallback: they earn the minimal reward in J)."""
        cfg = self.config
        relaxed = recovery is not None and recovery.kind == "relax"
        margin = cfg.watchdog.relaxed_margin_m if relaxed else cfg.rrt.inflation_margin_m
        inflation = cfg.safety.drone_radius_m + margin
        occupied = pm.occupied(cfg.rrt.occupied_threshold)
        frame = evaluation.frame
        iterations = cfg.rrt.iterations
        if recovery is not None and recovery.kind == "fresh":
            iterations = int(round(iterations * cfg.watchdog.fresh_iterations_factor))
        seed = int(self._rng.integers(1, 2**31 - 1))  # drawn every replan: reproducible
        if relaxed:
            grid = GridPlanner(occupied, frame, inflation, start_xy, goal_xy)
        else:
            base = self._fields.inflated(occupied, evaluation.distance_m, frame, inflation, goal_xy)
            grid = GridPlanner(
                occupied,
                frame,
                inflation,
                start_xy,
                goal_xy,
                inflated=with_start_carved(base, frame, inflation, start_xy),
            )
        reuse = cfg.rrt.reuse_valid_path and recovery is None
        looking = cfg.rrt.look_ratio > 0 and recovery is None
        # when looking, the flown path may cross predicted walls: warm-start each search from
        # its own latest path, not from the one flown
        previous = (self._prev_belief if looking else self._prev_mean) if reuse else None
        mean = self._solve(grid, previous, iterations, seed)
        self._prev_belief = mean
        certain = pm.certain(occupied)  # predicted (uncertain) obstacles free
        if looking and mean.found and mean.method != "direct":
            free_grid = (
                grid
                if np.array_equal(certain, occupied)
                else self._free_grid(certain, frame, inflation, start_xy, goal_xy)
            )
            look = self._solve(free_grid, self._prev_free if reuse else None, iterations, seed)
            self._prev_free = look
            predicted = occupied & ~certain
            mean = self._go_and_look(mean, look, grid, predicted, pm.reliability, inflation)
        if mean.method == "fallback":
            if (certain != occupied).any():
                free_grid = self._free_grid(certain, frame, inflation, start_xy, goal_xy)
                # warm-started like every other search: a path drawn afresh at each replan
                # wanders from one to the next, and the drone flies the wandering
                previous_free = self._prev_free if reuse else None
                alternative = self._solve(free_grid, previous_free, iterations, seed)
                self._prev_free = alternative
                if alternative.found:
                    mean = dataclasses.replace(alternative, method="predicted_free")
        self._prev_mean = mean
        return mean

    def _free_grid(
        self,
        certain: np.ndarray,
        frame: GridFrame,
        inflation_m: float,
        start_xy: np.ndarray,
        goal_xy: np.ndarray,
    ) -> GridPlanner:
        """The search grid of the certain obstacles only (predicted ones free), its fields kept
        by their own cache: the same grid as ``GridPlanner(certain, ...)`` builds itself."""
        inflated = self._free_fields.certain_inflated(
            certain, frame, inflation_m, (np.asarray(start_xy, float), np.asarray(goal_xy, float))
        )
        return GridPlanner(certain, frame, inflation_m, start_xy, goal_xy, inflated=inflated)

    def _go_and_look(
        self,
        belief: MeanPath,
        look: MeanPath,
        belief_grid: GridPlanner,
        predicted: np.ndarray,
        reliability: np.ndarray,
        inflation_m: float,
    ) -> MeanPath:
        """``look`` (planned with predicted obstacles free) instead of ``belief`` when it is
        shorter and either crosses no predicted obstacle or saves more than ``look_ratio`` x the
        odds of the wall in its way x the round trip to the first predicted obstacle it meets
        (see ``RrtConfig.look_ratio``, ``look_odds``). ``predicted``: the predicted obstacle
        cells; ``reliability``: the planning map's; ``inflation_m``: the grids' inflation."""
        if not look.found:
            return belief
        saved = path_length_m(belief.path_xy) - path_length_m(look.path_xy)
        if saved <= 0:
            return belief
        blocked = first_blocked(look.path_xy, belief_grid, _WALL_STRETCH_M)
        if blocked is None:
            return dataclasses.replace(look, method="shorter")
        to_blocked, stretch = blocked
        ratio = self.config.rrt.look_ratio
        if self.config.rrt.look_odds == "reliability":
            # the predicted cells that block the path there: within the inflation of its blocked
            # stretch (the first blocked point alone touches only the wall's fringe, where fewer
            # samples agree)
            radius = inflation_m + belief_grid.frame.resolution_m
            wall = cells_within(belief_grid.frame, stretch, radius) & predicted
            if wall.any():
                p_right = min(2.0 * float(reliability[wall].mean()), _MAX_WALL_P)
                ratio *= p_right / (1.0 - p_right)
        if saved > ratio * 2.0 * to_blocked:
            return dataclasses.replace(look, method="look")
        return belief

    def _solve(
        self, grid: GridPlanner, previous: MeanPath | None, iterations: int, seed: int
    ) -> MeanPath:
        rrt = self.config.rrt
        return grid.plan(
            rrt.time_budget_s,
            rrt.range_m,
            rrt.goal_bias,
            previous,
            iterations=iterations,
            seed=seed,
            k_nearest=rrt.k_nearest,
            grid_search=rrt.grid_search,
            grid_check=rrt.grid_check,
        )

    # --- the progress watchdog ------------------------------------------------------------------
    def _watch(self, t_s: float, state: DroneState, at_goal: bool) -> None:
        """Feed the watchdog the drone's position; on a firing, start its recovery and say so."""
        pos = np.asarray(state.pos_w, float)[:2].copy()
        self._trail.append(pos)
        if len(self._trail) > _TRAIL_KEEP:
            del self._trail[: len(self._trail) - _TRAIL_KEEP]
        if not self.config.watchdog.enabled:
            return
        firing = self._watchdog.update(t_s, pos, at_goal)
        if firing is None:
            return
        self._recovery = self._start_recovery(firing, pos)
        self.stats.n_watchdog += 1
        goal = np.asarray(self._world.goal_xy if self._world else pos, float)
        self._warnings.append(
            f"watchdog: no progress for {firing.stalled_s:.1f} s at ({pos[0]:.2f}, {pos[1]:.2f}), "
            f"{np.linalg.norm(pos - goal):.2f} m from the goal (stall {firing.level}); "
            f"{self._recovery.describe()}"
        )

    def _start_recovery(self, firing: Firing, pos_xy: np.ndarray) -> _Recovery:
        wd, radius = self.config.watchdog, self.config.safety.drone_radius_m
        self._prev_mean = None  # every recovery searches afresh
        if firing.recovery == "fresh":
            n = int(round(self.config.rrt.iterations * wd.fresh_iterations_factor))
            return _Recovery(
                "fresh",
                firing.t_s,
                firing.t_s,
                f"planning afresh ({n} RRT* "
                "iterations, previous path dropped, grid search behind it)",
            )
        until = firing.t_s + wd.recovery_s
        if firing.recovery == "relax":
            inflation = radius + wd.relaxed_margin_m
            return _Recovery(
                "relax",
                firing.t_s,
                until,
                f"relaxing clearance for "
                f"{wd.recovery_s:g} s (inflation {inflation:.2f} m, "
                f"clearance targets {radius + wd.relaxed_clearance_m:.2f} m)",
            )
        target = _back_along(self._trail, wd.back_out_m)
        if np.linalg.norm(target - pos_xy) <= wd.stall_radius_m:
            return _Recovery(
                "relax",
                firing.t_s,
                until,
                "nothing flown to back out along; "
                + self._start_recovery(dataclasses.replace(firing, recovery="relax"), pos_xy).what,
            )
        return _Recovery(
            "back_out",
            firing.t_s,
            until,
            f"backing out {wd.back_out_m:g} m along "
            f"the flown path to ({target[0]:.2f}, {target[1]:.2f})",
            target,
        )

    def _recovery_now(self, t_s: float, state: DroneState) -> _Recovery | None:
        """The recovery in force at ``t_s`` (a 'fresh' one lasts one replan; a back-out ends
        when its target is reached)."""
        rec = self._recovery
        if rec is None:
            return None
        done = t_s > rec.until_s
        if rec.kind == "back_out" and rec.target_xy is not None:
            done |= bool(np.linalg.norm(np.asarray(state.pos_w)[:2] - rec.target_xy) < 0.2)
        if done:
            self._recovery = None
            if rec.kind != "fresh":
                self._prev_mean = None  # resume with a fresh search
            return None
        return rec

    def _safety_check(
        self,
        pm: PlanningMap,
        evaluation: EvaluationMap,
        start_w: np.ndarray,
        exec_w: np.ndarray,
        mean_w: np.ndarray,
    ) -> tuple[str, bool]:
        """'' if the executed plan is free of certain obstacles, else 'mean' or 'hold'.

        Sweeps that the distance field proves clear skip fcl (and the box update) altogether.
        When the drone is already nearer a certain obstacle than its radius, every sweep from
        where it is collides and a hold would last for good (it brakes to a stop right there).
        Once the watchdog has seen it stalled, the plans are checked at the clearance it has:
        'escape' (or 'escape_mean') flies one that never comes nearer.
        """
        cfg = self.config
        if not cfg.safety.fcl_check or self._boxes is None:
            return "", False
        radius = cfg.safety.drone_radius_m
        exec_pts = sweep_points(np.vstack([start_w, exec_w]), radius)
        mean_pts = sweep_points(np.vstack([start_w, mean_w]), radius)
        field, frame = evaluation.distance_m, evaluation.frame
        exec_clear = surely_clear(exec_pts[:, :2], radius, field, frame)
        mean_clear = surely_clear(mean_pts[:, :2], radius, field, frame)
        if exec_clear and mean_clear:
            return "", False
        certain = pm.certain(pm.occupied(cfg.rrt.occupied_threshold))
        self._boxes.update(certain, start_w[:2])
        mean_collides = not mean_clear and self._boxes.chain_collides(mean_pts, radius)
        if exec_clear or not self._boxes.chain_collides(exec_pts, radius):
            return "", mean_collides
        if not mean_collides:
            return "mean", mean_collides
        if self._watchdog.stalled:
            near_m = self._boxes.clearance_m(start_w)
            if near_m < radius:
                return self._escape(start_w, exec_w, mean_w, near_m), mean_collides
        return "hold", mean_collides

    def _escape(
        self, start_w: np.ndarray, exec_w: np.ndarray, mean_w: np.ndarray, near_m: float
    ) -> str:
        """'escape' / 'escape_mean' if that plan keeps the clearance ``near_m`` the drone has
        now (with a little slack for the brake's drift), else 'hold'."""
        assert self._boxes is not None
        radius = max(_ESCAPE_CLEARANCE_FRACTION * near_m, _ESCAPE_MIN_RADIUS_M)
        for label, plan_w in (("escape", exec_w), ("escape_mean", mean_w)):
            if not self._boxes.path_collides(np.vstack([start_w, plan_w]), radius):
                return label
        return "hold"

    def _rest_plan(self, t_s: float, world: World) -> ItbrPlan:
        g = world.goal_w
        h, n = self.config.sampler.horizon_steps, self.config.sampler.num_samples
        return ItbrPlan(
            t_s=t_s,
            mean_path_w=g[None, :],
            rrt_path_w=g[None, :],
            mean_traj_w=np.repeat(g[None, :], h, axis=0),
            samples_w=np.broadcast_to(g, (n, h, 3)).copy(),
            returns=np.zeros(n),
            weights=np.full(n, 1.0 / n),
            executed_w=np.repeat(g[None, :], h, axis=0),
            rrt_found=True,
            rrt_method="rest",
        )

    def _record(self, plan: ItbrPlan, total_s: float) -> None:
        plan.timings["total"] = total_s
        self.last_plan = plan
        st = self.stats
        st.n_replans += 1
        st.total_time_s += total_s
        st.max_update_s = max(st.max_update_s, total_s)
        for k, v in plan.timings.items():
            if k != "total":
                st.stage_time_s[k] = st.stage_time_s.get(k, 0.0) + v
        st.n_rrt_fallbacks += int(plan.rrt_method in ("fallback", "predicted_free"))
        st.n_safety_fallbacks += int(bool(plan.safety))


@dataclass(frozen=True)
class _Recovery:
    """A watchdog recovery in force."""

    kind: str  # 'fresh', 'relax' or 'back_out'
    since_s: float
    until_s: float
    what: str
    target_xy: np.ndarray | None = None
    """The back-out target."""

    def describe(self) -> str:
        return self.what


def _back_along(trail: list[np.ndarray], distance_m: float) -> np.ndarray:
    """The point ``distance_m`` back along the drone's trail (its start if the trail is shorter)."""
    travelled = 0.0
    for i in range(len(trail) - 1, 0, -1):
        travelled += float(np.linalg.norm(trail[i] - trail[i - 1]))
        if travelled >= distance_m:
            return trail[i - 1].copy()
    return trail[0].copy()


def _lift(xy: np.ndarray, z: float) -> np.ndarray:
    """(N, 2) -> (N, 3) at altitude ``z``."""
    xy = np.asarray(xy, dtype=float)
    return np.concatenate([xy, np.full((len(xy), 1), z)], axis=1)


def _thin(curve_xy: np.ndarray, spacing_m: float) -> np.ndarray:
    """Every point of a dense curve about ``spacing_m`` apart (ends kept)."""
    n = len(curve_xy)
    seg = np.linalg.norm(np.diff(curve_xy, axis=0), axis=1)
    step = max(1, int(round(spacing_m / max(float(np.mean(seg)) if n > 1 else spacing_m, 1e-9))))
    idx = np.unique(np.r_[np.arange(0, n, step), n - 1])
    return curve_xy[idx]
