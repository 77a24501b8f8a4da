"""`cgsim replay` in a real browser: headless Chromium renders it, the slider moves the drone, and
during Play the drone (its yellow beacon and rotors) moves across the picture.

Needs the Debian package `chromium` (apt-get install -y chromium); Playwright drives it through
``executable_path`` and never downloads a browser.
"""

from __future__ import annotations

import io
import re
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from cgsim.record import McapRecorder
from cgsim.record.synthetic import SyntheticFlightConfig, replay_events, synthetic_events
from cgsim.viz.scene import OBSTACLE_RGB

pytestmark = pytest.mark.browser

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
]
DURATION_S = 20.0
SCENE_PX = (slice(150, 740), slice(0, 930))
"""Rows and columns of the page that show the scene only: the GUI panel covers the right, a
notice the top left, the orientation gizmo (yellow among its colours) the bottom left."""
STATUS = re.compile(r"t = (\d+\.\d+) s, drone at \((-?\d+\.\d+), (-?\d+\.\d+), (-?\d+\.\d+)\)")

needs_chromium = pytest.mark.skipif(
    CHROMIUM is None, reason="no Chromium on PATH (Debian: apt-get install -y chromium)"
)


def _pixels(png: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=float)


def _obstacle_fraction(img: np.ndarray) -> float:
    """Share of pixels that are the obstacle colour under some lighting (a scaled copy of it)."""
    ref = np.array(OBSTACLE_RGB, dtype=float)
    scale = (img @ ref) / (ref @ ref)
    close = np.linalg.norm(img - scale[..., None] * ref, axis=-1) < 6.0
    return float(np.mean(close & (scale > 0.35) & (scale < 1.5)))


def _yellow(img: np.ndarray) -> np.ndarray:
    """(N, 2) x, y of the scene's yellow pixels: the drone's beacon and rear rotors (nothing else
    in a replay is yellow: orange has g << r, the floor and walls have b ~ g)."""
    rows, cols = SCENE_PX
    scene = img[rows, cols]
    r, g, b = scene[..., 0], scene[..., 1], scene[..., 2]
    mask = (r > 120) & (g > 0.8 * r) & (g < 1.1 * r) & (b < 0.6 * g)
    ys, xs = np.nonzero(mask)
    return np.column_stack([xs + cols.start, ys + rows.start])


def _status(page) -> tuple[float, np.ndarray]:
    match = STATUS.search(page.get_by_text(STATUS).inner_text())
    assert match
    return float(match.group(1)), np.array([float(v) for v in match.groups()[1:]])


@dataclass(frozen=True)
class ReplayServer:
    url: str
    proc: subprocess.Popen
    log: Path

    def describe(self) -> str:
        """Whether it still runs, and the end of its output (for a failure message)."""
        code = self.proc.poll()
        state = "running" if code is None else f"exited with {code}"
        return f"replay server {state}; its output ends: {self.log.read_text()[-2000:]}"


@pytest.fixture(scope="module")
def replay_server(tmp_path_factory):
    root = tmp_path_factory.mktemp("browser")
    path = root / "flight.mcap"
    cfg = SyntheticFlightConfig(duration_s=DURATION_S)
    replay_events(McapRecorder(path), synthetic_events(cfg))
    out = root / "server.log"
    with out.open("w") as sink:  # a file, not a pipe: a full pipe would stall the server
        proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "cgsim.cli",
                "replay",
                str(path),
                "--port",
                "0",
                # only a guard against an orphan (the fixture kills it): long enough for a
                # loaded machine, where the page fixture alone may wait minutes
                "--timeout",
                "1800",
            ],
            stdout=sink,
            stderr=subprocess.STDOUT,
            text=True,
        )
    url, deadline = None, time.monotonic() + 120
    while url is None and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.2)
        match = re.search(r"viewer: (http://\S+)", out.read_text())
        url = match.group(1) if match else None
    try:
        assert url, f"cgsim replay printed no URL: {out.read_text()[-2000:]}"
        yield ReplayServer(url, proc, out)
    finally:
        proc.kill()
        proc.wait(timeout=10)


@pytest.fixture
def page(replay_server):
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_FLAGS, headless=True)
        try:
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            page.goto(replay_server.url, timeout=60_000)
            page.wait_for_selector("canvas", timeout=60_000)
            page.get_by_text(STATUS).wait_for(timeout=60_000)
            # swiftshader needs a few seconds for the first frames
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline:
                if _obstacle_fraction(_pixels(page.screenshot())) > 0.004:
                    break
                time.sleep(1.0)
            yield page
        finally:
            browser.close()


@needs_chromium
def test_replay_renders_and_slider_moves_drone(page, tmp_path):
    before = _pixels(page.screenshot())
    (tmp_path / "before.png").write_bytes(page.screenshot())
    assert before.std() > 10  # not blank: measured 35
    assert _obstacle_fraction(before) > 0.004  # measured 0.012 (the lit box sides)
    assert len(_yellow(before)) > 20  # the drone is seen at default zoom: measured 45-90 px

    t0, start = _status(page)
    slider = page.get_by_role("slider").first
    slider.focus()
    slider.press("End")
    page.get_by_text(re.compile(rf"t = {DURATION_S:.2f} s, drone at")).wait_for(timeout=30_000)
    time.sleep(2.0)  # let the renderer draw the new frame
    after = _pixels(page.screenshot())
    (tmp_path / "after.png").write_bytes(page.screenshot())
    _, end = _status(page)
    assert t0 == 0.0 and np.linalg.norm(end - start) > 1.0  # measured (2, 2) -> (10.5, 10.5)
    changed = np.mean(np.abs(after - before).max(axis=-1) > 30)
    assert changed > 0.0015  # drone, scan, plan, flown path redrawn: measured 0.0045
    # the drone's yellow moved with it (up the picture: north-east is away from the camera)
    moved_px = np.linalg.norm(_yellow(after).mean(axis=0) - _yellow(before).mean(axis=0))
    assert moved_px > 40  # measured 310 px


@needs_chromium
def test_play_moves_the_drone_on_screen(page, replay_server, tmp_path):
    from playwright.sync_api import TimeoutError as PlaywrightTimeout

    play = page.get_by_role("button", name="Play")
    play.click()  # from the end (the test above), Play starts again from 0 s
    try:
        page.get_by_role("button", name="Pause").wait_for(timeout=30_000)
    except PlaywrightTimeout:
        pytest.fail(f"Play did not start playing: {replay_server.describe()}")
    shots = []
    for i in range(2):
        time.sleep(3.0)
        png = page.screenshot()
        (tmp_path / f"playing_{i}.png").write_bytes(png)
        shots.append((_status(page), _yellow(_pixels(png))))
    ((t_a, pos_a), yellow_a), ((t_b, pos_b), yellow_b) = shots
    assert 0.0 < t_a < t_b < DURATION_S  # still playing: the slider advanced by itself
    assert np.linalg.norm(pos_b - pos_a) > 1.0  # measured ~2.5 m in 3 s of play
    assert len(yellow_a) > 20 and len(yellow_b) > 20
    moved_px = np.linalg.norm(yellow_b.mean(axis=0) - yellow_a.mean(axis=0))
    assert moved_px > 15  # the drone itself moved on screen: measured 140-155 px in 3 s
