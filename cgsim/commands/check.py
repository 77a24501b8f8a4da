"""`cgsim check STUDY --baseline FILE`: regression test of flight outcomes against a baseline."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cgsim import strict_json


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "check",
        help="fly a study (or read a sweep's results) and compare it with a baseline; "
        "exit 0 no regression, 1 regression, 2 bad input",
    )
    p.add_argument("study", help="study TOML file or shipped study name")
    p.add_argument("--baseline", required=True, help="baseline JSONL (see --update-baseline)")
    p.add_argument("--results", help="compare this sweep's results JSONL instead of flying now")
    p.add_argument(
        "--tolerance",
        metavar="METRIC=VALUE,...",
        help="allowed worsening per metric, over the study's [check] table, e.g. "
        "'path_length_m=5%%,spl=0.02' (metrics: success_rate, path_length_m, spl, flight_time_s)",
    )
    p.add_argument(
        "--update-baseline",
        action="store_true",
        help="write the flights as the new baseline (with cgsim version and config hashes)",
    )
    p.add_argument(
        "--junit", metavar="FILE", help="also write JUnit XML (a case per episode/group)"
    )
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.add_argument("--out", help="keep the rows flown now in this JSONL file (replaced)")
    p.add_argument("--workers", type=int, default=1, help="parallel episodes when flying")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from cgsim.experiments.check import (
        CheckRequest,
        format_text,
        parse_tolerance_option,
        run_check,
        update_baseline,
        write_junit,
    )

    request = CheckRequest(
        study=args.study,
        baseline=Path(args.baseline),
        results=Path(args.results) if args.results else None,
        out=Path(args.out) if args.out else None,
        workers=args.workers,
        tolerances=parse_tolerance_option(args.tolerance) if args.tolerance else {},
        progress=sys.stderr.isatty(),
    )
    if args.update_baseline:
        written = update_baseline(request)
        _warn(written.warnings)
        if args.json:
            print(strict_json.dumps(written.to_dict()))
        else:
            print(f"wrote {written.path}: {written.episodes} episodes of study {written.study!r}")
        return 0
    report = run_check(request)
    _warn(report.warnings)
    if args.junit:
        write_junit(args.junit, report)
    print(strict_json.dumps(report.to_dict()) if args.json else format_text(report))
    return report.exit_code


def _warn(warnings: list[str]) -> None:
    for warning in warnings:
        print(f"cgsim check: warning: {warning}", file=sys.stderr)
