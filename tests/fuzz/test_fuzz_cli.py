"""Numeric CLI options, any string at all: the command runs or exits 2 with a one-line error.

Each example stays cheap: `fly` has start == goal (the episode ends at once), `sweep` is a dry
run, `view` and `replay` start their server and exit (--no-block).
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import pytest
from fuzz_support import clean, fuzz_settings
from hypothesis import given
from hypothesis import strategies as st

from cgsim.cli import main
from cgsim.record import McapRecorder
from cgsim.record.synthetic import SyntheticFlightConfig, replay_events, synthetic_events
from cgsim.world.formats import save_map
from cgsim.world.grid import OccupancyMap

ODD_TEXT = ["-1", "0", "1", "-0", "0.5", "1e-9", "1e309", "nan", "inf", "-inf", "2**63", "", "x"]
"""Tried with every option, whatever hypothesis draws besides."""
NUMBER_TEXT = st.one_of(
    st.integers(-(10**20), 10**20).map(str),
    st.integers(-3, 70000).map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.floats(-2, 2).map(repr),
    st.sampled_from(["nan", "inf", "-inf", "1e309", "-0", "0x10", "", " ", "1_0", "١", "2,5"]),
)


@pytest.fixture(scope="module")
def files():
    with tempfile.TemporaryDirectory() as name:
        folder = Path(name)
        free = np.zeros((20, 20), dtype=bool)
        free[0, :] = True  # one wall: something to extrude
        save_map(OccupancyMap(free, 0.2, name="free"), folder / "free.png")
        replay_events(
            McapRecorder(folder / "flight.mcap"),
            synthetic_events(SyntheticFlightConfig(duration_s=1.0)),
        )
        yield folder


def run(argv: list[str], capsys) -> str:
    def call() -> None:
        code = main(argv)
        if code == 2:
            raise SystemExit(2)  # the CLI's "a user's mistake" (clean() accepts it)
        assert code == 0, code

    outcome = clean(call)
    if outcome == "error":
        err = capsys.readouterr().err.strip().splitlines()
        assert err and len(err[-1]) < 2000, err  # a message, not a dump
    else:
        capsys.readouterr()
    return outcome


def fly(files, capsys, option: str, value: str) -> None:
    argv = ["fly", str(files / "free.png"), "--no-log", "--json"]
    point = "2,2"
    if option == "--at":  # the start (= the goal): both numbers at once
        point = f"{value},{value}"
    else:
        argv.append(f"{option}={value}")
    if option != "--resolution":
        argv.append("--resolution=0.2")
    run([*argv, f"--start={point}", f"--goal={point}"], capsys)


def sweep(files, capsys, option: str, value: str) -> None:
    out = files / "sweep.jsonl"
    run(["sweep", "smoke", "--dry-run", "--out", str(out), f"{option}={value}"], capsys)
    assert not out.exists()  # a dry run writes nothing


def view(files, capsys, option: str, value: str) -> None:
    argv = ["view", str(files / "free.png"), "--resolution=0.2", "--start=2,2", "--goal=3,3"]
    port = [] if option == "--port" else ["--port=0"]
    run([*argv, "--no-block", *port, f"{option}={value}"], capsys)


def replay(files, capsys, option: str, value: str) -> None:
    run(
        ["replay", str(files / "flight.mcap"), "--no-block", "--port=0", f"{option}={value}"],
        capsys,
    )


COMMANDS = {
    fly: ["--resolution", "--seed", "--initial-context", "--at"],
    sweep: ["--workers", "--seeds", "--max-episodes"],
    view: ["--port", "--timeout"],
    replay: ["--speed"],
}
CASES = [(command, option) for command, options in COMMANDS.items() for option in options]


@pytest.mark.parametrize(("command", "option"), CASES, ids=lambda c: getattr(c, "__name__", c))
def test_odd_values_of_every_option(files, capsys, command, option) -> None:
    for value in ODD_TEXT:
        command(files, capsys, option, value)


@fuzz_settings(30)
@given(st.sampled_from(CASES), NUMBER_TEXT)
def test_any_values(files, capsys, case, value) -> None:
    command, option = case
    command(files, capsys, option, value)
