"""Generators: seeded determinism, variety, minimum gaps and the dead-end geometry."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from cgsim.errors import ConfigError
from cgsim.world.gen.rooms import RoomsParams
from cgsim.world.generators import GENERATOR_KINDS, dead_end_endpoints, generate
from cgsim.world.ops import inflate


@pytest.mark.parametrize("kind", GENERATOR_KINDS)
def test_same_seed_same_map_and_seeds_differ(kind: str) -> None:
    a, b, c = generate(kind, 5), generate(kind, 5), generate(kind, 6)
    assert np.array_equal(a.occupied, b.occupied)
    assert a.resolution_m == 0.2
    assert 20.0 <= a.width_m <= 32.0 and 20.0 <= a.height_m <= 32.0
    differ = np.mean(a.occupied != c.occupied)
    assert differ > 0.02  # measured 0.08 (forest, dead_end) .. 0.28 (street_blocks)


@pytest.mark.parametrize("kind", GENERATOR_KINDS)
def test_gaps_admit_the_drone(kind: str) -> None:
    """Inflating by 0.5 m splits no free region and closes none, so no corridor, gap or door is
    narrower than 5 cells (1.0 m; a 1.2 m gap is 6 cells, of which inflation keeps the middle)."""
    for seed in range(6):
        m = generate(kind, seed)
        n_free = ndimage.label(~m.occupied)[1]
        n_inflated = ndimage.label(~inflate(m, 0.5))[1]
        assert n_inflated == n_free, f"{kind} seed {seed}: {n_free} free regions -> {n_inflated}"
        assert 0.01 < m.occupied_fraction < 0.6  # measured 0.037 (forest) .. 0.33 (street)


def test_narrow_gap_would_be_caught() -> None:
    """The gap check above can fail: a 0.8 m slot between two walls is closed by inflation."""
    m = generate("dead_end", 0, n_clutter=0)
    occ = m.occupied.copy()
    occ[:, 10] = True
    occ[:, 15] = True  # slot of 4 cells = 0.8 m between columns 10 and 15
    occ[:, 11:15] = False
    narrow = m.with_occupied(occ)
    assert ndimage.label(~inflate(narrow, 0.5))[1] != ndimage.label(~narrow.occupied)[1]


def test_dead_end_traps_the_straight_line() -> None:
    """Flying straight from the canonical start to the goal runs into the U's back wall, with
    the arms to either side of the approach: the mouth faces the start."""
    for seed in range(4):
        m = generate("dead_end", seed)
        (sx, sy), (gx, gy) = dead_end_endpoints()
        xs = np.arange(sx, gx, 0.05)
        line = np.stack([xs, np.full_like(xs, sy)], axis=1)
        hit = m.is_occupied_world(line)
        assert hit.any()
        x_hit = xs[np.argmax(hit)]
        assert 10.0 < x_hit < 18.0  # back wall near the centre, measured 14.0-15.6 m
        ys = np.arange(0, 4.5, 0.05)
        probe_x = x_hit - 0.5  # inside the U: walls north and south within 3 m + 1 m jitter
        north = m.is_occupied_world(np.stack([np.full_like(ys, probe_x), sy + ys], axis=1))
        south = m.is_occupied_world(np.stack([np.full_like(ys, probe_x), sy - ys], axis=1))
        assert north.any() and south.any()
        assert not m.is_occupied_world(np.array([[sx, sy], [gx, gy]])).any()


def test_resolution_and_size_params() -> None:
    m = generate("rooms", 1, resolution_m=0.1, size_m=20.0, size_y_m=12.0)
    assert m.shape == (120, 200)
    assert m.resolution_m == 0.1


def test_bad_kind_and_params_raise() -> None:
    with pytest.raises(ConfigError, match="unknown generator kind 'maze'"):
        generate("maze", 0)
    with pytest.raises(ConfigError, match=r"generator 'forest': unknown field\(s\) \['wdith_m'\]"):
        generate("forest", 0, wdith_m=3.0)
    with pytest.raises(ConfigError, match=r"unknown field\(s\) \['params'\]"):
        generate("forest", 0, params=7)
    with pytest.raises(ConfigError, match="field 'u_width_m' = 0.5: must be >= 1.2"):
        generate("dead_end", 0, u_width_m=0.5)
    with pytest.raises(ConfigError, match="field 'lip_m' = 2.5: leaves a mouth narrower"):
        generate("dead_end", 0, lip_m=2.5)  # a cross-field check
    with pytest.raises(ConfigError, match="field 'street_min_m' = 1.0"):
        generate("street_blocks", 0, street_min_m=1.0)
    with pytest.raises(ConfigError, match="field 'size_m' = 'big': must be a number"):
        generate("rooms", 0, size_m="big")
    with pytest.raises(ConfigError, match="field 'n_clutter' = 2.5: must be an integer"):
        generate("dead_end", 0, n_clutter=2.5)
    with pytest.raises(ConfigError, match="field 'size_m' = inf: must be a finite number"):
        generate("forest", 0, size_m=float("inf"))
    with pytest.raises(ConfigError, match=r"'u_width_m' = 1e\+308: longer than the map \(24 m"):
        generate("dead_end", 0, u_width_m=1e308)  # would overflow the cell count
    with pytest.raises(ConfigError, match="'radius_max_m' = 30.0: longer than the map"):
        generate("forest", 0, size_m=20.0, size_y_m=25.0, radius_max_m=30.0)
    with pytest.raises(ConfigError, match="seed must be an integer"):
        generate("rooms", 1.5)  # type: ignore[arg-type]


def test_params_built_in_code_are_checked() -> None:
    with pytest.raises(ConfigError, match="generator 'rooms': field 'stop_prob' = 1.5: must be <="):
        RoomsParams(stop_prob=1.5)
    assert generate("rooms", 0, size_m=24).occupied.shape == (120, 120)  # an int is a number


@pytest.mark.parametrize("radius", [0.5, 1.5, 2.5, 4.5, 8.5, 1.0, 2.3])
def test_near_cells_is_the_dilation_by_a_disc(radius: float) -> None:
    """The generators keep structures apart with a distance transform of a window: the same
    cells as a dilation by ``disk_mask`` (which costs mask x disc)."""
    from cgsim.world.gen.common import disk_mask, near_cells

    rng = np.random.default_rng(int(radius * 10))
    for density in (0.0, 0.002, 0.05):
        mask = rng.random((47, 61)) < density
        mask[5, 7] = density > 0  # edges and corners too
        expected = ndimage.binary_dilation(mask, structure=disk_mask(radius))
        np.testing.assert_array_equal(near_cells(mask, radius), expected)


def test_fine_cells_generate_without_a_disc_per_pillar() -> None:
    """Very fine cells (a mistyped resolution) make the gap a disc of hundreds of cells: the
    generator still finishes and keeps its gap (a dilation per pillar took hours here)."""
    occ = generate("forest", 0, size_m=12.0, resolution_m=0.01).occupied
    assert occ.shape == (1200, 1200) and occ.any()
    # pillars stay >= the 1.5 m gap apart: label them and compare centre distances loosely
    labels, n = ndimage.label(occ)
    assert n >= 2
    dist = ndimage.distance_transform_edt(labels != 1)
    others = labels > 1
    assert dist[others].min() * 0.01 >= 1.5 - 0.02
