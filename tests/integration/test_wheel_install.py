"""Install anywhere: a built wheel, installed in a fresh virtual environment, lists the presets and
flies the default world from an unrelated folder (presets, planners, model and weights are package
data; nothing is found through the checkout)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.wheel
def test_wheel_installs_and_flies_from_anywhere(tmp_path: Path) -> None:
    wheels = tmp_path / "wheels"
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
         "-w", str(wheels), str(ROOT)],
        check=True, capture_output=True, timeout=600,
    )  # fmt: skip
    wheel = next(wheels.glob("cgsim-*.whl"))
    venv = tmp_path / "venv"
    # the dependencies (torch, mujoco, ...) come from this environment; cgsim itself from the wheel
    subprocess.run(
        [sys.executable, "-m", "venv", "--system-site-packages", str(venv)], check=True, timeout=300
    )
    python = venv / "bin" / "python"
    subprocess.run(
        [str(python), "-m", "pip", "install", "-q", "--no-deps", "--no-index", str(wheel)],
        check=True, capture_output=True, timeout=600,
    )  # fmt: skip
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()

    def cgsim(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run(
            [str(python), "-m", "cgsim.cli", *args],
            cwd=elsewhere, capture_output=True, text=True, timeout=600,
        )  # fmt: skip

    where = subprocess.run(
        [str(python), "-c", "import cgsim; print(cgsim.__file__)"],
        cwd=elsewhere, capture_output=True, text=True, check=True,
    ).stdout.strip()  # fmt: skip
    assert str(venv) in where, f"cgsim imported from {where}, not from the installed wheel"

    listing = cgsim("worlds")
    assert listing.returncode == 0, listing.stderr
    assert "dead_end" in listing.stdout

    flight = cgsim("fly", "dead_end", "--planner", "oracle", "--seed", "2", "--json")
    assert flight.returncode == 0, flight.stderr
    summary = json.loads(flight.stdout.strip().splitlines()[-1])
    assert summary["success"] is True
    log = Path(summary["log"])
    assert log.is_file() and log.parent == elsewhere / "logs"  # ./logs of the current folder
