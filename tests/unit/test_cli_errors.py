"""The CLI's error contract: a user's mistake is one line and exit 2; --debug shows the traceback;
a closed output pipe ends quietly."""

from __future__ import annotations

import subprocess
import sys

import pytest

from cgsim.cli import main
from cgsim.errors import CgsimError


def test_user_mistake_is_one_line_and_exit_2(capsys) -> None:
    assert main(["fly", "no_such_world_preset", "--no-log"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no_such_world_preset" in err[0]
    assert "Traceback" not in err[0]


def test_debug_shows_the_exception() -> None:
    with pytest.raises(CgsimError):
        main(["--debug", "fly", "no_such_world_preset", "--no-log"])


def test_missing_file_is_an_error_not_a_traceback(capsys, tmp_path) -> None:
    assert main(["log", "info", str(tmp_path / "missing" / "x.mcap")]) == 2
    assert "Traceback" not in capsys.readouterr().err


def test_closed_pipe_ends_quietly() -> None:
    # `cgsim log info --json | head -1`: the reader goes away while cgsim still writes; the write
    # raises BrokenPipeError (forced here, so the test does not depend on pipe buffer sizes)
    script = (
        "import sys, cgsim.commands.worlds as w, cgsim.cli as cli\n"
        "def _run(args):\n"
        "    raise BrokenPipeError(32, 'Broken pipe')\n"
        "w._run = _run\n"
        "sys.exit(cli.main(['worlds']))\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr and "BrokenPipe" not in proc.stderr
