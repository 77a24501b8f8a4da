"""Route consensus on hand-made maps: a U the samples close at four depths stays closed where the
thresholded mean leaves it open; an open-backed U one sample in four closes keeps its way through;
the chosen route is never blocked by the walls it puts on the map; decisions are deterministic.

Maps of 0.2 m cells, 16 x 16 m: the drone at (2, 8) m, the goal at (14, 8) m, a U 4 m wide whose
mouth faces the drone at x = 5 m (its arms observed, as the drone sees them 3 m before the mouth),
every other cell beyond x = 5 m unknown. Pure numpy, about a second.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from cgsim.grid.fields import walled_edge_distance_m
from cgsim.grid.search import cell_path
from cgsim.planning.cg_belief import FusedBelief
from cgsim.planning.consensus import ConsensusBelief, decide
from cgsim.planning.field_cache import valid_cells
from cgsim.predict.base import Prediction
from cgsim.types import GridFrame

RES = 0.2
SHAPE = (80, 80)
FRAME = GridFrame(SHAPE, RES, (0.0, 0.0))
START = np.array([2.0, 8.0])
GOAL = np.array([14.0, 8.0])
INFLATION = 0.25
WHOLE = (slice(0, 80), slice(0, 80))
ARM_Y = (30, 50)  # rows of the arms: y = 6 m and 10 m
MOUTH_X, TIP_X = 25, 60  # columns: x = 5 m (mouth) to 12 m (the arms' far end)
INSIDE = (slice(ARM_Y[0] + 1, ARM_Y[1]), slice(MOUTH_X, TIP_X))


def _context() -> tuple[np.ndarray, np.ndarray]:
    """(known, occupied): free up to the mouth, the arms observed, the rest unknown."""
    known = np.zeros(SHAPE, bool)
    occupied = np.zeros(SHAPE, bool)
    known[:, :MOUTH_X] = True
    for row in ARM_Y:
        occupied[row, MOUTH_X:TIP_X] = True
        known[row, MOUTH_X:TIP_X] = True
    return known, occupied


def _samples(back_cols: Sequence[int | None]) -> np.ndarray:
    """(K, H, W): the context's cells, and in sample i a back wall at column back_cols[i]
    (None: open-backed)."""
    known, occupied = _context()
    samples = np.repeat(occupied[None], len(back_cols), axis=0)
    for i, col in enumerate(back_cols):
        if col is not None:
            samples[i, ARM_Y[0] : ARM_Y[1] + 1, col] = True
    return samples


def _belief(back_cols: Sequence[int | None]) -> tuple[ConsensusBelief, np.ndarray, np.ndarray]:
    known, occupied = _context()
    samples = _samples(back_cols)
    belief = ConsensusBelief(SHAPE, len(back_cols), open_fraction=0.75, move_m=1.0)
    belief.update(Prediction(samples.mean(axis=0, dtype=np.float32), samples, WHOLE), known)
    belief.decide(occupied, ~known, FRAME, INFLATION, START, GOAL)
    return belief, known, occupied


def _route(blocked: np.ndarray) -> np.ndarray:
    """The shortest path on ``blocked`` inflated as the planner's grid check inflates."""
    edge = walled_edge_distance_m(blocked, RES)[0]
    free = valid_cells(blocked, edge, FRAME, INFLATION, (START, GOAL))
    cells = cell_path(free, (40, 10), (40, 70))
    assert cells is not None
    return cells


def _enters_the_u(cells: np.ndarray) -> bool:
    rows, cols = INSIDE
    inside = (cells[:, 0] >= rows.start) & (cells[:, 0] < rows.stop)
    return bool((inside & (cells[:, 1] >= cols.start + 5) & (cells[:, 1] < cols.stop)).any())


