"""Where the package's data and the user's output live (one place, not strings scattered around).

The package's own data (world presets, planner presets, the Crazyflie model, the predictor's
weights) is found inside the package, ``cgsim/data/``: in a checkout those are links to the
top-level ``worlds/``, ``planners/`` and ``models/`` folders (the source of truth); a wheel carries
copies, so an installed cgsim works from any folder. User output goes under the current directory.
"""

from __future__ import annotations

import os
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
DATA_DIR = PACKAGE_DIR / "data"

MODELS_DIR = DATA_DIR / "models"
CRAZYFLIE_DIR = MODELS_DIR / "crazyflie"
CRAZYFLIE_XML = CRAZYFLIE_DIR / "cf2.xml"
CRAZYFLIE_SCENE_XML = CRAZYFLIE_DIR / "scene.xml"
PREDICTOR_DIR = MODELS_DIR / "predictor"
WORLDS_DIR = DATA_DIR / "worlds"
PLANNERS_DIR = DATA_DIR / "planners"

PROJECT_DIR = PACKAGE_DIR.parent
"""The checkout (only meaningful when running from one; an installed package has none)."""

LOGS_ENV = "CGSIM_LOGS"


def logs_dir() -> Path:
    """Where flights and sweeps write by default: ``$CGSIM_LOGS``, else ``./logs``."""
    env = os.environ.get(LOGS_ENV)
    return Path(env) if env else Path.cwd() / "logs"


def shared_maps_dir() -> Path:
    """The real benchmark maps beside the project (override with CGSIM_SHARED_MAPS)."""
    env = os.environ.get("CGSIM_SHARED_MAPS")
    return Path(env) if env else PROJECT_DIR.parent / "shared" / "data" / "maps"
