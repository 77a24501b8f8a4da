"""What the fuzz tests share: the property (success or a CgsimError, nothing else), odd values,
mutations of a valid TOML table, and a small TOML writer for the mutated tables.

Settings keep the whole suite well under a minute: few examples, small inputs, a fixed seed
(``derandomize``) so a run is repeatable, no example database written into the checkout.
A deeper search, by hand: ``CGSIM_FUZZ_SCALE=50 pytest tests/fuzz -m ""`` runs 50x the examples
with fresh random draws (hypothesis prints the seed that reproduces a failure); ``-m ""`` keeps
the cases marked ``fuzz``, which the default run leaves out.
"""

from __future__ import annotations

import copy
import json
import math
import os
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any

from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

from cgsim.errors import CgsimError


def fuzz_settings(examples: int) -> settings:
    scale = int(os.environ.get("CGSIM_FUZZ_SCALE", "1"))
    return settings(
        max_examples=examples * max(scale, 1),
        deadline=None,
        derandomize=scale <= 1,
        database=None,
        suppress_health_check=[
            HealthCheck.too_slow,
            HealthCheck.data_too_large,
            HealthCheck.function_scoped_fixture,  # tmp folders and capsys, reset per example
        ],
    )


def clean(call: Callable[[], Any]) -> str:
    """Run ``call``: "ok" if it returns, "error" for a CgsimError (a user's mistake, said in one
    line) or argparse's exit 2; any other exception propagates and fails the example."""
    try:
        call()
    except CgsimError:
        return "error"
    except SystemExit as exc:
        if exc.code not in (0, 2):
            raise
        return "error" if exc.code else "ok"
    return "ok"


ODD_NUMBERS = st.sampled_from(
    [0, -1, 1, 2, 7, 10**6, 2**63, -(2**63) - 1, 0.0, -0.0, 1e-9, 0.05, 0.5, 1.5, 3.0, 24.0]
    + [1e9, 1e308, -1e308, math.nan, math.inf, -math.inf]
)
SCALARS = st.one_of(
    ODD_NUMBERS,
    st.integers(-1000, 1000),
    st.floats(-100, 100),
    st.booleans(),
    st.text(max_size=8),
    st.sampled_from(["", "cn", "dead_end", "auto", "fixed", "shared:nothing.map", "x.png"]),
)
VALUES = st.one_of(
    SCALARS,
    st.lists(SCALARS, max_size=4),
    st.dictionaries(st.sampled_from(["a", "seed", "size_m", "x"]), SCALARS, max_size=2),
)


NUMBERS = st.one_of(ODD_NUMBERS, st.integers(-5, 100), st.floats(-50, 50))


def like(value: Any) -> st.SearchStrategy:
    """Odd values of the same kind as ``value`` (they get past the type checks, deeper in)."""
    if isinstance(value, bool):
        return st.booleans()
    if isinstance(value, int | float):
        return NUMBERS
    if isinstance(value, list) and all(isinstance(v, int | float) for v in value):
        n = len(value)
        return st.lists(NUMBERS, min_size=max(n - 1, 0), max_size=n + 1)
    return VALUES


def leaf_paths(value: Any, prefix: tuple = ()) -> list[tuple]:
    """Every key path (tuple of keys and list indices) inside a parsed TOML table."""
    paths = [prefix] if prefix else []
    if isinstance(value, dict):
        for key, item in value.items():
            paths += leaf_paths(item, (*prefix, key))
    elif isinstance(value, list):
        for i, item in enumerate(value):
            paths += leaf_paths(item, (*prefix, i)) if isinstance(item, dict) else [(*prefix, i)]
    return paths


def mutated(base: dict, data: st.DataObject) -> dict:
    """``base`` with 1-3 values replaced by odd ones (mostly of the same kind), removed, or an
    unknown key added."""
    table = copy.deepcopy(base)
    paths = leaf_paths(table)
    for _ in range(data.draw(st.integers(1, 3), label="edits")):
        path = data.draw(st.sampled_from(paths), label="path")
        op = data.draw(st.sampled_from(["like", "like", "like", "any", "delete", "add"]))
        parent = table
        try:
            for key in path[:-1]:
                parent = parent[key]
            last = path[-1]
            if op == "delete" and isinstance(parent, dict):
                parent.pop(last, None)
            elif op == "add" and isinstance(parent, dict):
                parent[data.draw(st.sampled_from(["bogus", "seed", "params"]))] = data.draw(VALUES)
            elif isinstance(parent, dict | list):
                old = parent[last]
                parent[last] = data.draw(like(old) if op == "like" else VALUES, label="value")
        except (KeyError, IndexError, TypeError):
            pass  # an earlier edit removed or replaced the way there
        paths = leaf_paths(table) or paths
    return table


def read_table(path: Path) -> dict:
    return tomllib.loads(path.read_text())


def _scalar(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, list):
        return "[" + ", ".join(_scalar(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{json.dumps(str(k))} = {_scalar(x)}" for k, x in v.items()) + " }"
    raise TypeError(type(v))


def toml_text(table: dict) -> str:
    """TOML for a parsed table: top-level values, then [tables] and [[arrays of tables]]."""
    lines, tables, arrays = [], [], []
    for key, value in table.items():
        name = json.dumps(str(key))
        if isinstance(value, dict):
            tables.append((name, value))
        elif isinstance(value, list) and value and all(isinstance(x, dict) for x in value):
            arrays.append((name, value))
        else:
            lines.append(f"{name} = {_scalar(value)}")
    for name, value in tables:
        lines.append(f"[{name}]")
        lines += [f"{json.dumps(str(k))} = {_scalar(v)}" for k, v in value.items()]
    for name, items in arrays:
        for item in items:
            lines.append(f"[[{name}]]")
            lines += [f"{json.dumps(str(k))} = {_scalar(v)}" for k, v in item.items()]
    return "\n".join(lines) + "\n"


def damaged(data: bytes, draw: st.DataObject) -> bytes:
    """``data`` truncated, with bytes flipped, or with junk spliced in."""
    kind = draw.draw(st.sampled_from(["truncate", "flip", "splice"]), label="damage")
    if kind == "truncate":
        return data[: draw.draw(st.integers(0, max(len(data) - 1, 0)))]
    out = bytearray(data)
    if kind == "flip":
        for _ in range(draw.draw(st.integers(1, 16))):
            i = draw.draw(st.integers(0, max(len(out) - 1, 0)))
            if out:
                out[i] ^= draw.draw(st.integers(1, 255))
        return bytes(out)
    i = draw.draw(st.integers(0, len(out)))
    return bytes(out[:i]) + draw.draw(st.binary(max_size=32)) + bytes(out[i:])
