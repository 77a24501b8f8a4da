"""Route consensus in flight: with a prior that closes a U once its arms are seen (the
``completion`` reference), ``cg_consensus`` turns before a closed family world's U that ``cn``
flies into, and flies a clearly shorter path.

One family test world (seed 6004, a closed U 5.8 m from the start), seed 0; two real flights,
~10 s of CPU.
"""

from __future__ import annotations

import dataclasses

import pytest

from cgsim.planning import ItbrGuidance, load_planner_config
from cgsim.planning.cg_provider import ContextGenerativeProvider
from cgsim.planning.consensus import ConsensusBelief
from cgsim.run.episode import EpisodeConfig, run_episode
from cgsim.world.build import build_world
from cgsim.world.families import family_world_spec
from cgsim.world.gen.dead_end_family import dead_end_family_world

pytestmark = pytest.mark.slow

WORLD_SEED = 6004
MIN_SHORTER_M = 3.0
"""cg_consensus with the completion reference must fly at least this much shorter than cn
(measured 16.41 m against cn's 21.84 m, a 15.21 m shortest path: 5.43 m shorter)."""


def test_consensus_with_a_completing_prior_avoids_the_closed_u_cn_enters() -> None:
    assert dead_end_family_world(WORLD_SEED).closed
    world = build_world(family_world_spec(WORLD_SEED))
    config = load_planner_config("cg_consensus")
    config = dataclasses.replace(
        config,
        provider_options={
            **config.provider_options,
            "predictor": "completion",
            "predictor_options": {},
        },
    )
    guidance = ItbrGuidance(config)
    consensus = run_episode(world, guidance, EpisodeConfig(seed=0), planner_name="consensus")
    cn = run_episode(
        world, ItbrGuidance(load_planner_config("cn")), EpisodeConfig(seed=0), planner_name="cn"
    )
    assert consensus.success and cn.success
    provider = guidance.provider
    assert isinstance(provider, ContextGenerativeProvider) and provider.reach_m == 0.0
    assert isinstance(provider.belief, ConsensusBelief) and provider.belief.n_decisions > 0
    assert consensus.path_length_m < cn.path_length_m - MIN_SHORTER_M, (
        consensus.path_length_m,
        cn.path_length_m,
    )
