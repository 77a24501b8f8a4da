"""A planner preset with odd values that still loads is flown: the flight ends (any outcome) or
fails with a CgsimError, never a traceback or a hang.

Loading is not enough: a value inside its range can still break a flight (a one-step horizon,
a tiny replan period, a huge sample count). Each example flies the `dead_end` preset for at most
3 s of simulated time, no log; the test's timeout turns a hang into a failure.
"""

from __future__ import annotations

import copy
import dataclasses
import tempfile
from pathlib import Path
from typing import Any

import pytest
from fuzz_support import clean, fuzz_settings, leaf_paths, mutated, toml_text
from hypothesis import given
from hypothesis import strategies as st

import cgsim
from cgsim.errors import CgsimError
from cgsim.planning import load_planner_config
from cgsim.tables import to_table

pytestmark = [pytest.mark.fuzz, pytest.mark.timeout(600)]

PLANNERS = ("cn", "cg")
WORLD_TIME_S = 3.0
FACTORS = st.sampled_from([0.0, 0.01, 0.1, 0.5, 0.9, 1.1, 2.0, 10.0, 100.0])


def scaled(base: dict, data: st.DataObject) -> dict:
    """``base`` with 1-3 numbers scaled (x0 .. x100; integers stay integers), or one value odd
    (:func:`mutated`): most scaled tables still load, so the flight itself is what is tried."""
    if data.draw(st.booleans(), label="odd"):
        return mutated(base, data)
    table = copy.deepcopy(base)
    numbers = [p for p in leaf_paths(table) if _is_number(_at(table, p))]
    for _ in range(data.draw(st.integers(1, 3), label="edits")):
        path = data.draw(st.sampled_from(numbers), label="path")
        parent = _at(table, path[:-1])
        old = parent[path[-1]]
        new = old * data.draw(FACTORS, label="factor")
        parent[path[-1]] = int(round(new)) if isinstance(old, int) else new
    return table


def full_table(preset: str) -> dict:
    """The preset with every default written out: the numbers a user may change."""
    table = to_table(load_planner_config(preset))
    table.pop("source")  # where it was read from, not a field of the file
    return table


def _at(table: Any, path: tuple) -> Any:
    for key in path:
        table = table[key]
    return table


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


@fuzz_settings(8)
@given(st.sampled_from(PLANNERS), st.data())
def test_odd_planner_values_fly_or_fail_cleanly(preset: str, data) -> None:
    table = scaled(full_table(preset), data)
    with tempfile.TemporaryDirectory() as name:
        folder = Path(name)
        planner = folder / f"{preset}.toml"
        planner.write_text(toml_text(table))
        try:
            load_planner_config(planner)
        except CgsimError:
            return  # the loader's own fuzz test covers this
        world = dataclasses.replace(cgsim.load_world("dead_end"), time_limit_s=WORLD_TIME_S)
        clean(lambda: cgsim.fly(world, planner=planner, seed=0, log=None))
