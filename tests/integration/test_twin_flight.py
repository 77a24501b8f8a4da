"""The twin reference in flight: deciding on the posterior's samples (``cg_twin_consensus``)
turns before a closed family world's U that ``cn`` flies into, and pays for it on an open-backed
world whose arms look the same (docs/notes/cg-family-bounds.md).

Two family test worlds, seed 0: 6004 (a closed U) and 6001 (open-backed); four real flights,
a few seconds of CPU.
"""

from __future__ import annotations

import pytest

from cgsim.planning import ItbrGuidance, load_planner_config
from cgsim.planning.cg_provider import ContextGenerativeProvider
from cgsim.predict.twin import TwinPredictor
from cgsim.run.episode import EpisodeConfig, run_episode
from cgsim.world.build import build_world
from cgsim.world.families import family_world_spec
from cgsim.world.gen.dead_end_family import dead_end_family_world

pytestmark = pytest.mark.slow

CLOSED_SEED, OPEN_SEED = 6004, 6001
MARGIN_M = 2.0
"""Measured: on 6004 cg_twin_consensus 17.9 m against cn's 21.4 m; on 6001 22.2 m against 17.1."""


def _fly(seed: int, planner: str):
    world = build_world(family_world_spec(seed))
    guidance = ItbrGuidance(load_planner_config(planner))
    result = run_episode(world, guidance, EpisodeConfig(seed=0), planner_name=planner)
    return result, guidance


def test_the_posterior_saves_on_the_closed_u_and_pays_on_its_open_twin() -> None:
    assert dead_end_family_world(CLOSED_SEED).closed
    assert not dead_end_family_world(OPEN_SEED).closed
    twin_closed, guidance = _fly(CLOSED_SEED, "cg_twin_consensus")
    provider = guidance.provider
    assert isinstance(provider, ContextGenerativeProvider)
    assert isinstance(provider.predictor, TwinPredictor) and provider.reach_m == 0.0
    cn_closed, _ = _fly(CLOSED_SEED, "cn")
    twin_open, _ = _fly(OPEN_SEED, "cg_twin_consensus")
    cn_open, _ = _fly(OPEN_SEED, "cn")
    assert all(r.success for r in (twin_closed, cn_closed, twin_open, cn_open))
    assert twin_closed.path_length_m < cn_closed.path_length_m - MARGIN_M
    assert twin_open.path_length_m > cn_open.path_length_m + MARGIN_M
