"""CLI habits: negative coordinates without "=", help on every option, choices listed,
contradictory options refused, a ROS YAML's own resolution, `view` taking what `fly` takes."""

from __future__ import annotations

import argparse

import numpy as np
import pytest

from cgsim.cli import attach_negative_values, build_parser, main
from cgsim.commands.fly import SENSORS, planner_presets
from cgsim.world.formats import save_map
from cgsim.world.grid import OccupancyMap

UNDOCUMENTED: set[tuple[str, str]] = set()
"""Options allowed without help (none)."""


def _parsers(parser: argparse.ArgumentParser, path=()):
    yield path, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _parsers(sub, (*path, name))


def test_negative_values_attach_to_their_option():
    argv = ["fly", "m.yaml", "--start", "-3,1.5", "--goal", "-.5,-2", "--seed", "3"]
    assert attach_negative_values(argv) == [
        "fly",
        "m.yaml",
        "--start=-3,1.5",
        "--goal=-.5,-2",
        "--seed",
        "3",
    ]
    # already joined, a flag, or after "--": left alone
    for argv in (["--start=-3,1"], ["-h"], ["--", "-3,1"], ["--json", "--no-log"]):
        assert attach_negative_values(argv) == argv
    args = build_parser().parse_args(
        attach_negative_values(["fly", "m.yaml", "--start", "-3,1.5", "--waypoints", "-1,2;3,-4"])
    )
    assert args.start == "-3,1.5" and args.waypoints == "-1,2;3,-4"


def test_every_option_has_help():
    missing = []
    for path, parser in _parsers(build_parser()):
        for action in parser._actions:
            if isinstance(action, argparse._HelpAction | argparse._SubParsersAction):
                continue
            name = action.option_strings[-1].lstrip("-") if action.option_strings else action.dest
            if not action.help and (path[-1:] + (name,)) not in UNDOCUMENTED:
                missing.append(" ".join((*path, name)))
    assert missing == []


def test_choices_are_listed():
    fly = dict(_parsers(build_parser()))[("fly",)]
    actions = {a.dest: a for a in fly._actions}
    from cgsim.sim.range_sensor import SENSOR_PRESETS

    assert tuple(actions["sensor"].choices) == SENSORS == tuple(sorted(SENSOR_PRESETS))
    assert {"ci", "cn", "cg", "oracle"} <= set(planner_presets())
    for name in planner_presets():
        assert name in actions["planner"].help
    assert "TOML" in actions["planner"].help  # a planner file is taken too


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--log", "x.mcap", "--no-log"], ["--log", "--no-log", "contradict"]),
        (["--planner", "cn", "--waypoints", "5,12"], ["--planner", "--waypoints"]),
        (["--hold", "3"], ["--hold", "--viser"]),
        (["--port", "0"], ["--port", "--viser"]),
        (["--resolution", "0.1"], ["resolution", "map file"]),
        (["--start", "-3,1.5"], ["start", "outside the map"]),
        (["--goal", "5,nan"], ["--goal", "finite"]),
    ],
)
def test_contradictions_and_bad_values_are_one_line_errors(argv, words, tmp_path, capsys):
    assert main(["fly", "dead_end", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("cgsim fly: error:")
    for word in words:
        assert word in err[0], (word, err[0])
    assert not (tmp_path / "x.mcap").exists()


def _yaml_map(tmp_path):
    occ = np.zeros((20, 30), dtype=bool)
    occ[5:15, 15] = True
    save_map(OccupancyMap(occ, 0.5, (0.0, 0.0), "hall"), tmp_path / "hall.yaml")
    return tmp_path / "hall.yaml"


def test_view_takes_what_fly_takes(tmp_path, capsys):
    yaml = _yaml_map(tmp_path)
    base = ["--port", "0", "--no-block"]
    # the YAML's own 0.5 m cells: (13, 8) lies inside its 15 x 10 m only at that scale
    assert main(["view", str(yaml), "--start", "1,1", "--goal", "13,8", *base]) == 0
    assert main(["view", str(yaml), *base]) == 0  # a bare map: no start or goal needed to look
    assert main(["view", "dead_end", "--goal", "5,12", *base]) == 0
    assert capsys.readouterr().out.count("viewer: http://127.0.0.1:") == 3
    assert main(["view", str(yaml), "--start", "1,1", *base]) == 2  # half the endpoints
    assert "--goal" in capsys.readouterr().err
    assert (
        main(["view", str(yaml), "--resolution", "0.1", "--start", "1,1", "--goal", "13,8", *base])
        == 2
    )  # relabelled to 0.1 m cells the map is 3 x 2 m
    assert "outside the map" in capsys.readouterr().err


def test_report_options_are_checked(tmp_path, capsys):
    results = tmp_path / "r.jsonl"
    results.write_text("")
    assert main(["report", str(results), "--format", "png,gif"]) == 2
    assert "gif" in capsys.readouterr().err
    assert main(["report", str(results), "--dpi", "5"]) == 2
    assert "dpi" in capsys.readouterr().err
