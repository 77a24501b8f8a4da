"""cgsim.strict_json: nothing non-finite or numpy-typed gets out, everything else round-trips."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cgsim import strict_json


def _refuse(name: str):
    raise ValueError(f"non-standard JSON constant {name}")


def strict_loads(text: str):
    """json.loads that raises on NaN, Infinity and -Infinity."""
    return json.loads(text, parse_constant=_refuse)


def _expected(value):
    """What the strict form of ``value`` should read back as."""
    if isinstance(value, float | np.floating):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.ndarray):
        return [_expected(v) for v in value.tolist()]
    if isinstance(value, dict):
        return {k: _expected(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_expected(v) for v in value]
    return value


floats = st.floats(allow_nan=True, allow_infinity=True)
scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(2**53), 2**53),
    st.text(max_size=8),
    floats,
    floats.map(np.float64),
    st.floats(allow_nan=True, allow_infinity=True, width=32).map(np.float32),
    st.integers(-1000, 1000).map(np.int64),
    st.booleans().map(np.bool_),
    st.lists(floats, max_size=4).map(lambda v: np.asarray(v, dtype=float)),
)
nested = st.recursive(
    scalars,
    lambda children: st.one_of(
        st.lists(children, max_size=4),
        st.tuples(children, children),
        st.dictionaries(st.text(max_size=6), children, max_size=4),
    ),
    max_leaves=25,
)


@settings(max_examples=300, deadline=None)
@given(st.dictionaries(st.text(max_size=6), nested, max_size=5))
def test_dumps_is_strict_and_keeps_every_finite_value(obj):
    text = strict_json.dumps(obj)
    assert strict_loads(text) == _expected(obj)


def test_examples():
    obj = {
        "a": math.nan,
        "b": [math.inf, -math.inf, 1.5],
        "c": np.float32(0.25),
        "d": np.arange(3),
        "e": np.array([[np.nan, 1.0]]),
        "f": (np.int64(7), np.bool_(True)),
    }
    assert strict_loads(strict_json.dumps(obj)) == {
        "a": None,
        "b": [None, None, 1.5],
        "c": 0.25,
        "d": [0, 1, 2],
        "e": [[None, 1.0]],
        "f": [7, True],
    }


def test_keywords_pass_on_but_allow_nan_cannot_be_turned_back_on():
    assert strict_json.dumps({"b": 1, "a": math.nan}, sort_keys=True, allow_nan=True) == (
        '{"a": null, "b": 1}'
    )
    assert strict_json.dumps([1, 2], separators=(",", ":")) == "[1,2]"


def test_an_unencodable_object_still_raises():
    with pytest.raises(TypeError):
        strict_json.dumps({"x": object()})
