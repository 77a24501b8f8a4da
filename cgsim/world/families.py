"""World families: generator kinds whose worlds come with their own task, and their seed splits.

A family is a seeded distribution of worlds in the paper's sense: the predictor trains on the
``train`` seeds, is tuned on the ``val`` seeds and is tested, in flights and studies, on the
``test`` seeds only. The ranges are written down here and nowhere else;
``tests/unit/test_world_family.py`` checks that the predictor's split files and every preset and
study keep to them.
"""

from __future__ import annotations

from dataclasses import dataclass

from cgsim.errors import ConfigError
from cgsim.world.gen.dead_end_family import KIND as DEAD_END_FAMILY
from cgsim.world.gen.dead_end_family import dead_end_family_world
from cgsim.world.schema import MapSpec, WorldSpec


@dataclass(frozen=True)
class SeedSplit:
    """Disjoint seed ranges of one family."""

    train: range
    val: range
    test: range

    def __post_init__(self) -> None:
        parts = {"train": self.train, "val": self.val, "test": self.test}
        for name, seeds in parts.items():
            if seeds.step != 1 or len(seeds) == 0 or seeds.start < 0:
                raise ConfigError(f"seed split: {name} = {seeds!r}: must be a non-empty range >= 0")
        names = list(parts)
        for i, a in enumerate(names):
            for b in names[i + 1 :]:
                if max(parts[a].start, parts[b].start) < min(parts[a].stop, parts[b].stop):
                    raise ConfigError(f"seed split: {a} {parts[a]!r} overlaps {b} {parts[b]!r}")

    def part_of(self, seed: int) -> str | None:
        """'train', 'val' or 'test', or None for a seed outside the split."""
        for name in ("train", "val", "test"):
            if seed in getattr(self, name):
                return name
        return None


FAMILY_SEEDS: dict[str, SeedSplit] = {
    DEAD_END_FAMILY: SeedSplit(
        train=range(1000, 5000), val=range(5000, 5500), test=range(6000, 7000)
    ),
}
"""Seed splits by generator kind. Clear of the seeds presets use (0-7) and of the general
predictor's generated seeds (``models/predictor/split_approach.toml``: 100-249, 10000-10011)."""


@dataclass(frozen=True)
class FamilyTask:
    """What an approach flight over a family world flies: its start and goal, and where the
    straight way between them crosses the structure's mouth."""

    start_xy: tuple[float, float]  # world, m
    goal_xy: tuple[float, float]  # world, m
    mouth_along_m: float
    """Distance from the start along the straight way to the mouth."""


def family_task(kind: str, seed: int, resolution_m: float) -> FamilyTask | None:
    """The task of world ``seed`` of family ``kind`` at its default parameters (and this cell
    size); None for a kind that is not a family."""
    if kind != DEAD_END_FAMILY:
        return None
    world = dead_end_family_world(seed, resolution_m=resolution_m)
    return FamilyTask(world.start_xy, world.goal_xy, world.mouth_along_m)


def family_world_spec(seed: int, name: str = "", **params: object) -> WorldSpec:
    """A flyable :class:`WorldSpec` of the dead-end family's world ``seed``: its map with its
    own start and goal (``params`` as the generator's ``[map] params``)."""
    world = dead_end_family_world(seed, **params)
    return WorldSpec(
        start=world.start_xy,
        goal=world.goal_xy,
        map=MapSpec(generator=DEAD_END_FAMILY, seed=seed, params=dict(params)),
        name=name or f"{DEAD_END_FAMILY}_{seed}",
        family=DEAD_END_FAMILY,
        description=f"{world.variant}: {world.width_m:.1f} m wide, {world.depth_m:.1f} m deep",
    )


__all__ = [
    "DEAD_END_FAMILY",
    "FAMILY_SEEDS",
    "FamilyTask",
    "SeedSplit",
    "family_task",
    "family_world_spec",
]
