"""Crash safety: a writer SIGKILLed mid-flight loses <= 1 s; damaged/foreign files fail cleanly."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from cgsim.cli import main as cli_main
from cgsim.errors import ConfigError, LogFormatError
from cgsim.record import McapRecorder, log_info, read_log, recover
from cgsim.record.synthetic import SyntheticFlightConfig, replay_events, synthetic_events

CHILD = textwrap.dedent(
    """
    import sys
    from cgsim.record import McapRecorder
    from cgsim.record.synthetic import SyntheticFlightConfig, replay_events, synthetic_events
    events = list(synthetic_events(SyntheticFlightConfig(duration_s=8.0)))
    print("ready", flush=True)
    def progress(t_s):
        if round(t_s * 100) % 10 == 0:
            print(f"t {t_s:.2f}", flush=True)
    replay_events(McapRecorder(sys.argv[1]), events, wall_s_per_sim_s=1.0, on_state=progress)
    """
)
KILL_AT_S = 2.5


@pytest.mark.slow  # a child process flies until it is killed
def test_sigkill_mid_flight_loses_at_most_one_second(tmp_path):
    path = tmp_path / "killed.mcap"
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(path)], stdout=subprocess.PIPE, text=True
    )
    last_t = 0.0
    try:
        for line in child.stdout:
            if line.startswith("t "):
                last_t = float(line.split()[1])
                if last_t >= KILL_AT_S:
                    os.kill(child.pid, signal.SIGKILL)
                    break
    finally:
        child.kill()
        child.wait(timeout=30)
    assert child.returncode == -signal.SIGKILL
    part = tmp_path / "killed.mcap.part"
    assert part.exists() and not path.exists()
    with pytest.raises(LogFormatError, match="recover"):
        read_log(part)
    info = log_info(part)
    assert not info["complete"] and info["cgsim_log"]

    report = recover(part)
    assert report["out"] == str(path) and not report["had_summary"]
    assert report["stopped_at"] is not None or report["bytes_lost"] == 0
    # flush_period_s = 0.5 s: measured loss 0.0-0.1 s behind the last progress line
    assert report["last_log_time_s"] >= last_t - 1.0
    log = read_log(path)
    assert log.summary is None and log.recovered["last_log_time_s"] == report["last_log_time_s"]
    assert len(log.states) >= (last_t - 1.0) * 100
    assert np.all(np.diff(log.states.t_s) > 0)
    assert log.world_map.shape == (160, 160)  # the map record sits at the front of the file


@pytest.fixture(scope="module")
def complete_log(tmp_path_factory):
    path = tmp_path_factory.mktemp("logs") / "short.mcap"
    replay_events(McapRecorder(path), synthetic_events(SyntheticFlightConfig(duration_s=3.0)))
    return path


def test_truncated_file_recovers_its_prefix(complete_log, tmp_path):
    data = complete_log.read_bytes()
    part = tmp_path / "cut.mcap.part"
    part.write_bytes(data[: int(len(data) * 0.7)])
    report = recover(part)
    log = read_log(report["out"])
    assert 0.5 < log.states.t_s[-1] < 3.0  # measured 2.0 s kept of 3 s
    assert report["bytes_lost"] > 0 and report["stopped_at"]
    with pytest.raises(ConfigError, match="exists"):
        recover(part)  # refuses to overwrite its own output


def test_recover_complete_file_keeps_everything(complete_log, tmp_path):
    out = tmp_path / "copy.mcap"
    report = recover(complete_log, out)
    assert report["source_complete"] and report["stopped_at"] is None
    original, copy = read_log(complete_log), read_log(out)
    assert len(copy.states) == len(original.states) == 301
    assert copy.summary == original.summary and copy.recovered["messages_kept"] > 1000


@pytest.mark.parametrize(
    "content, message",
    [
        (b"", "empty file"),
        (b"this is not a flight log\n" * 10, "not an MCAP file"),
        (b"\x89MCAP0\r\n" + b"\x00" * 7, "incomplete MCAP"),
    ],
)
def test_bad_files_raise_log_format_error_naming_file(tmp_path, content, message):
    path = tmp_path / "bad.mcap"
    path.write_bytes(content)
    with pytest.raises(LogFormatError, match=message) as exc:
        read_log(path)
    assert str(path) in str(exc.value)


def test_foreign_mcap_is_rejected(tmp_path):
    from mcap.writer import Writer

    path = tmp_path / "foreign.mcap"
    with path.open("wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema("Foo", "jsonschema", b"{}")
        cid = w.register_channel("/foo", "json", sid)
        w.add_message(cid, 0, b"{}", 0)
        w.finish()
    with pytest.raises(LogFormatError, match="not a cgsim flight log"):
        read_log(path)
    info = log_info(path)
    assert info["complete"] and not info["cgsim_log"] and info["channels"][0]["topic"] == "/foo"


def test_cli_reports_errors_without_traceback(tmp_path, capsys, complete_log):
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"garbage")
    assert cli_main(["log", "info", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "bad.mcap" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert cli_main(["log", "info", str(complete_log)]) == 0
    out = capsys.readouterr().out
    assert "foxglove.LaserScan" in out and "complete" in out


def test_a_damaged_metadata_value_is_a_log_format_error(complete_log, tmp_path):
    """MCAP metadata records carry no checksum: a flipped byte in a value reaches the JSON
    decoder. Reading names the file and the record; recovery still salvages the flight."""
    data = complete_log.read_bytes()
    value = b'"success"'
    assert data.count(value) == 1  # in the summary record (the summary section indexes it)
    bad = tmp_path / "bad_summary.mcap"
    bad.write_bytes(data.replace(value, b'{success"'))  # same length: the framing stays valid
    for read in (read_log, log_info):
        with pytest.raises(LogFormatError, match="metadata record 'cgsim.summary' is damaged") as e:
            read(bad)
        assert str(bad) in str(e.value)
    report = recover(bad, tmp_path / "salvaged.mcap")
    assert report["stopped_at"].startswith("CRCValidationError")  # at the data section's end
    assert report["messages_kept"] == log_info(complete_log)["message_count"]
    assert report["metadata_damaged"] == ["cgsim.summary"]
    salvaged = read_log(tmp_path / "salvaged.mcap")  # as a flight killed before its summary
    assert salvaged.summary is None and len(salvaged.states) == 301
