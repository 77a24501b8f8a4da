"""Results rows and logs name the package's own files portably, never by a path of the machine."""

from pathlib import Path

from cgsim.experiments.config import load_sweep_config
from cgsim.experiments.episodes import plan_episodes
from cgsim.paths import PACKAGE_DIR, WORLD_PRESETS, local_source, portable_source


def test_a_packaged_world_is_recorded_relative_to_the_package_and_read_back():
    path = WORLD_PRESETS.resolve("dead_end")
    recorded = portable_source(path)
    assert recorded == "cgsim:data/worlds/dead_end.toml"
    assert Path(local_source(recorded)).read_text() == path.read_text()


def test_a_users_file_is_recorded_as_given():
    assert portable_source("studies/mine.toml") == "studies/mine.toml"
    assert portable_source("/elsewhere/mine.toml") == "/elsewhere/mine.toml"
    assert portable_source("") == "" and local_source("") == ""


def test_a_shipped_study_row_names_no_path_of_this_machine():
    episodes = plan_episodes(load_sweep_config("smoke"))
    sources = {e.to_dict()["world_source"] for e in episodes}
    assert sources and all(s.startswith("cgsim:") for s in sources), sources
    assert not any(str(PACKAGE_DIR) in s for s in sources)
