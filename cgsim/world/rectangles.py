"""Covering a grid's occupied cells with few non-overlapping rectangles.

:func:`min_rectangle_partition` is the classical minimum partition of rectilinear polygons
(with holes) into rectangles: cut along a maximum set of non-crossing "good chords" (grid
segments joining two concave corners through the interior), found as a maximum independent set
of the chord-intersection bipartite graph (Koenig's theorem on a maximum matching), then cut
from every concave corner still unresolved until the cut meets the boundary or another cut.
Every face is then a rectangle, and the count is the minimum possible.

:func:`greedy_row_merge` is the plain baseline: runs of each row, stacked while identical.
:func:`partition_lower_bound` bounds the count from below without partitioning.
"""

from __future__ import annotations

from collections import deque

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import connected_components, maximum_flow


def greedy_row_merge(occupied: np.ndarray) -> np.ndarray:
    """Baseline cover (N, 4) int64 [ix0, iy0, ix1, iy1): row runs, stacked while the run in the
    next row has the same columns."""
    occ = np.asarray(occupied, dtype=bool)
    open_boxes: dict[tuple[int, int], int] = {}  # (ix0, ix1) -> iy0 of the box still growing
    out: list[tuple[int, int, int, int]] = []
    for iy in range(occ.shape[0]):
        runs = set(_runs_1d(occ[iy]))
        for key in [k for k in open_boxes if k not in runs]:
            out.append((key[0], open_boxes.pop(key), key[1], iy))
        for key in runs:
            open_boxes.setdefault(key, iy)
    out.extend((k[0], y0, k[1], occ.shape[0]) for k, y0 in open_boxes.items())
    return np.array(sorted(out), dtype=np.int64).reshape(-1, 4)


def _runs_1d(row: np.ndarray) -> list[tuple[int, int]]:
    """Half-open [a, b) runs of True in a 1D bool array."""
    d = np.diff(np.concatenate(([0], row.astype(np.int8), [0])))
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist(), strict=True))


