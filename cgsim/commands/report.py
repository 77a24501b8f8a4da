"""`cgsim report RESULTS`: Markdown tables with 95 % intervals and figures of a sweep."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("report", help="Markdown report and figures from a sweep's results JSONL")
    p.add_argument("results", help="results JSONL written by cgsim sweep")
    p.add_argument("--out", help="output folder (default <results stem>_report/ beside it)")
    p.add_argument(
        "--bootstrap",
        action="store_true",
        help="bootstrap intervals for means instead of Student t",
    )
    p.add_argument(
        "--path-maps", type=int, default=4, metavar="N", help="maps with flown-path figures"
    )
    p.add_argument(
        "--format",
        default="png,svg",
        metavar="LIST",
        help="figure formats, comma-separated from png, svg, pdf (default: png,svg)",
    )
    p.add_argument("--dpi", type=int, default=200, help="resolution of PNG figures (default 200)")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from cgsim.experiments.report import ReportConfig, parse_formats, write_report

    config = ReportConfig(
        mean_method="bootstrap" if args.bootstrap else "t",
        path_maps=args.path_maps,
        formats=parse_formats(args.format),
        dpi=args.dpi,
    )
    path = write_report(args.results, args.out, config)
    print(path)
    return 0
