"""Strict JSON for everything cgsim writes for users: no NaN, no Infinity, no numpy types.

Python's ``json`` writes ``NaN`` and ``Infinity`` by default, which most JSON readers (``jq``,
JavaScript, pandas with ``allow_nan`` off) reject. ``dumps`` turns every non-finite float into
``null`` and numpy scalars and arrays into plain numbers and lists, then encodes with
``allow_nan=False`` so nothing invalid can slip out.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import PurePath
from typing import Any

import numpy as np

__all__ = ["dumps", "to_strict"]


def to_strict(value: Any) -> Any:
    """``value`` with non-finite floats as None, numpy values as Python ones, tuples as lists."""
    if isinstance(value, bool | str | int) or value is None:
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, np.generic):
        return to_strict(value.item())
    if isinstance(value, np.ndarray):
        return to_strict(value.tolist())
    if isinstance(value, Mapping):
        return {_key(k): to_strict(v) for k, v in value.items()}
    if isinstance(value, list | tuple | set | frozenset):
        return [to_strict(v) for v in value]
    if isinstance(value, PurePath):
        return str(value)
    return value  # json raises TypeError on anything it cannot encode


def _key(key: Any) -> Any:
    if isinstance(key, np.generic):
        key = key.item()
    if isinstance(key, float) and not math.isfinite(key):
        return str(key)
    return key if isinstance(key, str | int | float | bool) or key is None else str(key)


def dumps(obj: Any, **kw: Any) -> str:
    """``json.dumps`` of ``to_strict(obj)`` with ``allow_nan=False`` (other keywords pass on)."""
    kw.pop("allow_nan", None)
    return json.dumps(to_strict(obj), allow_nan=False, **kw)
