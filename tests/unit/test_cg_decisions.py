"""The cg provider's decision options and the reach cap per model: the belief modes, the model's
reach (a checkpoint's card, a reference's everywhere), relative checkpoint paths found in the
package's data folder, the new presets resolving as stated, and the family study flying test seeds
only, each world with its own start and goal.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from cgsim.errors import ConfigError
from cgsim.experiments.config import load_sweep_config, parse_sweep_config
from cgsim.paths import DATA_DIR, STUDIES
from cgsim.planning import load_planner_config
from cgsim.planning.cg_provider import (
    BeliefMode,
    CgProviderConfig,
    checkpoint_path,
    make_cg_provider,
)
from cgsim.planning.cg_reach import model_reach_m
from cgsim.planning.consensus import ConsensusBelief
from cgsim.predict import make_predictor
from cgsim.tables import from_table
from cgsim.world.families import DEAD_END_FAMILY, FAMILY_SEEDS, family_world_spec
from cgsim.world.gen.dead_end_family import dead_end_family_world

TEST_SEEDS = FAMILY_SEEDS[DEAD_END_FAMILY].test


def _cfg(options: dict) -> CgProviderConfig:
    """The provider config a preset's options read to (modes as their enum members)."""
    return from_table(CgProviderConfig, options, "test", "provider_options")


class _Stated:
    name = "stated"
    reach_m = 2.5

    def predict(self, context, region=None, k=4, rng=None):  # pragma: no cover - never called
        raise NotImplementedError


def test_belief_modes_are_a_str_enum_and_consensus_builds_its_belief() -> None:
    assert _cfg({"belief": "consensus"}).belief is BeliefMode.CONSENSUS
    assert CgProviderConfig().belief == "fused" and _cfg({}).belief is BeliefMode.FUSED
    with pytest.raises(ConfigError, match="provider_options.belief"):
        make_cg_provider(belief="mean")
    provider = make_cg_provider(predictor="nearest", belief="consensus")
    assert isinstance(provider._new_belief((8, 8)), ConsensusBelief)


def test_the_reach_is_the_models_unless_the_preset_states_one() -> None:
    assert model_reach_m(make_predictor("truth")) == 0.0  # a reference: everywhere
    assert model_reach_m(make_predictor("nearest")) == 0.0  # a baseline: as before
    assert model_reach_m(_Stated()) == 2.5  # a learned model: its own
    assert make_cg_provider(predictor="truth").reach_m == 0.0
    assert make_cg_provider(predictor="truth", predicted_reach_m=1.5).reach_m == 1.5


def test_a_checkpoint_card_states_its_reach(tmp_path: Path) -> None:
    from cgsim.predict.diffusion import DEFAULT_REACH_M, card_reach_m

    ckpt = tmp_path / "model.pt"
    assert card_reach_m(ckpt) == DEFAULT_REACH_M == 1.0  # no card: the shipped model's
    (tmp_path / "model.card.toml").write_text("reach_m = 3.0\n")
    assert card_reach_m(ckpt) == 3.0
    (tmp_path / "model.card.toml").write_text("reach_m = -1\n")
    with pytest.raises(ConfigError, match="reach_m"):
        card_reach_m(ckpt)


def test_a_loaded_model_carries_its_cards_reach(tmp_path: Path) -> None:
    import shutil

    assert model_reach_m(make_predictor("diffusion")) == 1.0  # the shipped model: cg.toml's
    assert make_cg_provider().reach_m == 1.0
    ckpt = tmp_path / "model.pt"
    shutil.copyfile(checkpoint_path("models/predictor/predictor.pt"), ckpt)
    (tmp_path / "model.card.toml").write_text("reach_m = 0.0\n")
    assert model_reach_m(make_predictor("diffusion", path=ckpt)) == 0.0
    assert model_reach_m(make_predictor("diffusion", path=ckpt, reach_m=2.0)) == 2.0
    assert make_cg_provider(predictor_options={"path": str(ckpt)}).reach_m == 0.0


def test_relative_checkpoint_paths_name_the_package_data_folder(tmp_path: Path) -> None:
    shipped = "models/predictor/predictor.pt"
    assert checkpoint_path(shipped) == DATA_DIR / shipped and checkpoint_path(shipped).is_file()
    assert checkpoint_path(tmp_path / "x.pt") == tmp_path / "x.pt"  # absolute: as given
    assert checkpoint_path("logs/none.pt") == Path("logs/none.pt")  # not packaged: as given


def test_the_shipped_presets_resolve_as_before_and_the_new_ones_as_stated() -> None:
    opts = {n: load_planner_config(n).provider_options for n in ("cg", "cg_truth")}
    assert _cfg(opts["cg"]).predicted_reach_m == 1.0
    assert make_cg_provider(**opts["cg_truth"]).reach_m == 0.0
    consensus = _cfg(load_planner_config("cg_consensus").provider_options)
    assert consensus.belief is BeliefMode.CONSENSUS and consensus.predicted_reach_m is None
    assert consensus.predictor_options == {"steps": 4}
    sample = _cfg(load_planner_config("cg_sample").provider_options)
    assert sample.belief is BeliefMode.SAMPLE and sample.k == 1
    for name in ("cg_family", "cg_family_consensus"):
        cfg = _cfg(load_planner_config(name).provider_options)
        path = cfg.predictor_options["path"]
        assert path == "models/predictor/predictor_family.pt" and cfg.predicted_reach_m is None
        # found in the package's data folder once the checkpoint is there
        assert checkpoint_path(path) == DATA_DIR / path or not (DATA_DIR / path).is_file()


def test_the_family_study_flies_test_seeds_with_each_worlds_own_task() -> None:
    study = load_sweep_config("dead_ends_family")
    assert len(study.worlds) >= 40 and len(study.seeds) >= 3
    assert {
        "cn",
        "cg",
        "cg_consensus",
        "cg_family_consensus",
        "cg_sample",
        "cg_twin",
        "oracle",
    } <= set(study.planners)
    for spec in study.worlds:
        assert spec.map.generator == DEAD_END_FAMILY and spec.map.seed in TEST_SEEDS
        own = family_world_spec(spec.map.seed)
        assert (spec.start, spec.goal) == (own.start, own.goal)
        closed = dead_end_family_world(spec.map.seed).closed
        assert spec.family == f"{DEAD_END_FAMILY}_{'closed' if closed else 'open'}"
    assert {s.family for s in study.worlds} == {
        f"{DEAD_END_FAMILY}_closed",
        f"{DEAD_END_FAMILY}_open",
    }
    assert len(load_sweep_config("dead_ends_family_quick").worlds) == 6


def test_every_study_flies_family_worlds_of_test_seeds_only() -> None:
    for name in STUDIES.names():
        for spec in load_sweep_config(name).worlds:
            if spec.map.generator == DEAD_END_FAMILY:
                assert spec.map.seed in TEST_SEEDS, (name, spec.name)
    train = FAMILY_SEEDS[DEAD_END_FAMILY].train.start
    raw = {"planners": ["cn"], "worlds": [{"family": DEAD_END_FAMILY, "first_seed": train}]}
    with pytest.raises(ConfigError, match="test seeds only"):
        parse_sweep_config(raw, "study.toml")
    last = {"family": DEAD_END_FAMILY, "first_seed": TEST_SEEDS[-1], "count": 2}
    with pytest.raises(ConfigError, match="test seeds only"):
        parse_sweep_config({"planners": ["cn"], "worlds": [last]}, "study.toml")
