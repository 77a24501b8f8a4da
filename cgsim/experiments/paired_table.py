"""cg against cn, paired by world and seed, with the references: a Markdown table for the README.

``python -m cgsim.experiments.paired_table RESULTS.jsonl`` reads a sweep flown with ``cn`` and
``cg`` (``cg_truth`` and ``oracle`` optional) and prints, per world: successes, the mean path
length of the pairs where both reached the goal, and their paired difference cg - cn with a
seeded percentile-bootstrap 95 % interval; the references' mean path over their successes.
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from typing import Any

import numpy as np

from cgsim.experiments.results import latest_rows, read_rows
from cgsim.experiments.stats import mean_interval

REFERENCES = ("cg_truth", "oracle")


def table(rows: list[dict[str, Any]]) -> str:
    by: dict[tuple[str, int], dict[str, dict]] = defaultdict(dict)
    for row in latest_rows(rows):
        s = row.get("summary") or {}
        if s:
            by[(s["world"], s["seed"])][row["config"]["planner"]] = s
    lines = [
        "| world | pairs | cn success | cg success | cn path (m) | cg path (m) "
        "| cg - cn paired [95 % CI] | cg_truth path (succ.) | oracle path (succ.) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for world in sorted({w for w, _ in by}):
        keys = [k for k in by if k[0] == world and {"cn", "cg"} <= set(by[k])]
        if not keys:
            continue
        both = [k for k in keys if by[k]["cn"]["success"] and by[k]["cg"]["success"]]
        cn = [by[k]["cn"]["path_length_m"] for k in both]
        cg = [by[k]["cg"]["path_length_m"] for k in both]
        diff = mean_interval(np.subtract(cg, cn), method="bootstrap")
        cn_mean = float(np.mean(cn)) if cn else float("nan")
        cg_mean = float(np.mean(cg)) if cg else float("nan")
        rel = f" ({100 * diff.value / np.mean(cn):+.1f} %)" if both else ""  # of cn's mean
        refs = []
        for planner in REFERENCES:
            flown = [by[k][planner] for k in by if k[0] == world and planner in by[k]]
            ok = [s["path_length_m"] for s in flown if s["success"]]
            refs.append(f"{np.mean(ok):.1f} ({len(ok)}/{len(flown)})" if ok else "–")
        lines.append(
            f"| {world} | {len(keys)} | {sum(by[k]['cn']['success'] for k in keys)}/{len(keys)}"
            f" | {sum(by[k]['cg']['success'] for k in keys)}/{len(keys)}"
            f" | {cn_mean:.1f} | {cg_mean:.1f}"
            f" | {diff.format()}{rel} | {refs[0]} | {refs[1]} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", help="results JSONL of a sweep with cn and cg")
    print(table(read_rows(ap.parse_args(argv).results)))


if __name__ == "__main__":
    main()
