"""How map grids are drawn: one palette and one height per layer, for the logs and the viewers.

The MCAP writer stores each grid cell's colour beside its value (Foxglove's 3D panel draws a
``foxglove.Grid`` with ``red``/``green``/``blue``/``alpha`` fields as is), and the viser viewers
colour the same values with the same function, so a layer looks alike in both.

Palette (RGBA, 0..255):

==============  ==================================================================
layer           colours
==============  ==================================================================
``true_map``    free: transparent; occupied: dark grey (70, 72, 80, 255)
``context``     unknown (-1): transparent; free (0): white (255, 255, 255, 90);
                occupied (1): red (200, 40, 40, 220)
probabilities   P(occupied) p from blue (0, 60, 255) to red (255, 60, 0); alpha 40 + 160 p
other floats    scaled to [min, max] of the grid, then drawn as probabilities
==============  ==================================================================
"""

from __future__ import annotations

import numpy as np

TRANSPARENT = (0, 0, 0, 0)
TRUE_OCCUPIED_RGBA = (70, 72, 80, 255)
FREE_RGBA = (255, 255, 255, 90)
OCCUPIED_RGBA = (200, 40, 40, 220)

LAYER_HEIGHT_M = {"true_map": 0.003, "context": 0.010, "predicted": 0.020}
"""Grids lie flat just above the floor, each at its own height so that none hides another."""
OTHER_LAYER_HEIGHT_M = 0.03


def layer_height_m(name: str) -> float:
    return LAYER_HEIGHT_M.get(name, OTHER_LAYER_HEIGHT_M)


def _ternary_lut(name: str) -> np.ndarray:
    """(256, 4) uint8 colours of int8 values, indexed by ``value + 128``."""
    lut = np.zeros((256, 4), dtype=np.uint8)
    if name == "true_map":
        lut[128 + 1 :] = TRUE_OCCUPIED_RGBA
    else:
        lut[128] = FREE_RGBA  # 0: observed free; < 0 (unknown) stays transparent
        lut[128 + 1 :] = OCCUPIED_RGBA
    return lut


def _probability_lut() -> np.ndarray:
    """(256, 4) uint8 colours of p = k / 255."""
    p = np.arange(256) / 255.0
    return np.column_stack(
        [np.round(255 * p), np.full(256, 60), np.round(255 * (1 - p)), np.round(40 + 160 * p)]
    ).astype(np.uint8)


_TERNARY = {name: _ternary_lut(name) for name in ("true_map", "context")}
_PROBABILITY = _probability_lut()


def probability_u8(values: np.ndarray) -> np.ndarray:
    """Probabilities in [0, 1] (NaN: 0) as uint8 round(255 p), the form the log stores."""
    p = np.clip(np.nan_to_num(np.asarray(values, dtype=float), nan=0.0), 0.0, 1.0)
    return np.rint(p * 255.0).astype(np.uint8)


def grid_rgba(name: str, values: np.ndarray) -> np.ndarray:
    """(H, W, 4) uint8 colours of a layer's values (see the module's palette).

    Integer grids are ternary (-1 unknown, 0 free, 1 occupied); float grids within [0, 1] are
    probabilities; other float grids are scaled to their own range first.
    """
    values = np.asarray(values)
    if np.issubdtype(values.dtype, np.integer) or values.dtype == bool:
        lut = _TERNARY.get(name, _TERNARY["context"])
        index = np.clip(values.astype(np.int16), -128, 127) + 128
        return lut[index]
    v = values.astype(float)
    finite = np.isfinite(v)
    if finite.any():
        lo, hi = float(v[finite].min()), float(v[finite].max())
        if lo < 0.0 or hi > 1.0:
            v = (v - lo) / (hi - lo) if hi > lo else np.zeros_like(v)
    return _PROBABILITY[probability_u8(v)]
