"""Viewers on a real viser server (port 0): scene nodes, slider, layers, live recording."""

from __future__ import annotations

import time
import urllib.request

import numpy as np
import pytest

from cgsim.record import McapRecorder, read_log
from cgsim.record.synthetic import SyntheticFlightConfig, replay_events, synthetic_events
from cgsim.run.recorder import TeeRecorder
from cgsim.viz.live import LiveViewer
from cgsim.viz.replay import ReplayConfig, ReplayViewer
from cgsim.viz.server import ViewerConfig
from cgsim.viz.world_view import WorldViewer

ANY_PORT = ViewerConfig(host="127.0.0.1", port=0)
CFG = SyntheticFlightConfig(duration_s=4.0, n_samples=20, horizon=10)


def _node(viewer, name):
    return viewer.scene.server.scene.get_handle_by_name(name)


def test_world_viewer_serves_world_nodes():
    from cgsim.world.presets import load_world

    world = load_world("dead_end")
    viewer = WorldViewer(world, ANY_PORT)
    try:
        for name in (
            "/world/obstacles",
            "/world/walls",
            "/world/floor",
            "/world/map",
            "/world/start",
            "/world/goal",
        ):
            assert _node(viewer, name) is not None, name
        start = _node(viewer, "/world/start")
        np.testing.assert_allclose(start.position, [*world.start_xy, world.altitude_m])
        with urllib.request.urlopen(viewer.url + "/", timeout=10) as resp:
            assert resp.status == 200 and "text/html" in resp.headers["Content-Type"]
        assert viewer.url.startswith("http://127.0.0.1:") and viewer.scene.port > 0
    finally:
        viewer.stop()


@pytest.fixture(scope="module")
def log(tmp_path_factory):
    path = tmp_path_factory.mktemp("replay") / "flight.mcap"
    replay_events(McapRecorder(path), synthetic_events(CFG))
    return read_log(path)


def test_world_viewer_shows_a_bare_map():
    from cgsim.world.presets import load_world

    viewer = WorldViewer(load_world("dead_end").map, ANY_PORT)
    try:
        assert viewer.world is None
        assert _node(viewer, "/world/obstacles") is not None
        assert _node(viewer, "/world/walls") is not None and _node(viewer, "/world/start") is None
    finally:
        viewer.stop()


def _cursor_t(plot) -> float:
    """Where a plot's time cursor stands: the x of its vertical segment."""
    x, cursor, series = plot.data
    (k,) = np.flatnonzero((np.diff(x) == 0) & (cursor[1:] != series[1:]))[:1]
    return float(x[k + 1])


def test_replay_slider_moves_drone_and_layers_toggle(log):
    viewer = ReplayViewer(log, ANY_PORT, ReplayConfig())
    try:
        assert viewer.slider.min == pytest.approx(0.0) and viewer.slider.max == pytest.approx(4.0)
        assert set(viewer.plots) == {"dist_to_goal_m", "explored_area_m2", "n_eff", "speed_m_s"}
        assert "legend" in viewer.legend.content and "beacon" in viewer.legend.content
        for node in ("/drone/frame", "/drone/front", "/drone/rear", "/beacon", "/beacon/top"):
            assert _node(viewer, node) is not None, node
        drone_part = _node(viewer, "/drone/front")
        viewer.slider.value = 3.0  # fires the callback, as a browser drag does
        i = log.states.index_at(3.0)
        np.testing.assert_allclose(_node(viewer, "/drone").position, log.states.pos_w[i], atol=1e-6)
        np.testing.assert_allclose(
            _node(viewer, "/beacon").position, log.states.pos_w[i], atol=1e-6
        )
        assert _node(viewer, "/drone/front") is drone_part  # moved with its frame, not re-made
        assert "t = 3.00 s" in viewer.status.content
        for name, plot in viewer.plots.items():  # every plot's cursor follows the slider
            assert _cursor_t(plot) == pytest.approx(3.0), name
        viewer.slider.value = 1.0
        assert all(_cursor_t(p) == pytest.approx(1.0) for p in viewer.plots.values())
        assert _node(viewer, "/scan/hits") is not None
        viewer.checkboxes["scan"].value = False
        assert _node(viewer, "/scan/hits") is None
        assert _node(viewer, "/grids/predicted") is None
        viewer.checkboxes["predicted"].value = True
        assert _node(viewer, "/grids/predicted") is not None
    finally:
        viewer.stop()


def test_replay_plays_to_the_end(log):
    viewer = ReplayViewer(log, ANY_PORT, ReplayConfig(speed=8.0, fps=50.0, autoplay=True))
    try:
        deadline = time.monotonic() + 5.0  # 4 s of log at 8x: 0.5 s
        while viewer.status_text(log.end_time_s) not in viewer.status.content:
            if time.monotonic() > deadline:
                break
            time.sleep(0.05)
        assert viewer.slider.value == pytest.approx(log.end_time_s)
        assert viewer.play_button.label == "Play"  # stopped itself at the end
        # playing moved the drone (its pose, not a re-created node) and the cursors
        np.testing.assert_allclose(_node(viewer, "/drone").position, log.states.pos_w[-1])
        assert all(_cursor_t(p) == pytest.approx(log.end_time_s) for p in viewer.plots.values())
    finally:
        viewer.stop()


def test_live_viewer_is_a_second_recorder(tmp_path):
    live = LiveViewer(ANY_PORT)
    path = tmp_path / "live.mcap"
    try:
        events = list(synthetic_events(CFG))
        replay_events(TeeRecorder(McapRecorder(path), live), events)
        n_states = sum(1 for name, _ in events if name == "log_state")
        assert live.counts["log_state"] == n_states and live.counts["close"] == 1
        for name in (
            "/world/obstacles",
            "/drone",
            "/flown",
            "/scan/hits",
            "/plan/samples",
            "/grids/context",
        ):
            assert _node(live, name) is not None, name
        assert "flight over" in live.status.content
        assert set(live._plots) == {"dist_to_goal_m", "explored_area_m2", "n_eff", "speed_m_s"}
        assert len(read_log(path).states) == n_states  # the file recorder got everything too
    finally:
        live.stop()
