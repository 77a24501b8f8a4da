"""Map readers, resampling, sensing-walk masks, configs and the split file."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from cgsim.errors import CgsimError, ConfigError
from cgsim.paths import PREDICTOR_DIR, shared_maps_dir
from cgsim.predict.config import from_dict, load_config
from cgsim.predict.dataset import cut_tiles, load_split
from cgsim.predict.masks import random_walk_context
from cgsim.predict.sources import SourceMap, load_real_map, real_map_files
from cgsim.world.grid import OccupancyMap
from cgsim.world.ops import resample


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