def test_a_u_closed_at_four_depths_stays_closed_where_the_mean_leaves_it_open() -> None:
    depths = [35, 42, 49, 56]  # the back wall 2, 3.4, 4.8, 6.2 m inside the mouth
    belief, known, occupied = _belief(depths)
    d = belief.decision
    assert d is not None and d.chosen is not None
    context_route = next(c for c in d.candidates if c.source == -1)
    assert _enters_the_u(context_route.cells) and not context_route.open_in.any()
    assert d.chosen.open_in.all() and not _enters_the_u(d.chosen.cells)
    planning = occupied | (belief.obstacles() & ~known)
    assert not _enters_the_u(_route(planning))
    # all four back walls are on the map, each at the route-level odds: 4 of 4 samples block
    # the way through (per cell only 1 of 4 backs each wall)
    for col in depths:
        assert planning[ARM_Y[0] + 1 : ARM_Y[1], col].all()
        np.testing.assert_allclose(belief.agreement()[40, col], 1.0)
    # the fused per-cell mean, thresholded at 0.7, holds no back wall: its way enters the U
    fused = FusedBelief(SHAPE, threshold=0.7, fusion_weight=0.5)
    samples = _samples(depths)
    fused.update(Prediction(samples.mean(axis=0, dtype=np.float32), samples, WHOLE), known)
    assert not (fused.obstacles() & ~known).any()
    assert _enters_the_u(_route(occupied | (fused.obstacles() & ~known)))


def test_an_open_backed_u_one_sample_in_four_closes_keeps_its_way_through() -> None:
    belief, known, occupied = _belief([None, 49, None, None])
    d = belief.decision
    assert d is not None and d.chosen is not None
    assert d.chosen.source == -1 and d.chosen.open_in.tolist() == [True, False, True, True]
    assert not belief.obstacles().any()  # the one closing sample's wall is not on the map
    assert _enters_the_u(_route(occupied | belief.obstacles()))
    # two in four closing it: no longer a quorum of 3; the detour round the U is chosen
    belief, _, occupied = _belief([None, 49, 56, None])
    assert belief.decision is not None and belief.decision.chosen is not None
    assert not _enters_the_u(belief.decision.chosen.cells)
    assert not _enters_the_u(_route(occupied | belief.obstacles()))


def test_the_chosen_route_is_never_blocked_by_the_walls_it_puts_on_the_map() -> None:
    rng = np.random.default_rng(3)
    _, occupied = _context()
    checked = 0
    for _ in range(12):
        walls = np.zeros((4, *SHAPE), bool)
        for i in range(4):  # random blocks on the unknown cells, different in each sample
            for _ in range(rng.integers(3, 12)):
                y, x = rng.integers(0, 76), rng.integers(MOUTH_X, 76)
                h, w = rng.integers(1, 12, 2)
                walls[i, y : y + h, x : x + w] = True
        walls &= ~occupied[None]
        d = decide(walls, occupied, FRAME, INFLATION, START, GOAL, 0.75)
        if d.chosen is None:
            continue
        blocked = occupied | d.walls
        free = valid_cells(blocked, walled_edge_distance_m(blocked, RES)[0], FRAME, INFLATION,
                           (START, GOAL))  # fmt: skip
        assert free[d.chosen.cells[:, 0], d.chosen.cells[:, 1]].all()
        np.testing.assert_array_equal(d.walls, walls[d.chosen.open_in].any(axis=0))
        assert ((d.agreement > 0) == d.walls).all() and d.agreement.max() <= 1.0
        checked += 1
    assert checked >= 10


def test_decisions_are_deterministic_and_retaken_on_a_prediction_or_a_move() -> None:
    a, known, occupied = _belief([35, 42, None, 56])
    b, _, _ = _belief([35, 42, None, 56])
    assert a.decision is not None and b.decision is not None
    assert a.decision.chosen is not None and b.decision.chosen is not None
    np.testing.assert_array_equal(a.obstacles(), b.obstacles())
    np.testing.assert_array_equal(a.agreement(), b.agreement())
    np.testing.assert_array_equal(a.decision.chosen.cells, b.decision.chosen.cells)
    assert not a.due(START) and not a.due(START + [0.9, 0.0]) and a.due(START + [1.0, 0.0])
    samples = _samples([35, 42, None, 56])
    a.update(Prediction(samples.mean(axis=0, dtype=np.float32), samples, WHOLE), known)
    assert a.due(START)  # a new prediction
