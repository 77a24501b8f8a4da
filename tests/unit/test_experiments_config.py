"""Study parsing and the episode grid: field errors name file and field; keys are stable."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from cgsim.errors import ConfigError
from cgsim.experiments.config import list_studies, load_sweep_config, parse_sweep_config
from cgsim.experiments.episodes import plan_episodes
from cgsim.paths import PLANNERS_DIR
from cgsim.tables import read_toml

BASE = """
name = "t"
planners = ["ci", "cn"]
seeds = 3
initial_context = [0.0, 0.4]
[[worlds]]
preset = "dead_end"
[[worlds]]
name = "court"
start = [5.05, 15.34]
goal = [20.51, 5.01]
family = "courtyard"
[worlds.map]
file = "shared:movingai/Berlin_0_1024.map"
resolution_m = 0.2
crop = [368, 621, 128, 102]
"""


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "study.toml"
    path.write_text(text)
    return path


def test_parse_and_expand(tmp_path):
    config = load_sweep_config(write(tmp_path, BASE))
    assert config.seeds == [0, 1, 2]
    court = config.worlds[1]
    assert court.map.crop == (368, 621, 128, 102) and court.map.resolution_m == 0.2
    assert court.family == "courtyard" and court.source == config.source
    specs = plan_episodes(config, check=False)
    assert len(specs) == 2 * 2 * 3 * 2  # worlds x planners x seeds x fractions
    keys = [s.key for s in specs]
    assert len(set(keys)) == len(keys)
    # keys are stable across parses (resume depends on it) and change with the world definition
    again = plan_episodes(load_sweep_config(write(tmp_path, BASE)), check=False)
    assert [s.key for s in again] == keys
    moved = plan_episodes(
        load_sweep_config(write(tmp_path, BASE.replace("5.05", "5.25"))), check=False
    )
    assert moved[-1].key != keys[-1] and moved[0].key == keys[0]


@pytest.mark.parametrize(
    ("edit", "needle"),
    [
        (('planners = ["ci", "cn"]', "planners = []"), "'planners' is empty"),
        (("seeds = 3", "seeds = []"), "'seeds' is empty"),
        (("seeds = 3", 'seeds = "3"'), "field 'seeds'"),
        (("initial_context = [0.0, 0.4]", "initial_context = [1.5]"), "initial_context"),
        (('name = "t"', 'name = "t"\nworkers = 2'), "unknown field(s) ['workers']"),
        (
            ('preset = "dead_end"', 'preset = "dead_end"\nstart = [0, 0]'),
            "worlds[0]: field(s) ['start'] cannot be set beside 'preset'",
        ),
        (("resolution_m = 0.2", "resolution_m = -1"), "'worlds[1].map.resolution_m' = -1"),
        (("crop = [368, 621, 128, 102]", "crop = [368, 621]"), "'worlds[1].map.crop'"),
        (("start = [5.05, 15.34]", 'start = "5,15"'), "'worlds[1].start' = '5,15'"),
        (('family = "courtyard"', 'colour = "red"'), "unknown field(s) in [worlds[1]] ['colour']"),
        (("[worlds.map]", "[worlds.mapp]"), "unknown field(s) in [worlds[1]] ['mapp']"),
        (('preset = "dead_end"', "preset = 3"), "'worlds[0].preset' = 3: must be a string"),
        (('preset = "dead_end"', 'preset = "no_such_world"'), "worlds[0].preset: unknown world"),
        (('preset = "dead_end"', 'preset = "zz_*"'), "matches no world preset"),
        (('name = "court"\n', 'name = "dead_end"\n'), "duplicate world name"),
    ],
)
def test_bad_fields_name_file_and_field(tmp_path, edit, needle):
    path = write(tmp_path, BASE.replace(*edit))
    with pytest.raises(ConfigError) as info:
        load_sweep_config(path)
    assert needle in str(info.value)
    assert str(path) in str(info.value)


def test_empty_worlds_and_bad_toml(tmp_path):
    with pytest.raises(ConfigError, match="worlds"):
        parse_sweep_config({"planners": ["cn"], "worlds": []}, "x.toml")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_sweep_config(write(tmp_path, "planners = ["))
    with pytest.raises(ConfigError, match="unknown study 'nope'"):
        load_sweep_config("nope")


def test_shipped_studies_parse():
    assert {"dead_ends", "initial_context", "smoke"} <= set(list_studies())
    dead = load_sweep_config("dead_ends")
    assert set(dead.planners) == {"ci", "cn", "cg", "cg_truth", "oracle"}
    courts = [w for w in dead.worlds if w.family == "courtyard"]
    assert len(courts) >= 6  # + the dead_end* presets: >= 10 maps
    # the courtyards are cut at the Berlin family scale (0.1 m/cell, world/scales.py)
    assert all(w.map.file and w.map.resolution_m is None for w in courts)
    ic = load_sweep_config("initial_context")
    assert ic.initial_context == [0.0, 0.2, 0.4, 0.6, 0.8] and ic.planners == ["cn", "cg"]


def test_registry_checks_fail_before_flights(tmp_path):
    """An unbuildable world / unknown planner / sensor are caught by plan_episodes, naming them."""
    text = BASE.split("[[worlds]]\nname")[0]  # the preset world only
    cases = [
        (BASE.replace("[368, 621, 128, 102]", "[1000, 621, 128, 102]"), "world 'court'"),
        (text.replace('"cn"]', '"no_such_planner"]'), "planners[1]: unknown planner preset"),
        (text.replace('name = "t"', 'name = "t"\nsensor = "sonar"'), "field 'sensor'"),
        (  # loads as a planner file; its provider (and predictor) options fail when built
            text.replace('"cn"]', f'"{cg_variant(tmp_path, k=1.5)}"]'),
            "'provider_options.k' = 1.5",
        ),
        (
            text.replace('"cn"]', f'"{cg_variant(tmp_path, predictor_options={"steps": 0})}"]'),
            "sampler.steps' = 0",
        ),
    ]
    for body, needle in cases:
        path = write(tmp_path, body)
        with pytest.raises(ConfigError) as info:
            plan_episodes(load_sweep_config(path))
        assert needle in str(info.value) and str(path) in str(info.value)


def cg_variant(folder: Path, **options: Any) -> Path:
    """The shipped cg preset with ``options`` added to (or overriding) its [provider_options], as
    a planner file in ``folder``."""
    preset = read_toml(PLANNERS_DIR / "cg.toml")
    preset["provider_options"] = {**preset.get("provider_options", {}), **options}
    path = folder / f"cg_{len(list(folder.glob('cg_*.toml')))}.toml"
    path.write_text(_toml(preset))
    return path


def _toml(data: dict[str, Any]) -> str:
    """``data`` (scalars at the top, then tables of scalars and inline tables) as TOML."""

    def value(v: Any) -> str:
        if isinstance(v, dict):
            return "{ " + ", ".join(f"{k} = {value(x)}" for k, x in v.items()) + " }"
        return json.dumps(v)  # strings, numbers, booleans and lists are written alike

    lines = [f"{k} = {value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for name, table in data.items():
        if isinstance(table, dict):
            lines += [f"[{name}]", *(f"{k} = {value(v)}" for k, v in table.items())]
    return "\n".join(lines) + "\n"


def test_glob_expands_dead_end_presets(tmp_path):
    from cgsim.world.presets import preset_names

    config = load_sweep_config(
        write(
            tmp_path,
            BASE.split("[[worlds]]\nname")[0].replace(
                'preset = "dead_end"', 'preset = "dead_end*"'
            ),
        )
    )
    specs = plan_episodes(config, check=False)
    names = sorted({s.world.name for s in specs})
    assert names == sorted(n for n in preset_names() if n.startswith("dead_end"))
    assert len(names) >= 2


def test_preset_entries_are_world_specs_with_overrides(tmp_path):
    """A preset entry is the preset's own spec (the same schema), its overrides applied; a glob
    does not repeat a preset named explicitly; the study's time limit fills in the rest."""
    from cgsim.world.presets import world_spec

    body = BASE.split("[[worlds]]\nname")[0].replace(
        'preset = "dead_end"', 'preset = "dead_end"\nfamily = "trap"\ntime_limit_s = 99'
    )
    body = body.replace('name = "t"', 'name = "t"\ntime_limit_s = 50')
    body += '[[worlds]]\npreset = "dead_end*"\n'
    config = load_sweep_config(write(tmp_path, body))
    first = config.worlds[0]
    assert first.family == "trap" and first.time_limit_s == 99
    assert first.map == world_spec("dead_end").map
    assert [w.name for w in config.worlds].count("dead_end") == 1
    assert {w.time_limit_s for w in config.worlds[1:]} == {50}


def test_every_shipped_study_plans_its_episodes():
    """Each shipped study's worlds, planners and sensor check out before any flight."""
    from cgsim.paths import shared_maps_dir
    from cgsim.world.build import build_world

    if not shared_maps_dir().exists():
        pytest.skip(f"shared maps absent ({shared_maps_dir()}): the courtyards are cut from them")
    expected = {"dead_ends_quick": 84, "initial_context_quick": 18, "smoke": 8}
    for name, n in expected.items():
        assert len(plan_episodes(load_sweep_config(name))) == n, name
    config = load_sweep_config("dead_ends_quick")
    court = next(w for w in config.worlds if w.name == "berlin_court_0")
    # a world's own time limit wins over the study's 60 s
    assert build_world(court).time_limit_s == 120
    assert build_world(court).map.resolution_m == 0.1  # Berlin's family scale
    specs = plan_episodes(config)
    assert {s.world.time_limit_s for s in specs if "court" not in s.key} == {60}
