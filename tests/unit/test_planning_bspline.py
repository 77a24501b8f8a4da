"""B-spline optimisation keeps clearance and the timed mean respects the limits."""

import numpy as np

from cgsim.grid.fields import obstacle_distance_m
from cgsim.planning.bspline import smooth_path, time_parametrise
from cgsim.planning.config import BsplineConfig
from cgsim.types import GridFrame

RES = 0.1
FRAME = GridFrame((60, 100), RES, (0.0, 0.0))  # 10 m x 6 m


def _map() -> tuple[np.ndarray, np.ndarray]:
    occ = np.zeros((60, 100), bool)
    occ[0:32, 45:55] = True  # a block reaching up to y = 3.2 m
    return occ, obstacle_distance_m(occ, RES) - 0.5 * RES


def test_bspline_pushes_a_corner_hugging_path_to_clearance():
    occ, dist = _map()
    # a polyline that grazes the block's top corners at 0.1 m (an RRT* path in tight inflation)
    path = np.array([[1.0, 1.0], [4.4, 3.3], [5.6, 3.3], [9.0, 1.0]])
    before = FRAME.lookup(dist, _dense(path), 0.0).min()
    cfg = BsplineConfig(clearance_m=0.5, clearance_weight=20.0, max_iterations=80)
    out = smooth_path(path, len(path), dist, FRAME, cfg)
    after = FRAME.lookup(dist, out.curve_xy, 0.0).min()
    assert before < 0.15  # measured 0.05 m
    assert after > 0.3  # measured 0.38 m
    np.testing.assert_allclose(out.curve_xy[0], path[0])
    np.testing.assert_allclose(out.curve_xy[-1], path[-1])
    assert not out.linked.any()
    # smooth: the heading changes little between 5 cm samples (max measured ~0.03 rad)
    d = np.diff(out.curve_xy, axis=0)
    heading = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    assert np.abs(np.diff(heading)).max() < 0.1


def test_linked_part_is_marked_and_not_pushed():
    occ, dist = _map()
    path = np.array([[1.0, 1.5], [4.0, 1.5], [9.0, 1.5]])  # the link crosses the block
    out = smooth_path(path, 2, dist, FRAME, BsplineConfig())
    s = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(out.curve_xy, axis=0), axis=1))])
    assert out.linked.any() and not out.linked[0]
    assert abs(s[np.argmax(out.linked)] - 3.0) < 0.2  # the link starts at the last reached vertex
    assert np.abs(out.curve_xy[:, 1] - 1.5).max() < 1e-6  # straight: nothing bends it


def test_time_parametrisation_limits_speed_and_stops_at_the_end():
    curve = _dense(np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]]), 0.05)
    pos, s = time_parametrise(curve, 0.1, 80, speed_max_m_s=1.0, accel_max_m_s2=1.0)
    speed = np.linalg.norm(np.diff(np.vstack([[0.0, 0.0], pos]), axis=0), axis=1) / 0.1
    assert speed.max() <= 1.0 + 1e-6
    assert speed[0] < 0.11  # starts from rest at 1 m/s^2
    np.testing.assert_allclose(pos[-1], [2.0, 2.0], atol=1e-9)  # 4 m in 8 s: arrived and holds
    assert np.all(np.diff(s) >= -1e-12)
    # the corner forces a slow-down (curvature limit): measured minimum ~0.2 m/s near step 26
    assert speed[15:40].min() < 0.5


def _dense(path: np.ndarray, step: float = 0.01) -> np.ndarray:
    s = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    q = np.linspace(0, s[-1], int(s[-1] / step) + 2)
    return np.stack([np.interp(q, s, path[:, 0]), np.interp(q, s, path[:, 1])], axis=1)
