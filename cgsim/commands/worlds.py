"""`cgsim worlds`: list the world presets (a table, or JSON with --json)."""

from __future__ import annotations

import argparse

from cgsim import strict_json
from cgsim.world.presets import DEFAULT_WORLD, list_presets


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("worlds", help="list world presets")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    presets = list_presets()
    if args.json:
        rows = [
            {
                "name": p.name,
                "family": p.family,
                "description": p.description,
                "default": p.name == DEFAULT_WORLD,
            }
            for p in presets
        ]
        print(strict_json.dumps(rows, indent=2))
        return 0
    name_w = max([len("name")] + [len(p.name) + 2 for p in presets])
    fam_w = max([len("family")] + [len(p.family) for p in presets])
    print(f"{'name':<{name_w}}  {'family':<{fam_w}}  description")
    for p in presets:
        mark = " *" if p.name == DEFAULT_WORLD else ""
        print(f"{p.name + mark:<{name_w}}  {p.family:<{fam_w}}  {p.description}")
    print("(* default world)")
    return 0
