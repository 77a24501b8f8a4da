"""The README tables: the real-map suite split by held-out / tuned, and cg vs cn paired."""

from __future__ import annotations

import json

import pytest

from cgsim.commands.table import paired_main, suite_main
from cgsim.experiments.paired_table import table as paired_table
from cgsim.experiments.suite_table import split_of
from cgsim.experiments.suite_table import table as suite_table


def _row(
    world: str, planner: str, seed: int, success: bool, path: float, family="city", ic=0.0
) -> dict:
    return {
        "key": f"{world}|{planner}|{seed}|ic={ic:g}",
        "status": "ok",
        "outcome": "goal" if success else "timeout",
        "config": {
            "world": world,
            "planner": planner,
            "seed": seed,
            "family": family,
            "initial_context_fraction": ic,
        },
        "summary": {
            "world": world,
            "planner": planner,
            "seed": seed,
            "success": success,
            "path_length_m": path,
            "spl": 0.5 if success else 0.0,
        },
    }


def test_suite_table_keeps_held_out_cases_apart():
    assert split_of("heldout_city_x") == "heldout" and split_of("tune_house_y") == "tune"
    assert split_of("corridor_diagonal") == "other"
    rows = [
        _row("heldout_city_a", "cn", 0, True, 10.0),
        _row("heldout_city_b", "cn", 0, False, 3.0),
        _row("tune_city_c", "cn", 0, True, 12.0),
    ]
    text = suite_table(rows)
    held = next(line for line in text.splitlines() if line.startswith("| held out"))
    tuned = next(line for line in text.splitlines() if line.startswith("| tuned on"))
    assert "| 2 | 50% [" in held and "| 0 | 1 |" in held  # 1 of 2, no collision, one timeout
    assert "| 1 | 100% [" in tuned


def test_paired_table_differences_cg_minus_cn_over_pairs_that_both_landed():
    rows = []
    for seed, (cn, cg) in enumerate([(30.0, 27.0), (32.0, 29.0), (31.0, 28.0)]):
        rows += [_row("dead_end", "cn", seed, True, cn), _row("dead_end", "cg", seed, True, cg)]
    rows += [_row("dead_end", "cn", 3, True, 40.0), _row("dead_end", "cg", 3, False, 5.0)]
    rows += [_row("dead_end", "oracle", 0, True, 20.0)]
    line = paired_table(rows).splitlines()[2]
    cells = [c.strip() for c in line.strip("|").split("|")]
    assert cells[:6] == ["dead_end", "4", "4/4", "3/4", "31.0", "28.0"]
    assert cells[6].startswith("-3.00 [-3.00, -3.00]")  # every pair 3 m shorter
    # SPL over all four pairs, a failure scoring 0: (0 + 0 + 0 - 0.5) / 4
    assert cells[7].startswith("-0.125 [")
    assert cells[8] == "–" and cells[9] == "20.0 (1/1)"


def test_paired_table_pairs_by_revealed_fraction_and_groups_by_family_or_fraction():
    rows = []
    for ic, (cn, cg) in [(0.0, (30.0, 27.0)), (0.4, (25.0, 25.0))]:
        for world in ("dead_end", "dead_end_deep"):
            rows += [
                _row(world, "cn", 0, True, cn, "dead_end", ic),
                _row(world, "cg", 0, True, cg, "dead_end", ic),
            ]
    by_ic = paired_table(rows, by="revealed").splitlines()[2:]
    assert [line.split("|")[1].strip() for line in by_ic] == ["0 %", "40 %"]
    assert "| 2 | 2/2 | 2/2 | 30.0 | 27.0 | -3.00 [" in by_ic[0]
    assert "| 25.0 | 25.0 | 0.00 [" in by_ic[1]  # 40 % never paired with 0 %
    (by_family,) = paired_table(rows, by="family").splitlines()[2:]
    assert by_family.startswith("| dead_end | 4 | 4/4 | 4/4 |")


def test_paired_table_compares_any_planner_of_the_sweep_with_cn():
    rows = [
        _row("dead_end", "cn", 0, True, 30.0),
        _row("dead_end", "cg", 0, True, 29.0),
        _row("dead_end", "cg_truth_r2", 0, True, 24.0),
    ]
    header, _, line = paired_table(rows, planner="cg_truth_r2").splitlines()
    assert "| cg_truth_r2 path (m) |" in header and "| cg_truth_r2 - cn path, paired" in header
    assert "| 30.0 | 24.0 | -6.00 [" in line
    flown = r"planners flown: \['cg', 'cg_truth_r2', 'cn'\]"
    with pytest.raises(ValueError, match=rf"no 'cg_variant' flights to pair; {flown}"):
        paired_table(rows, planner="cg_variant")


def test_both_tables_refuse_a_file_that_mixes_sensors(tmp_path):
    rows = [_row("dead_end", "cn", 0, True, 30.0), _row("dead_end", "cg", 0, True, 29.0)]
    long_range = _row("dead_end", "cn", 0, True, 24.0)
    long_range["key"] += "|8m"
    long_range["config"]["sensor"] = "planar_360_8m"  # rows without one are planar_360's
    mixed = r"flights of 2 sensors \['planar_360', 'planar_360_8m'\] in one file"
    for make in (paired_table, suite_table):
        make(rows)  # one sensor: fine
        with pytest.raises(ValueError, match=mixed):
            make([*rows, long_range])
    path = tmp_path / "mixed.jsonl"
    path.write_text("".join(json.dumps(r) + "\n" for r in [*rows, long_range]))
    for main in (paired_main, suite_main):
        with pytest.raises(SystemExit, match=f"{path}: flights of 2 sensors"):
            main([str(path)])
