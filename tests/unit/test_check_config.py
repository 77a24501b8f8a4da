"""Tolerances of `cgsim check`: the --tolerance option, a study's [check] table, their errors."""

from __future__ import annotations

import pytest

from cgsim.errors import ConfigError
from cgsim.experiments.check.config import (
    DEFAULT_TOLERANCES,
    Tolerance,
    check_settings,
    load_check_study,
    parse_tolerance_option,
)

STUDY = """name = "tiny"
planners = ["cn"]
seeds = [0]
[[worlds]]
preset = "dead_end"
"""


def test_option_reads_relative_and_absolute_tolerances() -> None:
    got = parse_tolerance_option("path_length_m=5%, spl=0.02,success_rate=0")
    assert got == {
        "path_length_m": Tolerance(0.05, relative=True),
        "spl": Tolerance(0.02),
        "success_rate": Tolerance(0.0),
    }
    assert got["path_length_m"].allowed(20.0) == pytest.approx(1.0)
    assert got["spl"].allowed(0.5) == 0.02
    assert [str(t) for t in got.values()] == ["5%", "0.02", "0"]


@pytest.mark.parametrize(
    ("text", "named"),
    [
        ("path_length_m=abc", "'abc'"),
        ("spl=-0.1", "'-0.1'"),
        ("spl=nan", "'nan'"),
        ("flight_time_s=%", "'%'"),
        ("speed=5%", "'speed'"),
        ("spl", "'spl'"),
        ("path_length_m=", "'path_length_m='"),
        (",", "','"),
    ],
)
def test_a_bad_option_names_the_value(text: str, named: str) -> None:
    with pytest.raises(ConfigError, match="--tolerance") as info:
        parse_tolerance_option(text)
    assert named in str(info.value)


def test_check_table_then_option_override_the_defaults(tmp_path) -> None:
    path = tmp_path / "study.toml"
    path.write_text(
        STUDY + '[check]\nepisode_metrics = "report"\n'
        '[check.tolerance]\npath_length_m = "10%"\nspl = 0.05\n'
    )
    config, table = load_check_study(path)
    assert config.name == "tiny" and config.planners == ["cn"]
    settings = check_settings(table, str(path), {"spl": Tolerance(0.1)})
    assert settings.tolerances["path_length_m"] == Tolerance(0.1, relative=True)
    assert settings.tolerances["spl"] == Tolerance(0.1)  # the option wins over the table
    assert settings.tolerances["flight_time_s"] == DEFAULT_TOLERANCES["flight_time_s"]
    assert not settings.episode_metrics_fail


def test_a_study_without_check_table_gets_the_defaults(tmp_path) -> None:
    path = tmp_path / "study.toml"
    path.write_text(STUDY)
    _, table = load_check_study(path)
    settings = check_settings(table, str(path))
    assert settings.tolerances == DEFAULT_TOLERANCES
    assert settings.episode_metrics_fail and settings.confidence == 0.95


@pytest.mark.parametrize(
    ("table", "named"),
    [
        ('[check.tolerance]\npath_length_m = "five"\n', "check.tolerance.path_length_m"),
        ("[check.tolerance]\nspl = -1\n", "check.tolerance.spl"),
        ("[check.tolerance]\nspl = true\n", "tolerance.spl"),
        ("[check.tolerance]\nspeed = 1\n", "speed"),
        ('[check]\nepisode_metrics = "maybe"\n', "episode_metrics"),
        ("[check]\nconfidence = 1.5\n", "confidence"),
        ("[check]\nalpha = 0.05\n", "alpha"),
    ],
)
def test_a_bad_check_table_names_file_and_field(tmp_path, table: str, named: str) -> None:
    path = tmp_path / "study.toml"
    path.write_text(STUDY + table)
    with pytest.raises(ConfigError) as info:
        config, parsed = load_check_study(path)
        check_settings(parsed, str(path))
    assert str(path) in str(info.value) and named in str(info.value)
