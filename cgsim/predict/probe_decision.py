"""The decision probe (``cgsim predictor eval --probe decision``): do the predictor's samples
turn the plan away from a closed structure, and leave it through an open one?

For test worlds of the dead-end family (``FAMILY_SEEDS["dead_end_family"].test``), at each of
``distances_m`` before the structure's mouth along the world's straight start-goal way:

1. **Context**: what the 4 m sensor saw flying that way up to there, made by the code that makes
   the family predictor's training contexts (:func:`cgsim.predict.approach.fly_approach` with the
   world's task, a straight route stopping that far before the mouth, scans every ~0.5 m).
2. **Prediction**: K samples (and their mean) in the window the ``cg`` provider asks for there:
   12.8 m square, the drone a quarter of it from its back edge along the way to the goal
   (``n_windows = 2``: and the next one on, as the provider's option).
3. **Plans**: per sample, the shortest 8-connected grid path from the probe point to the goal on
   the context's obstacles plus the sample's occupied unknown cells (unknown free elsewhere),
   obstacles inflated as the planner's grid check inflates them (``inflation_m``: drone radius
   0.1 m + RRT* margin 0.15 m, ``safety.drone_radius_m`` + ``rrt.inflation_margin_m``; the map's
   border a wall; start and goal carved free as the planner carves them). The per-cell mean
   thresholded at ``threshold`` (0.7, the fused belief's ``confidence_threshold``) is planned on
   the same way as a comparison, and so is the whole true map (``truth``: what the decision
   should be).
4. **Outcome** of each plan: ``through`` (a cell of the path lies in the structure's interior,
   :meth:`DeadEndFamilyWorld.in_interior`, shrunk by ``interior_margin_m``), ``around`` (a path
   that does not) or ``blocked`` (no path at all). A plan **avoids** when it goes ``around``.

Worlds are grouped by the family's facts: ``closed`` (U, courtyard: a pocket to turn back from;
target >= 50 % of samples avoiding 1-2 m before the mouth), ``open`` (open U, open courtyard,
street, open L: the way goes through; avoiding is a false alarm, target <= 20 %) and ``l`` (a
closed L, apart: the side of its missing arm is open, so the true shortest way often crosses the
interior, and entering it is no error). ``by_variant`` gives every variant's counts.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from cgsim import strict_json
from cgsim.errors import ConfigError
from cgsim.grid.discs import disk_in_window, disk_window
from cgsim.grid.fields import walled_edge_distance_m
from cgsim.grid.search import cell_path
from cgsim.mapping.context import ContextMap
from cgsim.predict.approach import ApproachConfig, fly_approach
from cgsim.predict.base import MapPredictor, ReferencePredictor, Region
from cgsim.predict.sources import generated_map
from cgsim.predict.windows import windows_towards
from cgsim.tables import Checked, setting
from cgsim.world.families import DEAD_END_FAMILY, FAMILY_SEEDS, FamilyTask
from cgsim.world.gen.dead_end_family import DeadEndFamilyWorld, dead_end_family_world
from cgsim.world.grid import OccupancyMap

OUTCOMES = ("around", "through", "blocked")
GROUPS = ("closed", "open", "l")
"""Report groups (module docstring)."""
GROUP_OF_VARIANT = {"u": "closed", "courtyard": "closed", "l": "l"}
"""The family's variants by report group; every other variant (open_*, street) is ``open``."""
TEST_SEEDS = FAMILY_SEEDS[DEAD_END_FAMILY].test
POSITION_TOLERANCE_M = 0.5
"""The approach must stop this close to the asked point (else that distance is left out)."""


