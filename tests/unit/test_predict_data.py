"""Map readers, resampling, sensing-walk masks, configs, the split file and the traps generator."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image
from scipy import ndimage

from cgsim.errors import CgsimError, ConfigError
from cgsim.paths import PREDICTOR_DIR, shared_maps_dir
from cgsim.predict.config import from_dict, load_config
from cgsim.predict.dataset import cut_tiles, load_split
from cgsim.predict.masks import random_walk_context
from cgsim.predict.sources import SourceMap, load_real_map, real_map_files
from cgsim.world.generators import generate
from cgsim.world.grid import OccupancyMap
from cgsim.world.ops import resample, resampled_cells, resampled_shape


def test_real_maps_are_read_by_the_world_loaders(tmp_path):
    """A Moving AI file at its family scale (rows flipped south-first); a HouseExpo render cropped
    to its plan at its metric scale; both resampled to the flying scale."""
    p = tmp_path / "room-64-64-8.map"  # 0.4 m/cell in the scale table
    p.write_text("type octile\r\nheight 2\r\nwidth 3\r\nmap\r\n@..\r\n.T.\r\n")
    src = load_real_map(p, 0.2)
    assert src.native_cell_m == 0.4 and src.family == "movingai"
    assert src.occupied.shape == (4, 6)
    assert src.occupied[::2, ::2].tolist() == [[False, True, False], [True, False, False]]
    (tmp_path / "bad.map").write_text("type octile\nheight 5\nwidth 3\nmap\n...\n")
    with pytest.raises(CgsimError, match="bad.map"):
        load_real_map(tmp_path / "bad.map", 0.2)
    img = np.full((40, 60), 128, np.uint8)
    img[10:30, 8:40] = 255
    img[10, 8:40] = 0  # top wall of the plan
    Image.fromarray(img).save(tmp_path / "h.png")
    house = load_real_map(tmp_path / "h.png", 0.2)
    assert house.family == "houseexpo" and house.native_cell_m > 0
    assert house.occupied[-1].all() and not house.occupied[0].all()  # north wall on the last row


def test_resample_keeps_thin_walls_and_sizes():
    occ = np.zeros((40, 40), bool)
    occ[:, 20] = True  # a 1-cell wall at 0.05 m/cell = 0.05 m thick
    small = resample(OccupancyMap(occ, 0.05), 0.2).occupied
    assert small.shape == (10, 10)
    assert small[:, 5].all() and small.sum() == 10
    big = resample(OccupancyMap(occ, 0.4), 0.2).occupied
    assert big.shape == (80, 80) and big[:, 40:42].all() and big.sum() == 160


def _reference_resample(occ: np.ndarray, ratio: float) -> np.ndarray:
    """The whole-map rule written plainly: a new cell is occupied if any old cell it overlaps is."""
    h, w = occ.shape
    nh, nw = resampled_shape((h, w), ratio)
    out = np.zeros((nh, nw), bool)
    for i in range(nh):
        y0 = min(max(int(np.floor(i * ratio + 1e-9)), 0), h - 1)
        y1 = min(max(int(np.ceil((i + 1) * ratio - 1e-9)), y0 + 1), h)
        for j in range(nw):
            x0 = min(max(int(np.floor(j * ratio + 1e-9)), 0), w - 1)
            x1 = min(max(int(np.ceil((j + 1) * ratio - 1e-9)), x0 + 1), w)
            out[i, j] = occ[y0:y1, x0:x1].any()
    return out


@pytest.mark.parametrize("ratio", [2.0, 4.0, 1.5, 0.7, 3.3])
def test_resampled_window_equals_the_whole_map_there(ratio):
    """A window of new cells is read from the old cells under it alone, and equals the whole
    map's resample there; the whole map follows the plain rule."""
    rng = np.random.default_rng(int(ratio * 10))
    occ = rng.random((83, 61)) < 0.05
    whole = resampled_cells(occ, ratio)
    np.testing.assert_array_equal(whole, _reference_resample(occ, ratio))
    nh, nw = whole.shape
    for _ in range(20):
        r0, c0 = rng.integers(0, nh), rng.integers(0, nw)
        rows = slice(int(r0), int(rng.integers(r0 + 1, nh + 1)))
        cols = slice(int(c0), int(rng.integers(c0 + 1, nw + 1)))
        np.testing.assert_array_equal(resampled_cells(occ, ratio, rows, cols), whole[rows, cols])
    assert resampled_cells(occ, ratio, slice(3, 3), slice(0, 5)).shape == (0, 5)


def test_walk_context_agrees_with_truth():
    rng = np.random.default_rng(0)
    occ = np.zeros((64, 64), bool)
    occ[20:44, 30:34] = True
    occ[rng.random((64, 64)) < 0.03] = True
    fractions = []
    for seed in range(5):
        ctx = random_walk_context(occ, 0.2, np.random.default_rng(seed))
        assert ctx is not None
        wrong = (ctx.occupied & ~occ) | (ctx.free & occ)
        assert wrong.mean() < 0.002  # measured 0.0
        fractions.append(ctx.known.mean())
    assert 0.05 < np.mean(fractions) < 0.95  # measured 0.53 (4 m range in a 12.8 m tile)
    assert random_walk_context(np.ones((10, 10), bool), 0.2, rng) is None


