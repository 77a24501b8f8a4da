"""Map file formats: round trips, row order, thresholds and clear errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from cgsim.errors import MapFormatError
from cgsim.paths import shared_maps_dir
from cgsim.world.formats import load_houseexpo_png, load_map, save_map
from cgsim.world.generators import generate
from cgsim.world.grid import OccupancyMap

MAPS = shared_maps_dir()


def corner_map() -> OccupancyMap:
    """3 x 4 cells with only the south-west cell (ix=0, iy=0) and the east column occupied."""
    occ = np.zeros((3, 4), dtype=bool)
    occ[0, 0] = True
    occ[:, 3] = True
    return OccupancyMap(occ, 0.25, origin_xy=(1.5, -2.0), name="corner")


@pytest.mark.parametrize("ext", ["yaml", "map", "png", "pgm", "npy"])
def test_round_trip(tmp_path: Path, ext: str) -> None:
    m = generate("street_blocks", 2)
    save_map(m, tmp_path / f"m.{ext}")
    back = load_map(tmp_path / f"m.{ext}")
    assert np.array_equal(back.occupied, m.occupied)
    assert back.resolution_m == pytest.approx(0.2)


def test_yaml_keeps_resolution_and_origin(tmp_path: Path) -> None:
    save_map(corner_map(), tmp_path / "c.yaml")
    back = load_map(tmp_path / "c.yaml")
    assert back.resolution_m == 0.25 and back.origin_xy == (1.5, -2.0)
    assert np.array_equal(back.occupied, corner_map().occupied)
    assert load_map(tmp_path / "c.yaml", resolution_m=0.5).resolution_m == 0.5


def test_file_row_order_is_north_first(tmp_path: Path) -> None:
    save_map(corner_map(), tmp_path / "c.map")
    rows = (tmp_path / "c.map").read_text().splitlines()[4:]
    assert rows == ["...@", "...@", "@..@"]  # last file row = south
    save_map(corner_map(), tmp_path / "c.png")
    px = np.asarray(Image.open(tmp_path / "c.png"))
    assert px[2, 0] == 0 and px[0, 0] == 255  # bottom-left pixel dark


def test_movingai_crlf_and_all_characters(tmp_path: Path) -> None:
    text = "type octile\r\nheight 2\r\nwidth 7\r\nmap\r\n.GS@TOW\r\n@@@....\r\n"
    (tmp_path / "a.map").write_bytes(text.encode())
    m = load_map(tmp_path / "a.map", resolution_m=0.5)
    assert m.occupied.tolist() == [[True, True, True, False, False, False, False],
                                   [False, False, False, True, True, True, True]]  # fmt: skip
    assert m.resolution_m == 0.5


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("type octile\nheight 3\nwidth 2\nmap\n..\n..\n", "height 3 but the file has 2 map rows"),
        ("type octile\nheight 2\nwidth 3\nmap\n...\n..\n", "line 6: row has 2 characters"),
        ("type octile\nheight x\nwidth 2\nmap\n..\n", "height must be an integer"),
        ("kind octile\nheight 1\nwidth 2\nmap\n..\n", "line 1: expected 'type octile'"),
        ("type octile\nheight 1\nwidth 2\nmop\n..\n", "line 4: expected 'map'"),
        (
            "type octile\nheight 1\nwidth 2\nmap\n.X\n",
            "line 5, column 2: unknown map character 'X'",
        ),
        ("type octile\nheight 1\n", "truncated header"),
    ],
)
def test_movingai_errors(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "bad.map"
    path.write_text(text)
    with pytest.raises(MapFormatError, match=message) as err:
        load_map(path)
    assert "bad.map" in str(err.value)


def _ros(tmp_path: Path, pixels: np.ndarray, **meta: object) -> Path:
    Image.fromarray(pixels.astype(np.uint8)).save(tmp_path / "m.pgm")
    fields = {"image": "m.pgm", "resolution": 0.1, "origin": [0.0, 0.0, 0.0], "negate": 0,
              "occupied_thresh": 0.65, "free_thresh": 0.196}  # fmt: skip
    fields.update(meta)
    lines = [f"{k}: {v}" for k, v in fields.items() if v is not None]
    (tmp_path / "m.yaml").write_text("\n".join(lines) + "\n")
    return tmp_path / "m.yaml"


def test_ros_thresholds_negate_and_unknown(tmp_path: Path) -> None:
    px = np.array([[0, 254, 205, 100]])  # occupied, free, unknown (map_saver's 205), grey 0.61
    m = load_map(_ros(tmp_path, px))
    assert m.occupied[0].tolist() == [True, False, True, True]  # unknown and in-between block
    m = load_map(_ros(tmp_path, px, negate=1))
    assert m.occupied[0].tolist() == [False, True, True, True]
    m = load_map(_ros(tmp_path, px, occupied_thresh=0.9, free_thresh=0.7))
    assert m.occupied[0].tolist() == [True, False, False, False]


@pytest.mark.parametrize(
    ("meta", "message"),
    [
        ({"resolution": None}, r"missing field\(s\) \['resolution'\]"),
        ({"resolution": -0.1}, "'resolution' must be > 0"),
        ({"resolution": "'fine'"}, "'resolution' must be a number"),
        ({"negate": 2}, "'negate' must be 0 or 1"),
        ({"origin": "[0.0, 0.0, 0.5]"}, "yaw must be 0"),
        ({"origin": "[0.0]"}, "'origin' must be"),
        ({"origin": "[.nan, 0.0, 0.0]"}, r"'origin' must be \[x, y, yaw\] finite numbers"),
        ({"origin": "[0.0, .inf, 0.0]"}, "finite numbers"),
        ({"free_thresh": 0.9}, "free_thresh <= occupied_thresh"),
        ({"image": "missing.pgm"}, "missing.pgm"),
        ({"mode": "fancy"}, "'mode' must be one of"),
    ],
)
def test_ros_errors(tmp_path: Path, meta: dict, message: str) -> None:
    with pytest.raises(MapFormatError, match=message) as err:
        load_map(_ros(tmp_path, np.zeros((2, 2)), **meta))
    assert "m.yaml" in str(err.value)


def test_other_errors(tmp_path: Path) -> None:
    (tmp_path / "x.png").write_bytes(b"not a png at all")
    with pytest.raises(MapFormatError, match="x.png: unreadable image"):
        load_map(tmp_path / "x.png")
    # a byte spliced into the pixel chunk: PIL raises SyntaxError("broken PNG file ...")
    save_map(OccupancyMap(np.ones((3, 6), bool), 0.2), tmp_path / "b.png")
    good = (tmp_path / "b.png").read_bytes()
    (tmp_path / "b.png").write_bytes(good[:44] + b"8" + good[44:])
    with pytest.raises(MapFormatError, match="b.png: unreadable image"):
        load_map(tmp_path / "b.png", resolution_m=0.2)
    with pytest.raises(MapFormatError, match="unknown map extension '.bmpx'"):
        load_map(tmp_path / "x.bmpx")
    with pytest.raises(MapFormatError, match="no such map file"):
        load_map(tmp_path / "nothing.map")
    with pytest.raises(MapFormatError, match="resolution_m must be > 0"):
        save_map(corner_map(), tmp_path / "c.map")
        load_map(tmp_path / "c.map", resolution_m=-1.0)
    np.save(tmp_path / "v.npy", np.array([[0, 2]]))
    with pytest.raises(MapFormatError, match="values must be 0 or 1, got 2"):
        load_map(tmp_path / "v.npy")
    np.save(tmp_path / "d.npy", np.zeros(3))
    with pytest.raises(MapFormatError, match="2D array"):
        load_map(tmp_path / "d.npy")
    np.save(tmp_path / "h.npy", np.zeros((3, 3), dtype=bool))  # a damaged header: odd literal
    head = (tmp_path / "h.npy").read_bytes()
    (tmp_path / "h.npy").write_bytes(head.replace(b"(3, 3), }", b"(3, 3), |"))
    with pytest.raises(MapFormatError, match="h.npy: not a readable .npy array"):
        load_map(tmp_path / "h.npy")


def test_png_threshold_and_alpha(tmp_path: Path) -> None:
    rgba = np.zeros((1, 3, 4), dtype=np.uint8)
    rgba[0, 0] = (20, 20, 20, 255)  # dark -> occupied
    rgba[0, 1] = (200, 200, 200, 255)  # light -> free
    rgba[0, 2] = (0, 0, 0, 0)  # transparent -> free
    Image.fromarray(rgba, "RGBA").save(tmp_path / "c.png")
    assert load_map(tmp_path / "c.png").occupied[0].tolist() == [True, False, False]


def test_houseexpo_crop_synthetic(tmp_path: Path) -> None:
    img = np.full((10, 12), 128, dtype=np.uint8)
    img[2:6, 3:9] = 0
    img[3:5, 4:8] = 255  # a 4 x 2 room inside walls
    Image.fromarray(img).save(tmp_path / "h.png")
    m = load_houseexpo_png(tmp_path / "h.png", 0.05)
    assert m.shape == (4, 6)
    assert int((~m.occupied).sum()) == 8


@pytest.mark.skipif(not (MAPS / "movingai").is_dir(), reason=f"shared maps not present at {MAPS}")
def test_real_movingai_maps_load() -> None:
    files = sorted((MAPS / "movingai").glob("*.map"))
    assert len(files) >= 10
    for f in files:
        m = load_map(f)
        assert 0.01 < m.occupied_fraction < 0.9, f.name  # measured 0.031 (64room) .. 0.673
    berlin = load_map(MAPS / "movingai" / "Berlin_0_1024.map")
    assert berlin.shape == (1024, 1024)
    assert berlin.occupied_fraction == pytest.approx(0.242, abs=0.001)  # measured 0.2421


@pytest.mark.skipif(not (MAPS / "houseexpo").is_dir(), reason=f"shared maps not present at {MAPS}")
def test_real_houseexpo_crops_padding() -> None:
    f = sorted((MAPS / "houseexpo").glob("*.png"))[0]
    raw = np.asarray(Image.open(f).convert("L"))
    m = load_houseexpo_png(f, 0.05)
    assert m.shape[0] < raw.shape[0] and m.shape[1] < raw.shape[1]
    assert 0.01 < 1 - m.occupied_fraction < 0.95  # some free floor inside the plan


def test_npy_header_with_a_bytes_key_is_a_map_error(tmp_path):
    """A damaged header that parses as a dict with a bytes key (numpy then fails to sort the
    keys with a TypeError; found by the deep fuzz) names the file like any damaged .npy."""
    import io

    from cgsim.errors import MapFormatError
    from cgsim.world.formats.npy import load_npy

    buf = io.BytesIO()
    np.save(buf, np.zeros((1, 1), bool), allow_pickle=False)
    raw = buf.getvalue()
    path = tmp_path / "m.npy"
    path.write_bytes(raw[:11] + b"B" + raw[11:])  # {'descr': ...} -> {B'descr': ...}
    with pytest.raises(MapFormatError, match="m.npy: not a readable .npy array"):
        load_npy(path, 0.1)
