"""The real-map navigation suite: cut fair cases from the shared benchmark maps into a study TOML.

``cgsim suite make`` writes ``studies/real_maps.toml``: Moving AI city
(Berlin) and room maps as non-overlapping 12.8 m tiles at 0.1 m/cell, and whole HouseExpo plans at
their metric scale (:mod:`cgsim.world.scales`) resampled to 0.1 m/cell, one seeded start/goal pair
per tile or plan (:func:`~cgsim.experiments.case_finder.find_cases`). Half of each family is
*held out* from any tuning, chosen by file (Berlin, one file, by half: the east), marked by the
name prefix ``heldout_`` (the rest ``tune_``). ``cgsim suite make --preset-maps`` writes the PNG
maps of the hard presets ``worlds/corridor_diagonal``, ``doors_narrow`` and ``goal_near_wall``.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cgsim.experiments.case_finder import find_cases
from cgsim.paths import PREDICTOR_DIR, WORLDS_DIR, shared_maps_dir
from cgsim.predict.dataset import load_split
from cgsim.world.build import build_map
from cgsim.world.formats import save_map
from cgsim.world.grid import OccupancyMap
from cgsim.world.scales import movingai_cell_m
from cgsim.world.schema import SHARED_PREFIX, MapSpec

STUDY_PATH = Path(__file__).parent / "studies" / "real_maps.toml"
TILE_M = 12.8
CELL_M = 0.1
CLEARANCE_M = 0.3
DETOUR_MIN = 1.25
OCCUPIED_RANGE = (0.10, 0.70)
"""A tile (or plan) whose occupied fraction is outside this is mostly walls or mostly empty."""
CITY_FILE, N_CITY = "movingai/Berlin_0_1024.map", 24
ROOM_FILES: dict[str, tuple[float, bool, int]] = {
    "room-64-64-16": (0.4, True, 99),  # val split; family scale 0.2 makes 1-2 cell doors 0.2-0.4 m
    "room-32-32-4": (0.8, True, 99),  # the family scale
    "room-64-64-8": (0.8, False, 8),  # family scale 0.4: doors 0.4-0.8 m, every room shut off
}
"""Room maps: (m/cell, held out, most tiles). At the family scale (world/scales.py) the MAPF
rooms' 1-cell doors are narrower than twice the 0.3 m clearance, so no room reaches another;
64room_007 has no scale with passable doors and tiles of several rooms, and is left out."""
N_HOUSE, N_HOUSE_HELD_OUT = 30, 15
PLANNERS = ("oracle", "cn", "cg")


@dataclass(frozen=True)
class Entry:
    """One ``[[worlds]]`` entry of the study."""

    name: str
    family: str
    description: str
    map: MapSpec
    start: tuple[float, float]
    goal: tuple[float, float]


def _case(name: str, family: str, what: str, spec: MapSpec) -> Entry | None:
    """The entry of one tile or plan, or None when it is too full, too empty or has no case."""
    m = build_map(spec)
    frac = float(m.occupied.mean())
    if not OCCUPIED_RANGE[0] <= frac <= OCCUPIED_RANGE[1]:
        return None
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    cases = find_cases(m.occupied, m.resolution_m, 1, rng, CLEARANCE_M, DETOUR_MIN)
    if not cases:
        return None
    c = cases[0]
    desc = (
        f"{what}, {100 * frac:.0f} % occupied; path {c.path_m:.1f} m, detour "
        f"x{c.path_m / c.straight_m:.2f}; {'held out' if name.startswith('heldout_') else 'tune'}"
    )
    return Entry(name, family, desc, spec, c.start_xy, c.goal_xy)


def _prefix(held_out: bool) -> str:
    return "heldout_" if held_out else "tune_"


def city_entries() -> list[Entry]:
    """Berlin tiles on a fixed 128-cell grid, drawn in a seeded order; the east half held out."""
    cells = round(TILE_M / movingai_cell_m(CITY_FILE))  # type: ignore[operator]
    slots = [(ix, iy) for iy in range(0, 1024 - cells + 1, cells) for ix in range(0, 1024, cells)]
    order = np.random.default_rng(1024).permutation(len(slots))
    out: list[Entry] = []
    for held in (False, True):
        for k in order:
            ix, iy = slots[k]
            if (ix >= 512) != held or sum(
                e.name.startswith(_prefix(held)) for e in out
            ) >= N_CITY // 2:
                continue
            spec = MapSpec(
                file=SHARED_PREFIX + CITY_FILE, crop=(ix, iy, cells, cells), resample_m=CELL_M
            )
            what = f"Berlin_0_1024.map tile [{ix}, {iy}, {cells}, {cells}] cells"
            e = _case(f"{_prefix(held)}city_berlin_{ix:04d}_{iy:04d}", "city", what, spec)
            out += [e] if e else []
    return out


def room_entries() -> list[Entry]:
    """12.8 m tiles of each room map on a grid from its south-west corner, in a seeded order."""
    out: list[Entry] = []
    for stem, (cell_m, held, most) in ROOM_FILES.items():
        rel = f"{SHARED_PREFIX}movingai/{stem}.map"
        size = build_map(MapSpec(file=rel, resolution_m=cell_m)).shape
        cells = round(TILE_M / cell_m)
        slots = [
            (ix, iy)
            for iy in range(0, size[0] - cells + 1, cells)
            for ix in range(0, size[1] - cells + 1, cells)
        ]
        found: list[Entry] = []
        for k in np.random.default_rng(64).permutation(len(slots)):
            ix, iy = slots[k]
            spec = MapSpec(
                file=rel, resolution_m=cell_m, crop=(ix, iy, cells, cells), resample_m=CELL_M
            )
            e = _case(
                f"{_prefix(held)}rooms_{stem}_{ix:03d}_{iy:03d}".replace("-", "_"),
                "rooms",
                f"{stem}.map at {cell_m} m/cell, tile [{ix}, {iy}, {cells}, {cells}] cells",
                spec,
            )
            found += [e] if e and len(found) < most else []
        out += found
    return out


def house_entries() -> list[Entry]:
    """Whole plans: every val-split plan (held out) first, then train-split plans in a seeded
    order; train plans join the held-out part until it holds ``N_HOUSE_HELD_OUT``."""
    val_split = set(load_split(PREDICTOR_DIR / "split.toml").real_val)
    stems = sorted(p.stem for p in (shared_maps_dir() / "houseexpo").glob("*.png"))
    val = [s for s in stems if s in val_split]
    train = [s for s in stems if s not in val_split]
    train = [train[k] for k in np.random.default_rng(60).permutation(len(train))]
    out: list[Entry] = []
    for stem in val + train:
        if len(out) >= N_HOUSE:
            break
        held = len(out) < N_HOUSE_HELD_OUT
        tag = "val split" if stem in val_split else "train split"
        spec = MapSpec(
            file=f"{SHARED_PREFIX}houseexpo/{stem}.png", format="houseexpo", resample_m=CELL_M
        )
        what = f"HouseExpo {stem} whole plan ({tag})"
        e = _case(f"{_prefix(held)}house_{stem[:12]}", "house", what, spec)
        out += [e] if e else []
    return out


HEADER = """\
# Real-map navigation suite. GENERATED by
# `cgsim suite make`: edit cgsim/experiments/real_maps.py, not this file.
# Moving AI Berlin_0_1024 (city) and room maps (rooms) as non-overlapping 12.8 m tiles at their
# family scale (cgsim/world/scales.py; rooms below) resampled to 0.1 m/cell; HouseExpo plans
# (house) whole at their metric scale resampled to 0.1 m/cell. Crops: [ix0, iy0, width, height]
# cells of the file at its stated scale (row 0 = south); start/goal in metres in the crop.
# One case per tile or plan: start/goal >= 0.3 m from walls and the edge, a path keeping
# 0.3 m exists, and it is >= 1.25x the straight line (cgsim/experiments/case_finder.py);
# tiles {lo:.0f}-{hi:.0f} % occupied.
# HELD OUT from any tuning (names start with `heldout_`; the rest `tune_`), fixed by file:
#   city:  Berlin tiles with ix0 >= 512 (the east half; Berlin is one file, in the train split)
#   rooms: {rooms} (room-64-64-16 is in the predictor's val split)
#   house: every HouseExpo plan of the predictor's val split (models/predictor/split.toml) plus
#          the first train-split plans in the script's seeded order, to half the family:
#          {houses}
# Room maps: room-64-64-16 at 0.4 and room-64-64-8 at 0.8 m/cell, twice their family scale, whose
# 1-cell doors (0.2 / 0.4 m) would shut every room at 0.3 m clearance; 64room_007 is left out.
# Report numbers on the held-out part; tune only on `tune_` cases.
"""


def _fmt(x: float) -> str:
    return f"{x:.2f}"


def render(entries: list[Entry]) -> str:
    held_houses = sorted(
        Path(e.map.file).stem
        for e in entries
        if e.family == "house" and e.name.startswith("heldout_") and e.map.file
    )
    lines = [
        HEADER.format(
            lo=100 * OCCUPIED_RANGE[0],
            hi=100 * OCCUPIED_RANGE[1],
            rooms=", ".join(s for s, v in ROOM_FILES.items() if v[1]),
            houses=" ".join(h[:8] for h in held_houses),
        )
    ]
    counts = {f: sum(e.family == f for e in entries) for f in ("city", "rooms", "house")}
    lines += [
        'name = "real_maps"',
        f'description = "oracle / CN / CG on {len(entries)} real-map cases '
        f"({counts['city']} city tiles, {counts['rooms']} room tiles, "
        f'{counts["house"]} house plans)"',
        f"planners = [{', '.join(repr(p).replace(chr(39), chr(34)) for p in PLANNERS)}]",
        'seeds = [0]\ninitial_context = [0.0]\nsensor = "planar_360"\nlogs = false',
    ]
    for e in entries:
        m = [f'file = "{e.map.file}"']
        if e.map.format != "auto":
            m.append(f'format = "{e.map.format}"')
        if e.map.resolution_m is not None:
            m.append(f"resolution_m = {e.map.resolution_m}")
        if e.map.crop is not None:
            m.append(f"crop = [{', '.join(map(str, e.map.crop))}]")
        m.append(f"resample_m = {e.map.resample_m}")
        lines.append(
            f'\n[[worlds]]\nname = "{e.name}"\nfamily = "{e.family}"\n'
            f'description = "{e.description}"\nstart = [{_fmt(e.start[0])}, {_fmt(e.start[1])}]\n'
            f"goal = [{_fmt(e.goal[0])}, {_fmt(e.goal[1])}]\nmap = {{ {', '.join(m)} }}"
        )
    return "\n".join(lines) + "\n"


# --- the hard presets' maps (0.1 m/cell PNGs under worlds/maps/) ---------------------------------
def _seg_dist(
    px: np.ndarray, py: np.ndarray, a: tuple[float, float], b: tuple[float, float]
) -> np.ndarray:
    ax, ay, bx, by = *a, *b
    t = np.clip(
        ((px - ax) * (bx - ax) + (py - ay) * (by - ay)) / ((bx - ax) ** 2 + (by - ay) ** 2), 0, 1
    )
    return np.hypot(px - ax - t * (bx - ax), py - ay - t * (by - ay))


def preset_maps() -> dict[str, np.ndarray]:
    """(H, W) occupancy (row 0 = south, 0.1 m/cell) of each hard preset, by file stem."""
    n = 128
    py, px = (np.mgrid[0:n, 0:n] + 0.5) * CELL_M
    # corridor_diagonal: a 0.8 m corridor of straight and 45-degree legs, start first, goal last
    pts = [(1.2, 1.2), (4.0, 1.2), (8.0, 5.2), (11.4, 5.2), (11.4, 7.0), (7.0, 11.4), (2.0, 11.4)]
    d = np.min([_seg_dist(px, py, a, b) for a, b in zip(pts[:-1], pts[1:], strict=True)], axis=0)
    corridor = d >= 0.4
    # doors_narrow: 3 x 3 rooms, 0.2 m walls, 0.8 m doors on a staircase route
    rooms = np.zeros((n, n), bool)
    for w0 in (4.2, 8.5):
        rooms |= (px >= w0) & (px < w0 + 0.2)
        rooms |= (py >= w0) & (py < w0 + 0.2)
    for (x0, x1), (y0, y1) in (
        ((4.2, 4.4), (2.5, 3.3)),
        ((5.5, 6.3), (4.2, 4.4)),
        ((8.5, 8.7), (6.0, 6.8)),
        ((10.0, 10.8), (8.5, 8.7)),
        ((1.0, 1.8), (4.2, 4.4)),
    ):
        rooms &= ~((px >= x0) & (px < x1) & (py >= y0) & (py < y1))
    # goal_near_wall: a partition wall x in [6.0, 6.2), y < 8.0; the goal stands 0.3 m east of it
    near = (px >= 6.0) & (px < 6.2) & (py < 8.0)
    return {"corridor_diagonal": corridor, "doors_narrow": rooms, "goal_near_wall": near}


def write_preset_maps(folder: Path = WORLDS_DIR / "maps") -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for stem, occ in preset_maps().items():
        save_map(OccupancyMap(occ, CELL_M, name=stem), folder / f"{stem}.png")
        out.append(folder / f"{stem}.png")
    return out


def write_suite(out: Path = STUDY_PATH) -> int:
    """Cut every family's cases and write the study to ``out``; returns the number of cases."""
    entries = city_entries() + room_entries() + house_entries()
    out.write_text(render(entries))
    return len(entries)
