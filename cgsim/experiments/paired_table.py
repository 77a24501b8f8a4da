"""cg against cn, paired by world, seed and revealed fraction, with the references: a Markdown table
for the README.

``python -m cgsim.experiments.paired_table RESULTS.jsonl [--by world|family|revealed]
[--planner NAME]`` reads a sweep flown with ``cn`` and ``cg`` (``cg_truth`` and ``oracle``
optional) and prints, per group: successes, the mean path length of the pairs where both reached
the goal and their paired difference cg - cn, the paired SPL difference over all pairs (a failure
scores 0), each with a seeded percentile-bootstrap 95 % interval, and the references' mean path
over their successes. A pair is one world, seed and initial-context fraction flown by both
planners. ``--planner`` puts another planner of the sweep (a variant being piloted, a reference)
in cg's place.
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from typing import Any

import numpy as np

from cgsim.experiments.results import latest_rows, read_rows, require_one_sensor
from cgsim.experiments.stats import mean_interval

REFERENCES = ("cg_truth", "oracle")
GROUPINGS = ("world", "family", "revealed")

PairKey = tuple[str, int, float]  # world, seed, initial-context fraction


def _group_of(by: str, key: PairKey, family: str) -> str:
    if by == "world":
        return key[0]
    if by == "family":
        return family
    return f"{100 * key[2]:.0f} %"


def table(rows: list[dict[str, Any]], by: str = "world", planner: str = "cg") -> str:
    """The Markdown table of ``planner`` (cg by default) against cn, one row per group."""
    if by not in GROUPINGS:
        raise ValueError(f"by must be one of {GROUPINGS}, got {by!r}")
    flights: dict[PairKey, dict[str, dict]] = defaultdict(dict)
    families: dict[PairKey, str] = {}
    rows = latest_rows(rows)
    require_one_sensor(rows)
    for row in rows:
        s = row.get("summary") or {}
        if s:
            cfg = row["config"]
            key = (s["world"], int(s["seed"]), float(cfg.get("initial_context_fraction", 0.0)))
            flights[key][cfg["planner"]] = s
            families[key] = cfg.get("family") or s["world"]
    flown_planners = sorted({name for by_planner in flights.values() for name in by_planner})
    for needed in ("cn", planner):
        if needed not in flown_planners:
            raise ValueError(f"no {needed!r} flights to pair; planners flown: {flown_planners}")
    groups: dict[str, list[PairKey]] = defaultdict(list)
    for key in flights:
        groups[_group_of(by, key, families[key])].append(key)
    label = {"world": "world", "family": "family", "revealed": "revealed"}[by]
    p = planner
    lines = [
        f"| {label} | pairs | cn success | {p} success | cn path (m) | {p} path (m) "
        f"| {p} - cn path, paired [95 % CI] | {p} - cn SPL, paired [95 % CI] "
        "| cg_truth path (succ.) | oracle path (succ.) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for group in sorted(groups, key=_sort_key):
        members = groups[group]
        keys = [k for k in members if {"cn", p} <= set(flights[k])]
        if not keys:
            continue
        both = [k for k in keys if flights[k]["cn"]["success"] and flights[k][p]["success"]]
        cn = [flights[k]["cn"]["path_length_m"] for k in both]
        other = [flights[k][p]["path_length_m"] for k in both]
        diff = mean_interval(np.subtract(other, cn), method="bootstrap")
        spl = [_spl(flights[k][p]) - _spl(flights[k]["cn"]) for k in keys]
        spl_diff = mean_interval(np.asarray(spl, float), method="bootstrap")
        cn_mean = float(np.mean(cn)) if cn else float("nan")
        other_mean = float(np.mean(other)) if other else float("nan")
        rel = f" ({100 * diff.value / np.mean(cn):+.1f} %)" if both else ""  # of cn's mean
        refs = []
        for reference in REFERENCES:
            flown = [flights[k][reference] for k in members if reference in flights[k]]
            ok = [s["path_length_m"] for s in flown if s["success"]]
            refs.append(f"{np.mean(ok):.1f} ({len(ok)}/{len(flown)})" if ok else "–")
        lines.append(
            f"| {group} | {len(keys)}"
            f" | {sum(flights[k]['cn']['success'] for k in keys)}/{len(keys)}"
            f" | {sum(flights[k][p]['success'] for k in keys)}/{len(keys)}"
            f" | {_metres(cn_mean)} | {_metres(other_mean)}"
            f" | {diff.format()}{rel} | {spl_diff.format(3)} | {refs[0]} | {refs[1]} |"
        )
    return "\n".join(lines)


def _metres(value: float) -> str:
    """One decimal, or a dash when no pair landed."""
    return f"{value:.1f}" if np.isfinite(value) else "–"


def _spl(summary: dict[str, Any]) -> float:
    value = summary.get("spl")
    return float(value) if value is not None and summary["success"] else 0.0


def _sort_key(group: str) -> tuple[float, str]:
    """Revealed fractions in numeric order, names alphabetically."""
    try:
        return float(group.rstrip(" %")), ""
    except ValueError:
        return float("inf"), group


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", help="results JSONL of a sweep with cn and cg")
    ap.add_argument(
        "--by",
        choices=GROUPINGS,
        default="world",
        help="one row per world, per world family, or per revealed fraction",
    )
    ap.add_argument(
        "--planner",
        default="cg",
        help="the planner compared with cn (default cg): a variant or a reference",
    )
    args = ap.parse_args(argv)
    try:
        print(table(read_rows(args.results), args.by, args.planner))
    except ValueError as exc:
        raise SystemExit(f"{args.results}: {exc}") from None


if __name__ == "__main__":
    main()