@dataclass(frozen=True)
class DecisionProbeConfig(Checked):
    """What the decision probe flies, predicts and plans (checked as a config file's values)."""

    where: ClassVar[str] = "decision probe"

    distances_m: tuple[float, ...] = (1.0, 2.0, 3.0, 4.0)
    """Metres before the structure's mouth (along the straight way) where the context stops."""
    worlds: int = setting(40, ge=1)
    """The first this many test seeds of the family."""
    k: int = setting(4, ge=1)
    """Samples per prediction."""
    seeds: int = setting(1, ge=1)
    """Sampling seeds per context (each a prediction of K samples)."""
    threshold: float = setting(0.7, gt=0, le=1)
    """The mean's obstacle threshold (the cg belief's ``confidence_threshold``)."""
    inflation_m: float = setting(0.25, ge=0)
    """Obstacle inflation of the plans: the planner's drone radius + RRT* margin (0.1 + 0.15)."""
    interior_margin_m: float = setting(0.2, ge=0)
    """The interior is shrunk by this much before a path cell counts as inside (one cell)."""
    cell_m: float = setting(0.2, gt=0)
    """Cell size of the worlds (the family's and the predictor's 0.2 m)."""
    window_m: float = setting(12.8, gt=0)
    behind_fraction: float = setting(0.25, ge=0, le=0.5)
    n_windows: int = setting(1, choices=(1, 2))
    """The predicted windows, as the cg provider places them (its ``window_m``,
    ``behind_fraction``, ``n_windows``; planners/cg.toml flies one)."""
    reach_m: float = setting(0.0, ge=0)
    """Predicted walls count only within this distance of an observed cell, as the planner's
    reach cap (``predicted_reach_m``) counts them; 0: everywhere (the probe's default)."""
    approach: ApproachConfig = field(default_factory=ApproachConfig)
    """The sensing flight (360 beams of 4 m every ~0.5 m: the training contexts' defaults); the
    probe sets its route (straight) and where it stops."""

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.distances_m or not all(0.0 <= d < 1e3 for d in self.distances_m):
            raise ConfigError(
                f"{self.where}: field 'distances_m' = {list(self.distances_m)}: need one or more "
                "finite metres >= 0 before the mouth"
            )
        if self.worlds > len(TEST_SEEDS):
            raise ConfigError(
                f"{self.where}: field 'worlds' = {self.worlds}: the family has "
                f"{len(TEST_SEEDS)} test seeds"
            )


@dataclass
class _Tally:
    """Plan outcomes counted."""

    around: int = 0
    through: int = 0
    blocked: int = 0

    def add(self, outcome: str, n: int = 1) -> None:
        setattr(self, outcome, getattr(self, outcome) + n)

    def merge(self, summary: dict[str, Any]) -> None:
        for name in OUTCOMES:
            self.add(name, summary[name])

    def summary(self) -> dict[str, Any]:
        n = self.around + self.through + self.blocked
        return {
            "n": n,
            **{name: getattr(self, name) for name in OUTCOMES},
            "avoid": round(self.around / n, 4) if n else None,
        }


def probe_point_context(
    occupied: np.ndarray,
    facts: DeadEndFamilyWorld,
    distance_m: float,
    cfg: DecisionProbeConfig,
) -> tuple[ContextMap, np.ndarray] | None:
    """(context, probe point (2,) m) of the straight approach over world ``facts`` that stops
    ``distance_m`` before its mouth (the training contexts' code and sensor); None when the
    flight does not get there."""
    flying = replace(
        cfg.approach,
        straight_fraction=1.0,
        stop_before_min_m=float(distance_m),
        stop_before_max_m=float(distance_m),
    )
    task = FamilyTask(facts.start_xy, facts.goal_xy, facts.mouth_along_m)
    rng = np.random.default_rng([facts.seed, int(round(distance_m * 1000))])
    flight = fly_approach(occupied, cfg.cell_m, rng, flying, task)
    if flight is None:
        return None
    here = flight.poses_xy[-1]
    if np.hypot(*(here - facts.before_mouth_xy(distance_m))) > POSITION_TOLERANCE_M:
        return None
    return flight.context, here


def prediction_windows(
    shape: tuple[int, int], here_xy: np.ndarray, goal_xy: np.ndarray, cfg: DecisionProbeConfig
) -> list[Region]:
    """The windows the cg provider predicts at ``here_xy`` (map origin 0, 0)."""
    return windows_towards(
        shape,
        cfg.cell_m,
        (0.0, 0.0),
        here_xy,
        goal_xy,
        cfg.window_m,
        cfg.behind_fraction,
        cfg.n_windows,
    )


