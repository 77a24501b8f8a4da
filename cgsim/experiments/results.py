"""The JSONL results file: one row per finished episode, appended and flushed as each one ends.

A sweep killed mid-write leaves at most one partial last line; readers skip it and the next
writer cuts it off first (saying so: that episode is flown again), so a resumed sweep continues a
clean file. A last row that is complete but lacks its newline is kept: the writer adds the
newline. One writer at a time: :class:`ResultsWriter` holds ``<file>.lock`` (``cgsim.locks``).
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path
from typing import Any

from cgsim import strict_json
from cgsim.errors import ConfigError
from cgsim.locks import WriterLock
from cgsim.paths import logs_dir

ROW_VERSION = 1


def default_results_path(study_name: str) -> Path:
    """Where a sweep of ``study_name`` writes its rows unless told: ``<logs>/sweeps/<name>.jsonl``
    (the CLI's and the Python API's default)."""
    return logs_dir() / "sweeps" / f"{study_name}.jsonl"


def read_rows(path: str | Path) -> list[dict[str, Any]]:
    """All complete rows in file order (a partial last line is skipped; a bad middle one raises)."""
    path = Path(path)
    if not path.exists():
        return []
    rows = []
    lines = path.read_bytes().split(b"\n")
    for number, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            row = json.loads(line)
        except (ValueError, RecursionError):  # bad JSON, bad UTF-8, absurd nesting
            if number == len(lines):  # the unfinished write of a killed sweep
                break
            raise ConfigError(f"{path}: line {number} is not a JSON results row") from None
        if not isinstance(row, dict) or "key" not in row:
            raise ConfigError(f"{path}: line {number} is not a results row (no 'key')")
        rows.append(row)
    return rows


def read_results(path: str | Path) -> list[dict[str, Any]]:
    """The latest row of each episode of a results file a report or table reads; a missing file
    or one without rows is a ConfigError naming it."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: results file not found")
    rows = latest_rows(read_rows(path))
    if not rows:
        raise ConfigError(f"{path}: no result rows")
    return rows


def _is_row(line: bytes) -> bool:
    """Whether ``line`` is one whole results row (a JSON object with a key)."""
    try:
        row = json.loads(line)
    except (ValueError, RecursionError):
        return False
    return isinstance(row, dict) and "key" in row


def latest_rows(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per episode key, the last written (a retried episode replaces its error row)."""
    by_key: dict[str, dict[str, Any]] = {}
    for row in rows:
        by_key.pop(row["key"], None)
        by_key[row["key"]] = row
    return list(by_key.values())


def require_one_sensor(rows: list[dict[str, Any]]) -> None:
    """Raise ValueError when the rows hold flights of more than one sensor: a table pairs and
    pools flights by world and seed, and would mix the sensors' contexts (a row without a sensor
    is an older one, flown with ``planar_360``)."""
    sensors = sorted({str(row.get("config", {}).get("sensor", "planar_360")) for row in rows})
    if len(sensors) > 1:
        raise ValueError(
            f"flights of {len(sensors)} sensors {sensors} in one file: sweep each sensor to its "
            "own --out and table them apart"
        )


def done_keys(path: str | Path, retry_errors: bool = False) -> set[str]:
    """Keys to skip on resume: every recorded episode, or only the successful runs with
    ``retry_errors`` (an episode that raised is then flown again)."""
    rows = latest_rows(read_rows(path))
    return {r["key"] for r in rows if not (retry_errors and r.get("status") == "error")}


class ResultsWriter:
    """Appends rows to a JSONL file, one flushed (and fsynced) line per episode.

    Opening it takes the file's lock (FileBusyError at once if another sweep writes it) and
    repairs the tail, so rows read afterwards are what resuming may skip. The file itself is
    created by the first append.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._lock = WriterLock(self.path, "results file")
        self._lock.acquire()
        try:
            self._repair_tail()
        except BaseException:
            self._lock.release()
            raise
        self._file: Any = None

    def _repair_tail(self) -> None:
        if not self.path.exists() or self.path.stat().st_size == 0:
            return
        data = self.path.read_bytes()
        if data.endswith(b"\n"):
            return
        cut = data.rfind(b"\n") + 1
        if _is_row(data[cut:]):  # a complete row whose newline was never written: keep it
            with open(self.path, "ab") as f:
                f.write(b"\n")
            return
        with open(self.path, "r+b") as f:
            f.truncate(cut)
        print(
            f"sweep: {self.path}: dropped an unfinished last line ({len(data) - cut} bytes, the "
            "write of a killed sweep); its episode is flown again",
            file=sys.stderr,
            flush=True,
        )

    def append(self, row: dict[str, Any]) -> None:
        if self._file is None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = open(self.path, "a", encoding="utf-8")
        self._file.write(strict_json.dumps(row, separators=(",", ":")) + "\n")
        self._file.flush()
        os.fsync(self._file.fileno())

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None
        self._lock.release()

    def __enter__(self) -> ResultsWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
