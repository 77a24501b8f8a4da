"""Map files of every format, damaged or made up, load or fail with a CgsimError; a map that
loads also extrudes (or is refused) cleanly.

Valid small maps are written with the project's own writer, then truncated, bit-flipped or
spliced; arbitrary bytes and made-up headers (PGM, Moving AI, ROS YAML) go in too.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import pytest
from fuzz_support import ODD_NUMBERS, clean, damaged, fuzz_settings
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from cgsim.world.extrude import extrude_boxes
from cgsim.world.formats import load_map, save_map
from cgsim.world.grid import OccupancyMap

EXTENSIONS = [".png", ".pgm", ".map", ".npy", ".yaml"]
SMALL_MAPS = arrays(bool, st.tuples(st.integers(1, 12), st.integers(1, 12)))


def load_and_extrude(path: Path) -> None:
    m = load_map(path, None if path.suffix == ".yaml" else 0.2)
    extrude_boxes(m, 2.0)


def saved(folder: Path, occ: np.ndarray, ext: str) -> Path:
    path = folder / f"m{ext}"
    save_map(OccupancyMap(occ, 0.2, name="fuzz"), path)
    return path


@fuzz_settings(80)
@given(SMALL_MAPS, st.sampled_from(EXTENSIONS), st.data())
def test_damaged_map_files(occ, ext, data) -> None:
    with tempfile.TemporaryDirectory() as name:
        folder = Path(name)
        path = saved(folder, occ, ext)
        # damage the file itself, or for YAML sometimes the image it names
        target = path
        if ext == ".yaml" and data.draw(st.booleans(), label="damage the image"):
            target = next(p for p in folder.iterdir() if p.suffix != ".yaml")
        target.write_bytes(damaged(target.read_bytes(), data))
        clean(lambda: load_and_extrude(path))


@fuzz_settings(40)
@given(st.binary(max_size=300), st.sampled_from(EXTENSIONS))
def test_arbitrary_bytes_as_a_map(raw, ext) -> None:
    with tempfile.TemporaryDirectory() as name:
        path = Path(name) / f"m{ext}"
        path.write_bytes(raw)
        clean(lambda: load_and_extrude(path))


@fuzz_settings(60)
@given(
    st.sampled_from(["P2", "P5", "P1", "P6", "PX"]),
    st.sampled_from(["0", "3", "-2", "70000", "1e3", "x"]),
    st.sampled_from(["0", "4", "-1", "700"]),  # gigapixel headers: the test below
    st.sampled_from(["255", "0", "65535", "70000", "-1"]),
    st.binary(max_size=40),
)
def test_made_up_pgm_headers(magic, width, height, maxval, body) -> None:
    with tempfile.TemporaryDirectory() as name:
        path = Path(name) / "m.pgm"
        path.write_bytes(f"{magic}\n{width} {height}\n{maxval}\n".encode() + body)
        clean(lambda: load_and_extrude(path))


@pytest.mark.parametrize("magic", ["P2", "P5"])
def test_a_header_claiming_gigapixels_is_a_map_error(tmp_path, magic) -> None:
    path = tmp_path / "m.pgm"
    path.write_bytes(f"{magic}\n70000 70000\n255\n".encode())
    assert clean(lambda: load_and_extrude(path)) == "error"


@fuzz_settings(60)
@given(
    st.sampled_from(["octile", "octagonal", "", "octile extra"]),
    st.sampled_from(["0", "3", "-1", "100000", "two", "2.5"]),
    st.sampled_from(["0", "4", "-1", "100000"]),
    st.lists(st.text(alphabet=".@TWSGO\t x", max_size=6), max_size=5),
)
def test_made_up_movingai_files(kind, height, width, rows) -> None:
    text = f"type {kind}\nheight {height}\nwidth {width}\nmap\n" + "\n".join(rows)
    with tempfile.TemporaryDirectory() as name:
        path = Path(name) / "m.map"
        path.write_text(text)
        clean(lambda: load_and_extrude(path))


@fuzz_settings(60)
@given(
    st.sampled_from(["m.pgm", "missing.pgm", "", "../m.pgm", "m.yaml", "/"]),
    st.one_of(ODD_NUMBERS, st.sampled_from(["0.05", None, [0.1]])),
    st.lists(ODD_NUMBERS, max_size=4),
    st.sampled_from([0, 1, 2, "yes", None]),
    st.one_of(ODD_NUMBERS, st.just("0.65")),
    st.one_of(ODD_NUMBERS, st.just("0.196")),
    st.sampled_from(["trinary", "scale", "raw", "bogus", None]),
)
def test_made_up_ros_yaml(image, resolution, origin, negate, occ_t, free_t, mode) -> None:
    import yaml

    meta = {
        "image": image,
        "resolution": resolution,
        "origin": origin,
        "negate": negate,
        "occupied_thresh": occ_t,
        "free_thresh": free_t,
    }
    if mode is not None:
        meta["mode"] = mode
    with tempfile.TemporaryDirectory() as name:
        folder = Path(name)
        save_map(OccupancyMap(np.eye(4, dtype=bool), 0.1, name="fuzz"), folder / "m.yaml")
        (folder / "m.yaml").write_text(yaml.safe_dump(meta))
        clean(lambda: load_and_extrude(folder / "m.yaml"))