def plan_outcome(
    obstacles: np.ndarray,
    start_xy: np.ndarray,
    goal_xy: np.ndarray,
    facts: DeadEndFamilyWorld,
    cfg: DecisionProbeConfig,
) -> str:
    """'around', 'through' or 'blocked': the shortest inflated grid path from start to goal on
    ``obstacles`` (H, W bool) against the structure's interior (module docstring)."""
    clearance_m, _ = walled_edge_distance_m(obstacles, cfg.cell_m)
    valid = (clearance_m >= cfg.inflation_m) & ~obstacles
    radius = cfg.inflation_m / cfg.cell_m + 1.5  # the planner's carved disc
    ends = []
    for xy in (start_xy, goal_xy):
        ix, iy = (int(v) for v in np.asarray(xy, float) // cfg.cell_m)
        if not (0 <= iy < valid.shape[0] and 0 <= ix < valid.shape[1]):
            raise ConfigError(f"{cfg.where}: ({xy[0]:.2f}, {xy[1]:.2f}) m is off the map")
        window = disk_window(valid.shape, (ix, iy), radius)
        valid[window] |= disk_in_window((ix, iy), radius, window) & ~obstacles[window]
        ends.append((iy, ix))
    cells = cell_path(valid, ends[0], ends[1])
    if cells is None:
        return "blocked"
    centres = (cells[:, ::-1] + 0.5) * cfg.cell_m
    return "through" if facts.in_interior(centres, cfg.interior_margin_m).any() else "around"


def probe_decision_world(
    predictor: MapPredictor, seed: int, cfg: DecisionProbeConfig | None = None
) -> dict[str, Any]:
    """The outcomes on family world ``seed``: per distance, the samples', the mean's and the
    true map's plans (None for a distance the approach did not reach)."""
    cfg = cfg or DecisionProbeConfig()
    occupied = generated_map(DEAD_END_FAMILY, seed, cfg.cell_m).occupied
    facts = dead_end_family_world(seed, resolution_m=cfg.cell_m)
    if isinstance(predictor, ReferencePredictor):  # named as the world builder names it
        predictor.reset(OccupancyMap(occupied, cfg.cell_m, name=f"{DEAD_END_FAMILY}(seed={seed})"))
    goal = np.asarray(facts.goal_xy, float)
    by_distance: dict[str, Any] = {}
    for d in cfg.distances_m:
        got = probe_point_context(occupied, facts, d, cfg)
        if got is None:
            by_distance[f"{d:g}"] = None
            continue
        ctx, here = got
        regions = prediction_windows(ctx.shape, here, goal, cfg)
        reach = cfg.reach_m <= 0 or ctx.distance_to_observed_m() <= cfg.reach_m
        samples, mean = _Tally(), _Tally()
        for s in range(cfg.seeds):
            rng = np.random.default_rng([seed, s])
            preds = [predictor.predict(ctx, region, cfg.k, rng) for region in regions]
            for i in range(cfg.k):
                drawn = _with(ctx, [(p.region, p.samples[i]) for p in preds], reach)
                samples.add(plan_outcome(drawn, here, goal, facts, cfg))
            believed = _with(ctx, [(p.region, p.prob >= cfg.threshold) for p in preds], reach)
            mean.add(plan_outcome(believed, here, goal, facts, cfg))
        by_distance[f"{d:g}"] = {
            "probe_xy": [round(float(v), 3) for v in here],
            "samples": samples.summary(),
            "mean": mean.summary(),
            "truth": plan_outcome(occupied, here, goal, facts, cfg),
        }
    return {
        "seed": seed,
        "variant": facts.variant,
        "group": GROUP_OF_VARIANT.get(facts.variant, "open"),
        "by_distance_m": by_distance,
    }


def _with(
    ctx: ContextMap, predicted: list[tuple[Region, np.ndarray]], reach: np.ndarray | bool
) -> np.ndarray:
    """The context's obstacles plus each region's predicted ones within ``reach`` (observed
    cells equal the context there, by the predictor contract); other unknown cells free."""
    obstacles = np.zeros(ctx.shape, bool)
    for region, cells in predicted:
        obstacles[region] |= cells
    return ctx.occupied | (obstacles & ~ctx.known & reach)


def decision_probe(
    predictor: MapPredictor,
    cfg: DecisionProbeConfig | None = None,
    world_seeds: list[int] | None = None,
) -> dict[str, Any]:
    """The probe over the family's first ``cfg.worlds`` test worlds (or ``world_seeds``): each
    world's outcomes, and per distance the counts by group and by variant."""
    cfg = cfg or DecisionProbeConfig()
    seeds = list(TEST_SEEDS[: cfg.worlds] if world_seeds is None else world_seeds)
    t0 = time.perf_counter()
    worlds = {f"{DEAD_END_FAMILY}_{s}": probe_decision_world(predictor, s, cfg) for s in seeds}
    summary: dict[str, Any] = {}
    by_variant: dict[str, Any] = {}
    skipped: list[str] = []
    for d in cfg.distances_m:
        key = f"{d:g}"
        tallies: dict[tuple[str, str], _Tally] = {}
        for name, world in worlds.items():
            got = world["by_distance_m"][key]
            if got is None:
                skipped.append(f"{name} at {key} m")
                continue
            for label in (world["group"], f"variant:{world['variant']}"):
                for kind in ("samples", "mean"):
                    tallies.setdefault((label, kind), _Tally()).merge(got[kind])
                tallies.setdefault((label, "truth"), _Tally()).add(got["truth"])
        summary[key] = {group: _summaries(tallies, group) for group in GROUPS}
        variants = sorted({label for label, _ in tallies if label.startswith("variant:")})
        by_variant[key] = {
            label.removeprefix("variant:"): _summaries(tallies, label) for label in variants
        }
    return {
        "predictor": predictor.name,
        "k": cfg.k,
        "seeds": cfg.seeds,
        "threshold": cfg.threshold,
        "inflation_m": cfg.inflation_m,
        "reach_m": cfg.reach_m,
        "window_m": cfg.window_m,
        "n_windows": cfg.n_windows,
        "distances_m": list(cfg.distances_m),
        "max_range_m": cfg.approach.max_range_m,
        "test_seeds": [seeds[0], seeds[-1]] if seeds else [],
        "worlds_probed": len(seeds),
        "skipped": skipped,
        "summary": summary,
        "by_variant": by_variant,
        "worlds": worlds,
        "seconds": round(time.perf_counter() - t0, 1),
    }


_KINDS = ("samples", "mean", "truth")


def _summaries(tallies: dict[tuple[str, str], _Tally], label: str) -> dict[str, Any]:
    return {kind: tallies.get((label, kind), _Tally()).summary() for kind in _KINDS}


def run_decision_probe(
    predictor: str = "diffusion",
    checkpoint: str | None = None,
    predictor_options: dict[str, Any] | None = None,
    cfg: DecisionProbeConfig | None = None,
    out_dir: str | Path | None = None,
    sampler_steps: int | None = None,
) -> dict[str, Any]:
    """The probe of predictor ``predictor`` (a diffusion ``checkpoint``, default the committed
    one; ``sampler_steps``: its reverse steps, default the checkpoint's); with ``out_dir`` also
    written to
    ``<out_dir>/decision_probe.json`` (strict JSON) and ``decision_probe.md`` (the table)."""
    from cgsim.predict.registry import make_predictor

    options = dict(predictor_options or {})
    if predictor == "diffusion":  # loaded on one torch thread (PREDICTION_THREADS)
        if checkpoint is not None:
            options["path"] = checkpoint
        if sampler_steps is not None:
            options["steps"] = sampler_steps
    elif checkpoint is not None or sampler_steps is not None:
        raise ConfigError(
            f"{DecisionProbeConfig.where}: a checkpoint and sampler steps are the diffusion "
            f"predictor's; predictor {predictor!r} takes neither"
        )
    try:
        model = make_predictor(predictor, **options)
    except TypeError as exc:
        raise ConfigError(
            f"{DecisionProbeConfig.where}: options {options} do not fit predictor "
            f"{predictor!r} ({exc})"
        ) from exc
    report = decision_probe(model, cfg)
    report["checkpoint"] = str(checkpoint) if checkpoint else None
    report["predictor_options"] = {k: v for k, v in options.items() if k != "path"}
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        (out / "decision_probe.json").write_text(strict_json.dumps(report, indent=2) + "\n")
        (out / "decision_probe.md").write_text(decision_table(report) + "\n")
    return report


def decision_table(report: dict[str, Any]) -> str:
    """A Markdown table of the probe: per distance, the share of plans that avoid, as
    ``avoided/plans``, for the samples and the mean, on closed, L and open worlds."""
    head = (
        "| d before mouth | closed: samples avoid | closed: mean avoid | L: samples avoid | "
        "open: samples avoid (false alarm) | open: mean avoid |"
    )
    rows = [head, "|" + "---|" * 6]
    for d, groups in report["summary"].items():
        cells = [
            _share(groups["closed"]["samples"]),
            _share(groups["closed"]["mean"]),
            _share(groups["l"]["samples"]),
            _share(groups["open"]["samples"]),
            _share(groups["open"]["mean"]),
        ]
        rows.append(f"| {d} m | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def _share(s: dict[str, Any]) -> str:
    if not s["n"]:
        return "-"
    return f"{100 * s['around'] / s['n']:.0f} % ({s['around']}/{s['n']})"
