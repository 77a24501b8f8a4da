"""Every TOML kind, mutated or damaged, loads or fails with a CgsimError (never a traceback).

World presets, planner presets, studies and predictor training configs: the shipped files with
odd values put in, keys dropped or added, and raw damaged bytes.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from fuzz_support import clean, damaged, fuzz_settings, mutated, read_table, toml_text
from hypothesis import assume, given
from hypothesis import strategies as st

from cgsim.experiments.config import load_sweep_config, study_path
from cgsim.experiments.episodes import plan_episodes
from cgsim.paths import PLANNERS_DIR, PROJECT_DIR, WORLDS_DIR
from cgsim.planning import load_planner_config
from cgsim.predict.config import load_config
from cgsim.world.presets import load_world

WORLDS = [WORLDS_DIR / f"{n}.toml" for n in ("dead_end", "forest", "rooms", "doors_narrow")]
PLANNERS = [PLANNERS_DIR / f"{n}.toml" for n in ("cn", "cg", "ci")]
STUDY = study_path("smoke")
TRAIN = PROJECT_DIR / "models" / "predictor" / "train.toml"


def write(folder: str, name: str, text: str | bytes) -> Path:
    path = Path(folder) / name
    path.write_bytes(text.encode() if isinstance(text, str) else text)
    return path


def in_world_folder(source: Path, text: str | bytes, call) -> str:
    # a world TOML may name its map file relative to itself: keep the shipped maps in reach
    with tempfile.TemporaryDirectory() as folder:
        (Path(folder) / "maps").symlink_to(WORLDS_DIR / "maps")
        return clean(lambda: call(write(folder, source.name, text)))


@fuzz_settings(150)
@given(st.sampled_from(WORLDS), st.data())
def test_world_tomls(source: Path, data) -> None:
    text = toml_text(mutated(read_table(source), data))
    in_world_folder(source, text, load_world)


def test_an_integer_past_the_floats_is_a_clean_error(tmp_path) -> None:
    table = read_table(WORLDS[0])
    table["map"]["params"]["u_depth_m"] = 2**1100
    path = tmp_path / "w.toml"
    path.write_text(toml_text(table))
    clean(lambda: load_world(path))


@fuzz_settings(25)
@given(st.sampled_from(WORLDS), st.data())
def test_damaged_world_files(source: Path, data) -> None:
    in_world_folder(source, damaged(source.read_bytes(), data), load_world)


@fuzz_settings(150)
@given(st.sampled_from(PLANNERS), st.data())
def test_planner_tomls(source: Path, data) -> None:
    text = toml_text(mutated(read_table(source), data))
    with tempfile.TemporaryDirectory() as folder:
        clean(lambda: load_planner_config(write(folder, source.name, text)))


@fuzz_settings(25)
@given(st.sampled_from(PLANNERS), st.data())
def test_damaged_planner_files(source: Path, data) -> None:
    with tempfile.TemporaryDirectory() as folder:
        bad = damaged(source.read_bytes(), data)
        clean(lambda: load_planner_config(write(folder, source.name, bad)))


@fuzz_settings(60)
@given(st.data())
def test_study_tomls(data) -> None:
    table = mutated(read_table(STUDY), data)
    seeds = table.get("seeds")
    # a count up to the limit is valid, and planning 10,000 seeds takes long: keep it small
    assume(not (isinstance(seeds, int) and seeds > 1000))
    text = toml_text(table)

    def load_and_plan(path: Path) -> None:
        plan_episodes(load_sweep_config(path))  # builds every world, checks every planner

    with tempfile.TemporaryDirectory() as folder:
        clean(lambda: load_and_plan(write(folder, "study.toml", text)))


def test_a_huge_seed_count_is_refused(tmp_path) -> None:
    table = read_table(STUDY)
    table["seeds"] = 2**63
    path = tmp_path / "study.toml"
    path.write_text(toml_text(table))
    clean(lambda: load_sweep_config(path))


@fuzz_settings(20)
@given(st.data())
def test_damaged_study_files(data) -> None:
    with tempfile.TemporaryDirectory() as folder:
        bad = damaged(STUDY.read_bytes(), data)
        clean(lambda: load_sweep_config(write(folder, "study.toml", bad)))


@fuzz_settings(100)
@given(st.data())
def test_predictor_training_tomls(data) -> None:
    text = toml_text(mutated(read_table(TRAIN), data))
    with tempfile.TemporaryDirectory() as folder:
        clean(lambda: load_config(write(folder, "train.toml", text)))


@fuzz_settings(20)
@given(st.binary(max_size=200))
def test_arbitrary_bytes_as_any_toml(raw: bytes) -> None:
    with tempfile.TemporaryDirectory() as folder:
        path = write(folder, "x.toml", raw)
        for load in (load_world, load_planner_config, load_sweep_config, load_config):
            clean(lambda load=load: load(path))
