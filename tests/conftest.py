"""Fixtures shared by the test modules (helpers they import live in ``tests/support/``).

The default run (``python -m pytest``) leaves out the long markers listed in pyproject.toml's
``[tool.pytest.ini_options]``; ``python -m pytest -m ""`` runs everything.
"""

from __future__ import annotations

import pytest
from support.flights import Flight, make_flight


@pytest.fixture(scope="module")
def flight(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Flight:
    """The requesting module's ``FLIGHT`` (see ``support/flights.py``), made once for the module
    and logged to an MCAP file in a fresh temporary folder."""
    spec = getattr(request.module, "FLIGHT", None)
    if spec is None:
        raise pytest.UsageError(f"{request.module.__name__} uses `flight` but sets no FLIGHT")
    return make_flight(spec, tmp_path_factory.mktemp("flight") / "flight.mcap")