def _runs_2d(a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Runs of True along axis 1 of a 2D bool array: (row, start, end) with end exclusive."""
    d = np.diff(np.pad(a.astype(np.int8), ((0, 0), (1, 1))), axis=1)
    r0, c0 = np.nonzero(d == 1)
    r1, c1 = np.nonzero(d == -1)  # row-major order pairs each start with its end
    return r0, c0, c1


CROSSING_CHUNK = 1 << 20
"""Horizontal-chord cells expanded at a time when looking for crossings (bounds the memory)."""


def _chord_crossings(h_chords: np.ndarray, v_chords: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs (i, j) of horizontal chord i and vertical chord j that share a point.

    Vertical chords of one column are disjoint, so each grid point a horizontal chord passes
    lies on at most one of them: a sorted lookup per point, O(total chord length), instead of
    the dense (n_h, n_v) table, whose memory grows with the product of the chord counts.
    """
    if len(h_chords) == 0 or len(v_chords) == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    rows = int(max(h_chords[:, 0].max(), v_chords[:, 2].max())) + 2
    v_key = v_chords[:, 0] * rows + v_chords[:, 1]  # (column, first row): unique per chord
    order = np.argsort(v_key, kind="stable")
    v_key = v_key[order]
    lengths = h_chords[:, 2] - h_chords[:, 1] + 1  # grid points on each horizontal chord
    ends = np.cumsum(lengths)
    out_h, out_v = [], []
    first = 0
    while first < len(h_chords):
        # a run of chords whose points fit in one chunk (always at least one chord)
        last = max(
            int(np.searchsorted(ends, ends[first] - lengths[first] + CROSSING_CHUNK)), first + 1
        )
        idx = np.repeat(np.arange(first, last), lengths[first:last])  # chord of each point
        pos = ends[first] - lengths[first] + np.arange(len(idx))  # running point number
        x = h_chords[idx, 1] + pos - (ends[idx] - lengths[idx])
        y = h_chords[idx, 0]
        k = np.searchsorted(v_key, x * rows + y, side="right") - 1
        ok = k >= 0
        j = order[np.maximum(k, 0)]
        ok &= (v_chords[j, 0] == x) & (v_chords[j, 2] >= y)  # same column, chord reaches row y
        out_h.append(idx[ok])
        out_v.append(j[ok])
        first = last
    return np.concatenate(out_h), np.concatenate(out_v)


def _max_independent_chords(
    h_chords: np.ndarray, v_chords: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Masks of a maximum set of pairwise non-intersecting chords.

    ``h_chords`` (n, 3) rows (y, x0, x1); ``v_chords`` (m, 3) rows (x, y0, y1); closed segments.
    """
    nh, nv = len(h_chords), len(v_chords)
    keep_h, keep_v = np.ones(nh, dtype=bool), np.ones(nv, dtype=bool)
    a, b = _chord_crossings(h_chords, v_chords)
    if len(a) == 0:
        return keep_h, keep_v
    graph = csr_matrix((np.ones(len(a), dtype=np.int8), (a, b)), shape=(nh, nv))
    match_h, match_v = _max_bipartite_matching(a, b, nh, nv)
    matched = match_h >= 0
    # Koenig: Z = vertices reachable from free h-chords by alternating paths; the minimum vertex
    # cover is (H \ Z) + (V & Z), so the maximum independent set is (H & Z) + (V \ Z)
    seen_h, seen_v = ~matched, np.zeros(nv, dtype=bool)
    queue = deque(np.flatnonzero(~matched).tolist())
    indptr, indices = graph.indptr, graph.indices
    while queue:
        i = queue.popleft()
        for j in indices[indptr[i] : indptr[i + 1]]:
            if not seen_v[j]:
                seen_v[j] = True
                k = match_v[j]
                if k >= 0 and not seen_h[k]:
                    seen_h[k] = True
                    queue.append(k)
    return seen_h, ~seen_v


def _max_bipartite_matching(
    a: np.ndarray, b: np.ndarray, na: int, nb: int
) -> tuple[np.ndarray, np.ndarray]:
    """A maximum matching of the bipartite graph with edges (a[k], b[k]): partner per vertex or -1.

    Solved as a unit-capacity maximum flow (Dinic, i.e. Hopcroft-Karp's bound). scipy's
    ``maximum_bipartite_matching`` is not used: its search revisits dead ends, exponential on
    layered graphs such as the chord graph of a large map.
    """
    n = na + nb + 2
    source, sink = 0, n - 1
    tail = np.concatenate([np.full(na, source), 1 + a, 1 + na + np.arange(nb)])
    head = np.concatenate([1 + np.arange(na), 1 + na + b, np.full(nb, sink)])
    capacity = csr_matrix((np.ones(len(tail), dtype=np.int32), (tail, head)), shape=(n, n))
    flow = maximum_flow(capacity, source, sink, method="dinic").flow.tocoo()
    used = (
        (flow.data > 0) & (flow.row >= 1) & (flow.row <= na) & (flow.col > na) & (flow.col < sink)
    )
    match_a = np.full(na, -1, dtype=np.int64)
    match_b = np.full(nb, -1, dtype=np.int64)
    match_a[flow.row[used] - 1] = flow.col[used] - 1 - na
    match_b[flow.col[used] - 1 - na] = flow.row[used] - 1
    return match_a, match_b


def partition_lower_bound(occupied: np.ndarray) -> int:
    """A lower bound on :func:`min_rectangle_partition`'s box count, from counts alone.

    A rectilinear polygon with N concave corners and H holes needs N - L - H + 1 rectangles,
    L <= N / 2 being its most non-crossing good chords; summed over the C pieces of the map
    (4-connected; free space 8-connected) that is at least N / 2 - H + C. Linear time, a few
    array passes: it lets a caller refuse a map before the partition and the MuJoCo compile.
    """
    occ = np.asarray(occupied, dtype=bool)
    if not occ.any():
        return 0
    p = np.pad(occ, 1)
    corners = p[:-1, :-1].astype(np.int8) + p[:-1, 1:] + p[1:, :-1] + p[1:, 1:]
    n_concave = int(np.count_nonzero(corners == 3))
    _, n_pieces = ndimage.label(occ)  # 4-connected
    _, n_free = ndimage.label(~p, structure=np.ones((3, 3), dtype=bool))  # 8-connected
    n_holes = n_free - 1  # every free region but the one around the map
    return max(n_concave // 2 + (n_concave % 2) - n_holes + n_pieces, 1)


def min_rectangle_partition(occupied: np.ndarray) -> np.ndarray:
    """Fewest non-overlapping rectangles (N, 4) [ix0, iy0, ix1, iy1) covering ``occupied``."""
    occ = np.asarray(occupied, dtype=bool)
    h, w = occ.shape
    if not occ.any():
        return np.zeros((0, 4), dtype=np.int64)
    p = np.pad(occ, 1)
    # grid vertices (x, y), x in [0, w], y in [0, h]; surrounding cells from the padded map
    sw, se, nw, ne = p[:-1, :-1], p[:-1, 1:], p[1:, :-1], p[1:, 1:]  # each (h+1, w+1)
    concave = (sw.astype(np.int8) + se + nw + ne) == 3
    ih = p[:-1, 1:-1] & p[1:, 1:-1]  # (h+1, w): edge (x,y)-(x+1,y) has cells both sides
    iv = p[1:-1, :-1] & p[1:-1, 1:]  # (h, w+1): edge (x,y)-(x,y+1)

    # good chords: interior runs whose two end vertices are both concave corners
    ry, ra, rb = _runs_2d(ih)
    good = concave[ry, ra] & concave[ry, rb]
    h_chords = np.stack([ry[good], ra[good], rb[good]], axis=1)
    cx, ca, cb = _runs_2d(iv.T)
    good = concave[ca, cx] & concave[cb, cx]
    v_chords = np.stack([cx[good], ca[good], cb[good]], axis=1)
    keep_h, keep_v = _max_independent_chords(h_chords, v_chords)

    cut_h = np.zeros_like(ih)
    cut_v = np.zeros_like(iv)
    on_cut = np.zeros_like(concave)
    for y, x0, x1 in h_chords[keep_h].tolist():
        cut_h[y, x0:x1] = True
        on_cut[y, x0 : x1 + 1] = True
    for x, y0, y1 in v_chords[keep_v].tolist():
        cut_v[y0:y1, x] = True
        on_cut[y0 : y1 + 1, x] = True

    # every other concave corner: cut horizontally into the interior until boundary or a cut
    for y, x in np.argwhere(concave & ~on_cut).tolist():
        if on_cut[y, x]:
            continue  # an earlier extension ended here
        if x > 0 and ih[y, x - 1]:  # interior lies west: walk x-1, x-2, ...
            verts = np.arange(x - 1, -1, -1)
            stop = on_cut[y, verts] | ~ih[y, np.maximum(verts - 1, 0)] | (verts == 0)
            k = int(np.argmax(stop))
            xe = int(verts[k])
            cut_h[y, xe:x] = True
            on_cut[y, xe : x + 1] = True
        else:  # interior lies east
            verts = np.arange(x + 1, w + 1)
            stop = on_cut[y, verts] | ~ih[y, np.minimum(verts, w - 1)] | (verts == w)
            k = int(np.argmax(stop))
            xe = int(verts[k])
            cut_h[y, x:xe] = True
            on_cut[y, x : xe + 1] = True
    return _faces(occ, cut_h, cut_v)


def _faces(occ: np.ndarray, cut_h: np.ndarray, cut_v: np.ndarray) -> np.ndarray:
    """Rectangles of the faces left by the cuts (4-connected occupied cells not separated)."""
    h, w = occ.shape
    idx = np.full(occ.shape, -1, dtype=np.int64)
    n = int(occ.sum())
    idx[occ] = np.arange(n)
    # east neighbours: cells (y, x) and (y, x+1), separated if the vertical edge at x+1 is cut
    join_e = occ[:, :-1] & occ[:, 1:] & ~cut_v[:, 1:-1]
    # north neighbours: cells (y, x) and (y+1, x), separated if the horizontal edge at y+1 is cut
    join_n = occ[:-1, :] & occ[1:, :] & ~cut_h[1:-1, :]
    a = np.concatenate([idx[:, :-1][join_e], idx[:-1, :][join_n]])
    b = np.concatenate([idx[:, 1:][join_e], idx[1:, :][join_n]])
    graph = coo_matrix((np.ones(len(a), dtype=np.int8), (a, b)), shape=(n, n))
    n_faces, face = connected_components(graph, directed=False)
    labels = np.zeros(occ.shape, dtype=np.int64)
    labels[occ] = face + 1
    counts = np.bincount(face, minlength=n_faces)
    rects = []
    for i, sl in enumerate(ndimage.find_objects(labels)):
        ys, xs = sl
        area = (ys.stop - ys.start) * (xs.stop - xs.start)
        if area == counts[i]:
            rects.append((xs.start, ys.start, xs.stop, ys.stop))
        else:  # not a rectangle (cannot happen if the cuts are right); cover it safely
            sub = labels[sl] == i + 1
            for x0, y0, x1, y1 in greedy_row_merge(sub).tolist():
                rects.append((x0 + xs.start, y0 + ys.start, x1 + xs.start, y1 + ys.start))
    out = np.array(rects, dtype=np.int64).reshape(-1, 4)
    return out[np.lexsort((out[:, 0], out[:, 1]))]
