"""Maps too cluttered to extrude, or too large to build, are refused up front with what to do;
the partition stays exact and cheap on large maps.

The refusal needs only a linear-time lower bound on the box count, so the 1000x1000 and
2000x2000 maps here are refused in milliseconds, before the partition or a MuJoCo compile.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from PIL import Image

from cgsim.cli import main
from cgsim.errors import ConfigError, WorldError
from cgsim.paths import WORLDS_DIR, shared_maps_dir
from cgsim.world import rectangles
from cgsim.world.extrude import MAX_BOXES, check_box_budget, extrude_boxes
from cgsim.world.formats import load_map
from cgsim.world.grid import OccupancyMap
from cgsim.world.presets import load_world
from cgsim.world.rectangles import (
    greedy_row_merge,
    min_rectangle_partition,
    partition_lower_bound,
)

BERLIN = shared_maps_dir() / "movingai" / "Berlin_0_1024.map"
PNG_MAP = WORLDS_DIR / "maps" / "doors_narrow.png"


def clutter(n: int, fraction: float = 0.3, seed: int = 0) -> np.ndarray:
    occ = np.random.default_rng(seed).random((n, n)) < fraction
    occ[:20, :20] = occ[-20:, -20:] = False  # room for a start and a goal
    return occ


def assert_exact(occ: np.ndarray, cells: np.ndarray) -> None:
    count = np.zeros(occ.shape, dtype=np.int64)
    for x0, y0, x1, y1 in cells.tolist():
        count[y0:y1, x0:x1] += 1
    assert count.max(initial=0) <= 1 and np.array_equal(count == 1, occ)


@pytest.mark.parametrize("n", [1000, 2000])
def test_cluttered_large_maps_are_refused_before_the_partition(n, monkeypatch) -> None:
    def never(*args, **kwargs):
        raise AssertionError("the partition ran")

    monkeypatch.setattr("cgsim.world.extrude.min_rectangle_partition", never)
    m = OccupancyMap(clutter(n), 0.1, name=f"clutter_{n}")
    with pytest.raises(WorldError) as info:
        extrude_boxes(m, 2.0)
    text = str(info.value)
    assert f"clutter_{n}" in text and f"{n} x {n} cells" in text
    assert f"{MAX_BOXES:,}" in text and "resample" in text and "crop" in text
    at_least = int(text.split("needs at least ")[1].split(" ")[0].replace(",", ""))
    assert at_least > MAX_BOXES  # measured 166,360 (1000) and 664,299 (2000) boxes


def test_fly_refuses_a_cluttered_map_file_with_exit_2(tmp_path, capsys) -> None:
    path = tmp_path / "clutter.png"
    Image.fromarray(np.where(clutter(1000)[::-1], 0, 255).astype(np.uint8)).save(path)
    argv = ["fly", str(path), "--resolution", "0.1", "--start", "1,1", "--goal", "99,99"]
    assert main([*argv, "--no-log"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "clutter.png" in err[0] and "obstacle boxes" in err[0]


def test_the_exact_count_is_checked_when_the_bound_passes() -> None:
    m = OccupancyMap(clutter(60, 0.3, seed=1), 0.1, name="small")
    n = len(min_rectangle_partition(m.occupied))
    bound = partition_lower_bound(m.occupied)
    assert bound < n  # so a limit between them passes the bound and fails the count
    check_box_budget(m, max_boxes=bound)
    with pytest.raises(WorldError, match=f"needs {n:,} obstacle boxes"):
        extrude_boxes(m, 2.0, max_boxes=bound)
    assert len(extrude_boxes(m, 2.0, max_boxes=n)) == n


@settings(max_examples=300, deadline=None)
@given(arrays(bool, st.tuples(st.integers(1, 16), st.integers(1, 16))))
def test_lower_bound_never_exceeds_the_partition(occ: np.ndarray) -> None:
    assert partition_lower_bound(occ) <= len(min_rectangle_partition(occ))


def test_lower_bound_is_exact_on_known_shapes() -> None:
    ring = np.ones((5, 5), dtype=bool)
    ring[1:4, 1:4] = False  # 4 concave corners, 1 hole: at least 2 - 1 + 1 (needs 4)
    plus = np.zeros((3, 3), dtype=bool)
    plus[1, :] = plus[:, 1] = True  # 4 concave corners, no hole: at least 3 (needs 3)
    assert partition_lower_bound(ring) == 2 and partition_lower_bound(plus) == 3
    assert partition_lower_bound(np.zeros((3, 3), dtype=bool)) == 0
    checker = np.indices((6, 6)).sum(axis=0) % 2 == 0  # 18 separate cells
    assert partition_lower_bound(checker) == 18 == len(min_rectangle_partition(checker))


def test_chunked_crossing_search_gives_the_same_partition(monkeypatch) -> None:
    occ = clutter(120, 0.45, seed=3)
    whole = min_rectangle_partition(occ)
    monkeypatch.setattr(rectangles, "CROSSING_CHUNK", 7)  # many chunks, cut mid-chord
    chunked = min_rectangle_partition(occ)
    assert np.array_equal(whole, chunked)
    assert_exact(occ, chunked)
    assert len(chunked) <= len(greedy_row_merge(occ))


@pytest.mark.skipif(not BERLIN.is_file(), reason=f"shared map {BERLIN} not present")
def test_berlin_at_full_size_partitions_exactly() -> None:
    # scipy's maximum_bipartite_matching took ~1 min on this map's chord graph (a search that
    # revisits dead ends); the max-flow matching takes ~0.1 s and finds the same optimum
    m = load_map(BERLIN, 1.0)
    boxes = extrude_boxes(m, 2.0)
    assert_exact(m.occupied, boxes.cells)
    assert len(boxes) == 5693  # the count the scipy matching gave (same maximum)
    assert partition_lower_bound(m.occupied) <= len(boxes)


@pytest.mark.parametrize(
    ("map_table", "message"),
    [
        ('generator = "dead_end"\nparams = { size_m = 1e6 }', "size 1e+06 x 1e+06 m"),
        ('generator = "forest"\nresolution_m = 1e-6', "resolution_m = 1e-06"),
        ('generator = "rooms"\nparams = { size_m = 24.0, size_y_m = 1e9 }', "24 x 1e+09 m"),
        (f'file = "{PNG_MAP}"\nresolution_m = 0.1\nresample_m = 1e-5', "'map.resample_m'"),
    ],
)
def test_maps_too_large_to_build_are_refused_before_allocating(tmp_path, map_table, message):
    path = tmp_path / "huge.toml"
    path.write_text(f"start = [1.5, 1.5]\ngoal = [3.0, 3.0]\n[map]\n{map_table}\n")
    with pytest.raises(ConfigError, match="cells, more than 25,000,000") as info:
        load_world(path)
    assert message in str(info.value) and str(path) in str(info.value)
