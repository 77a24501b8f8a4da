"""The former scripts as `cgsim` subcommands: listed in `cgsim --help`, the same output as the
library calls behind them."""

from __future__ import annotations

import json

import numpy as np

from cgsim.cli import build_parser, main
from cgsim.commands import table as table_command
from cgsim.experiments import paired_table
from cgsim.experiments.courtyards import courtyard_entries
from cgsim.world.formats import save_map
from cgsim.world.grid import OccupancyMap


def test_help_lists_the_table_and_suite_commands(capsys) -> None:
    help_text = build_parser().format_help()
    for command in ("table", "suite", "report", "check"):
        assert f"    {command} " in help_text, command
    for argv in (["table", "--help"], ["suite", "--help"]):
        try:
            main(argv)
        except SystemExit as exc:
            assert exc.code == 0
    text = capsys.readouterr().out
    for action in ("paired", "suite", "make", "courtyards"):
        assert action in text


def test_table_groupings_are_the_libraries() -> None:
    assert table_command.GROUPINGS == paired_table.GROUPINGS


def _rows() -> list[dict]:
    rows = []
    for planner, path in (("cn", 12.0), ("cg", 10.0)):
        for seed in range(2):
            summary = {
                "world": "w",
                "planner": planner,
                "seed": seed,
                "success": True,
                "path_length_m": path + seed,
                "spl": 0.5,
            }
            rows.append(
                {
                    "key": f"w|{planner}|{seed}",
                    "status": "ok",
                    "outcome": "goal",
                    "config": {"world": "w", "planner": planner, "seed": seed, "family": "f"},
                    "summary": summary,
                }
            )
    return rows


def test_table_paired_prints_the_librarys_table(tmp_path, capsys) -> None:
    path = tmp_path / "r.jsonl"
    path.write_text("".join(json.dumps(r) + "\n" for r in _rows()))
    assert main(["table", "paired", str(path), "--by", "family"]) == 0
    assert capsys.readouterr().out == paired_table.table(_rows(), by="family") + "\n"
    assert main(["table", "paired", str(path), "--planner", "oracle"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(path) in err[0] and "no 'oracle' flights to pair" in err[0]
    assert main(["table", "suite", str(path)]) == 0
    assert "| other | f | cn | 2 |" in capsys.readouterr().out


def test_suite_courtyards_prints_the_entries(tmp_path, capsys) -> None:
    occ = np.zeros((150, 150), dtype=bool)  # 30 m square at 0.2 m, a U open to the west
    occ[50:55, 60:95] = occ[80:85, 60:95] = occ[50:85, 90:95] = True
    path = tmp_path / "u.npy"
    save_map(OccupancyMap(occ, 0.2), path)
    argv = ["suite", "courtyards", str(path), "--resolution", "0.2", "--limit", "1"]
    assert main([*argv, "--prefix", "u"]) == 0
    out = capsys.readouterr().out
    assert out == "".join(e + "\n" for e in courtyard_entries(str(path), 0.2, 1, "u"))
    assert out.startswith('[[worlds]]\nname = "u_0"\nfamily = "courtyard"')