def test_cut_tiles_pads_small_maps():
    src = SourceMap("tiny", "test", np.zeros((20, 30), bool), 0.2)
    truth, ctx = cut_tiles(src, 3, 64, 0.2, np.random.default_rng(0))
    assert truth.shape == (3, 64, 64) and ctx.shape == (3, 64, 64)
    assert truth.mean() > 0.8  # the 20 x 30 map sits in solid surroundings
    assert ((ctx == 1) <= truth).all()


def test_config_unknown_keys_and_bad_values(tmp_path):
    with pytest.raises(ConfigError, match="unknown (key|field)"):
        from_dict({"train": {"stepz": 3}})
    with pytest.raises(ConfigError, match="sampler.steps"):
        from_dict({"sampler": {"steps": 60}})
    for part in ("train", "data"):  # numpy's and torch's seeds take no negative numbers
        with pytest.raises(ConfigError, match=f"{part}.seed"):
            from_dict({part: {"seed": -1}})
    p = tmp_path / "c.toml"
    p.write_text("[train]\nsteps = 7\n")
    assert load_config(p).train.steps == 7
    assert load_config(PREDICTOR_DIR / "train.toml").model.tile == 64


def test_split_is_by_file_and_covers_the_shared_maps():
    split = load_split(PREDICTOR_DIR / "split.toml")
    assert not set(split.real_train) & set(split.real_val)
    assert set(split.generated_train_seeds).isdisjoint(split.generated_val_seeds)
    files = real_map_files(shared_maps_dir())
    if not files:
        pytest.skip(f"shared maps not found at {shared_maps_dir()}")
    stems = {p.stem for p in files}
    assert stems == set(split.real_train) | set(split.real_val)


def _single_trap(seed: int, **params: object) -> tuple[np.ndarray, float, float, float]:
    """A ``traps`` map with one axis-aligned trap and no clutter: (its bounding box of cells,
    inner depth m, inner width m, mouth width m). The depth runs along the axis on which the
    interior reaches the box edge (the open side)."""
    m = generate("traps", seed, n_traps=1, n_clutter=0, free_rotation_prob=0.0, **params)
    ys, xs = np.nonzero(m.occupied)
    box = m.occupied[ys.min() : ys.max() + 1, xs.min() : xs.max() + 1]
    if (~box[0]).any() or (~box[-1]).any():  # the mouth faces south or north
        box = box.T
    if (~box[:, -1]).any():
        box = box[:, ::-1]  # mouth on the west (column 0)
    rows = np.flatnonzero((~box).any(axis=1))
    cols = np.flatnonzero((~box).any(axis=0))
    depth = (cols.max() - cols.min() + 1) * m.resolution_m
    width = (rows.max() - rows.min() + 1) * m.resolution_m
    mouth = float((~box[:, 0]).sum()) * m.resolution_m
    return box, depth, width, mouth


def test_traps_draw_dead_ends_of_varied_depth_and_width():
    """Inner depth 3-10 m and width 3-8 m, drawn per trap (measured: depths 3.6-9.6 m, widths
    4.2-7.8 m over seeds 0-9); a plain U's mouth is its full width."""
    depths, widths = [], []
    for seed in range(10):
        _, depth, width, mouth = _single_trap(seed, lip_prob=0.0, courtyard_prob=0.0)
        assert 3.0 - 0.2 <= depth <= 10.0 + 0.2 and 3.0 - 0.2 <= width <= 8.0 + 0.2
        assert mouth == pytest.approx(width)
        depths.append(depth)
        widths.append(width)
    assert np.std(depths) > 1.0 and np.std(widths) > 0.5  # measured 1.8 m, 1.4 m


def test_traps_lips_courtyards_and_rotations():
    for seed in range(6):
        _, _, width, mouth = _single_trap(seed, lip_prob=1.0, courtyard_prob=0.0)
        assert 1.6 - 0.2 <= mouth < width  # lips narrow the mouth, never below 1.6 m
        box, _, width, _ = _single_trap(seed, lip_prob=0.0, courtyard_prob=1.0)
        wall_m = (box.shape[0] * 0.2 - width) / 2
        assert 1.0 - 0.2 <= wall_m <= 3.0 + 0.2  # courtyard walls are metres thick
    angles = []
    for seed in range(8):  # orientation of the walls' principal axes, mod 90 degrees
        m = generate("traps", seed, n_traps=1, n_clutter=0, free_rotation_prob=1.0)
        ys, xs = np.nonzero(m.occupied)
        c = np.cov(np.stack([xs, ys]).astype(float))
        angles.append(np.degrees(0.5 * np.arctan2(2 * c[0, 1], c[0, 0] - c[1, 1])) % 90)
    off_axis = [min(a, 90 - a) > 3 for a in angles]
    assert sum(off_axis) >= 4  # measured 7 of 8 (2.8-45 degrees off)


def test_traps_keep_the_gaps_and_fill_the_map():
    """Several traps per map, free space connected, mouths open: a flood fill from any free
    cell reaches every interior."""
    counts = []
    for seed in (100, 101, 102):
        m = generate("traps", seed, n_clutter=0)
        labels, n = ndimage.label(m.occupied, structure=np.ones((3, 3)))
        counts.append(n)
        assert ndimage.label(~m.occupied)[1] == 1
    assert min(counts) >= 2  # measured 3 traps placed of 4 tried on each
