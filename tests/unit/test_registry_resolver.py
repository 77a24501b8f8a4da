"""One way in: the name-or-path resolver of presets, planners and studies, and the registries of
providers, predictors and generators."""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

from cgsim.errors import ConfigError
from cgsim.paths import PLANNER_PRESETS, STUDIES, WORLD_PRESETS, PresetFolder, is_path_reference
from cgsim.planning.config import BetaMode, ItbrConfig, LookOdds, load_planner_config
from cgsim.planning.providers import PROVIDERS, make_provider
from cgsim.predict.registry import PREDICTORS, predictor_names, reference_names
from cgsim.registry import Registry
from cgsim.tables import read_toml
from cgsim.world.generators import GENERATOR_KINDS, GENERATORS

PACKAGE = Path(__file__).parents[2] / "cgsim"


def test_registry_registers_looks_up_and_names_the_known() -> None:
    things: Registry[int] = Registry("thing")
    things.register("one", 1)
    things.register("two", 2)
    assert things.get("two") == 2 and things.names() == ["one", "two"] and "one" in things
    with pytest.raises(
        ConfigError, match=r"^here: unknown thing 'three'; known: \['one', 'two'\]$"
    ):
        things.get("three", "here")
    with pytest.raises(ConfigError, match="unknown thing 'a:b'"):
        things.get("a:b")  # no import paths unless the registry takes them


def test_registry_imports_paths_and_plugins_when_asked(tmp_path, monkeypatch) -> None:
    paths: Registry[object] = Registry("factory", import_paths=True)
    assert paths.get("cgsim.paths:is_path_reference") is is_path_reference
    with pytest.raises(ConfigError, match="factory 'cgsim.paths:nope' cannot be imported"):
        paths.get("cgsim.paths:nope")
    # a plugin module registers its own entries, imported at the first lookup only
    (tmp_path / "reg_home.py").write_text(
        "from cgsim.registry import Registry\n"
        "THINGS = Registry('thing', plugins=('reg_plugin',))\n"
        "THINGS.register('early', 1)\n"
    )
    (tmp_path / "reg_plugin.py").write_text(
        "from reg_home import THINGS\nTHINGS.register('late', 2)\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    import reg_home

    assert reg_home.THINGS.get("early") == 1 and "reg_plugin" not in sys.modules
    assert reg_home.THINGS.get("late") == 2 and reg_home.THINGS.names() == ["early", "late"]


def test_the_cg_provider_is_registered_by_name() -> None:
    from cgsim.planning.cg_provider import ContextGenerativeProvider, make_cg_provider

    assert PROVIDERS.get("cg") is make_cg_provider
    assert {"ci", "cn", "oracle", "cg"} <= set(PROVIDERS.names())
    for name in ("cg", "cg_truth"):
        assert load_planner_config(name).provider == "cg"
    truth = load_planner_config("cg_truth")
    provider = make_provider(truth.provider, truth.provider_options, truth.source)
    assert isinstance(provider, ContextGenerativeProvider)
    # an import path still names a provider of one's own
    assert PROVIDERS.get("cgsim.planning.cg_provider:make_cg_provider") is make_cg_provider


def test_predictors_and_generators_share_the_style() -> None:
    assert predictor_names() == ["unknown_as_free", "base_rate", "nearest", "diffusion"]
    assert reference_names() == ["truth", "completion", "twin"]
    with pytest.raises(ConfigError, match=r"unknown predictor 'oracle'; known: \["):
        PREDICTORS.get("oracle")
    assert tuple(GENERATORS.names()) == GENERATOR_KINDS and "dead_end_family" in GENERATOR_KINDS
    with pytest.raises(ConfigError, match="unknown generator kind 'maze'"):
        GENERATORS.get("maze")


@pytest.mark.parametrize(
    ("reference", "is_path"),
    [("cn", False), ("cn.toml", True), ("sub/cn", True), ("sub\\cn", True), (Path("cn"), False)],
)
def test_a_reference_is_a_path_by_its_spelling(reference, is_path) -> None:
    assert is_path_reference(reference) is is_path


def test_one_resolver_for_worlds_planners_and_studies(tmp_path, monkeypatch) -> None:
    for folder, name in ((WORLD_PRESETS, "dead_end"), (PLANNER_PRESETS, "cn"), (STUDIES, "smoke")):
        assert folder.resolve(name) == folder.folder / f"{name}.toml"
        assert name in folder.names() and folder.names() == sorted(folder.names())
        with pytest.raises(ConfigError) as err:
            folder.resolve("no_such_thing")
        message = str(err.value)
        assert message.startswith(f"unknown {folder.what} 'no_such_thing'; known: [")
        assert name in message and "(or give a .toml path)" in message
    # a path is taken as given, a relative one beside `relative_to` first
    (tmp_path / "mine.toml").write_text("")
    monkeypatch.chdir(tmp_path)
    assert STUDIES.resolve("elsewhere/mine.toml") == Path("elsewhere/mine.toml")
    assert STUDIES.resolve("mine.toml", relative_to=tmp_path) == tmp_path / "mine.toml"
    # a name that is no packaged file but an existing file (no suffix) is that file
    (tmp_path / "plain").write_text("")
    assert PresetFolder("study", STUDIES.folder).resolve("plain") == Path("plain")


def test_presets_state_only_what_differs_from_the_defaults() -> None:
    """Every stated value differs from its default, under [provider_options] too."""
    from cgsim.planning.cg_provider import CgProviderConfig

    defaults = ItbrConfig().to_dict(every_table=True)
    cg_defaults = CgProviderConfig().__dict__
    for name in PLANNER_PRESETS.names():
        raw = read_toml(PLANNER_PRESETS.resolve(name))
        for section, table in raw.items():
            if section == "provider_options":
                assert raw.get("provider") == "cg", name
                for key, value in table.items():
                    assert value != cg_defaults[key], (name, key)
            elif isinstance(table, dict):
                for key, value in table.items():
                    assert value != defaults[section][key], (name, section, key)


def test_modes_are_str_enums_read_from_their_strings() -> None:
    cg = load_planner_config("cg")
    assert cg.rrt.look_odds is LookOdds.RELIABILITY and cg.rrt.look_odds == "reliability"
    assert cg.sampler.beta_mode is BetaMode.ESS and f"{cg.sampler.beta_mode}" == "ess"
    assert cg.to_dict()["rrt"]["look_odds"] == "reliability"  # logged as the plain string


def test_no_module_of_experiments_is_a_script() -> None:
    """Every script is a `cgsim` subcommand: no ``if __name__ == "__main__"`` in experiments."""
    scripts = []
    for path in sorted((PACKAGE / "experiments").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.If) and "__main__" in ast.dump(node.test):
                scripts.append(path.name)
    assert scripts == []


def test_no_package_exports_a_name_of_its_own_submodule() -> None:
    """Importing ``pkg.name`` rebinds ``pkg.name`` to the submodule, so an export of that name
    (``cgsim.experiments.aggregate`` once) would point at a function or a module by chance."""
    import importlib
    import pkgutil

    clashes = []
    for init in sorted(PACKAGE.rglob("__init__.py")):
        name = ".".join(("cgsim", *init.parent.relative_to(PACKAGE).parts))
        package = importlib.import_module(name)
        submodules = {m.name for m in pkgutil.iter_modules(package.__path__)}
        clashes += [f"{name}.{n}" for n in set(getattr(package, "__all__", ())) & submodules]
    assert clashes == []
