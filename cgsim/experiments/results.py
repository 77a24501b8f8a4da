"""The JSONL results file: one row per finished episode, appended and flushed as each one ends.

A sweep killed mid-write leaves at most one partial last line; readers skip it and the next
append cuts it off first, so a resumed sweep continues a clean file.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from cgsim import strict_json
from cgsim.errors import ConfigError

ROW_VERSION = 1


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
        except json.JSONDecodeError:
            if number == len(lines):  # the unfinished write of a killed sweep
                break
            raise ConfigError(f"{path}: line {number} is not a JSON results row") from None
        if not isinstance(row, dict) or "key" not in row:
            raise ConfigError(f"{path}: line {number} is not a results row (no 'key')")
        rows.append(row)
    return rows


def latest_rows(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per episode key, the last written (a retried episode replaces its error row)."""
    by_key: dict[str, dict[str, Any]] = {}
    for row in rows:
        by_key.pop(row["key"], None)
        by_key[row["key"]] = row
    return list(by_key.values())


def done_keys(path: str | Path, retry_errors: bool = False) -> set[str]:
    """Keys to skip on resume: every recorded episode, or only the successful runs with
    ``retry_errors`` (an episode that raised is then flown again)."""
    rows = latest_rows(read_rows(path))
    return {r["key"] for r in rows if not (retry_errors and r.get("status") == "error")}


class ResultsWriter:
    """Appends rows to a JSONL file, one flushed (and fsynced) line per episode."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._trim_partial_tail()
        self._file = open(self.path, "a", encoding="utf-8")

    def _trim_partial_tail(self) -> None:
        if not self.path.exists() or self.path.stat().st_size == 0:
            return
        data = self.path.read_bytes()
        if data.endswith(b"\n"):
            return
        with open(self.path, "r+b") as f:
            f.truncate(data.rfind(b"\n") + 1)

    def append(self, row: dict[str, Any]) -> None:
        self._file.write(strict_json.dumps(row, separators=(",", ":")) + "\n")
        self._file.flush()
        os.fsync(self._file.fileno())

    def close(self) -> None:
        self._file.close()

    def __enter__(self) -> ResultsWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
