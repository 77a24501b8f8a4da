"""Extrusion benchmark: boxes per occupied cell on dense 256 x 256 crops of Berlin_0_1024.map,
the minimum rectangle partition against the greedy row-then-column merge, and its time."""

from __future__ import annotations

import statistics
import time
from typing import Any

import numpy as np

from cgsim.paths import shared_maps_dir
from cgsim.world.extrude import extrude_boxes
from cgsim.world.formats import load_map
from cgsim.world.ops import crop
from cgsim.world.rectangles import greedy_row_merge

BERLIN = "movingai/Berlin_0_1024.map"
CROP_CELLS = 256
N_CROPS = 4


def dense_crops(
    occupied: np.ndarray, n: int = N_CROPS, size: int = CROP_CELLS
) -> list[tuple[int, int]]:
    """The ``n`` most occupied crop corners (ix0, iy0) on a half-size stride."""
    h, w = occupied.shape
    step = size // 2
    cands = [
        (float(occupied[iy : iy + size, ix : ix + size].mean()), ix, iy)
        for iy in range(0, h - size + 1, step)
        for ix in range(0, w - size + 1, step)
    ]
    cands.sort(reverse=True)
    return [(ix, iy) for _, ix, iy in cands[:n]]


def run(repeats: int) -> dict:
    path = shared_maps_dir() / BERLIN
    if not path.is_file():
        return {"skipped": f"{path} not found (set CGSIM_SHARED_MAPS)"}
    berlin = load_map(path, 0.1)
    crops: list[dict[str, Any]] = []
    for ix, iy in dense_crops(berlin.occupied):
        m = crop(berlin, ix, iy, CROP_CELLS, CROP_CELLS)
        n_occ = int(m.occupied.sum())
        times, boxes = [], None
        for _ in range(repeats):
            t0 = time.perf_counter()
            boxes = extrude_boxes(m, 2.0)
            times.append(time.perf_counter() - t0)
        g_times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            greedy = greedy_row_merge(m.occupied)
            g_times.append(time.perf_counter() - t0)
        assert boxes is not None
        crops.append(
            {
                "crop": [ix, iy, CROP_CELLS, CROP_CELLS],
                "occupied_cells": n_occ,
                "occupied_fraction": round(n_occ / CROP_CELLS**2, 3),
                "boxes": len(boxes),
                "boxes_greedy": len(greedy),
                "boxes_per_occupied": round(len(boxes) / n_occ, 5),
                "boxes_per_occupied_greedy": round(len(greedy) / n_occ, 5),
                "boxes_ratio_vs_greedy": round(len(boxes) / len(greedy), 3),
                "extrude_time_s": round(statistics.median(times), 4),
                "greedy_time_s": round(statistics.median(g_times), 4),
            }
        )
    return {
        "map": BERLIN,
        "repeats": repeats,
        "crops": crops,
        "median_boxes_per_occupied": statistics.median(c["boxes_per_occupied"] for c in crops),
        "median_boxes_per_occupied_greedy": statistics.median(
            c["boxes_per_occupied_greedy"] for c in crops
        ),
        "median_extrude_time_s": statistics.median(c["extrude_time_s"] for c in crops),
    }
