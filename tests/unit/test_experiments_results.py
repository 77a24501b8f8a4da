"""The JSONL results file: append/flush, a killed writer's partial line, resume keys."""

from __future__ import annotations

import json

import pytest

from cgsim.errors import ConfigError
from cgsim.experiments.results import ResultsWriter, done_keys, latest_rows, read_rows


def row(key: str, status: str = "ok") -> dict:
    return {"key": key, "status": status, "outcome": "goal" if status == "ok" else None}


def test_append_read_and_partial_tail(tmp_path):
    path = tmp_path / "r.jsonl"
    with ResultsWriter(path) as w:
        w.append(row("a"))
        w.append(row("b", "error"))
        # readable by another process before close: each row is flushed
        assert [r["key"] for r in read_rows(path)] == ["a", "b"]
    with open(path, "a") as f:  # a sweep killed in the middle of a write
        f.write('{"key": "c", "stat')
    assert [r["key"] for r in read_rows(path)] == ["a", "b"]
    assert done_keys(path) == {"a", "b"}
    assert done_keys(path, retry_errors=True) == {"a"}
    with ResultsWriter(path) as w:  # resuming cuts the partial line off first
        w.append(row("c"))
    lines = path.read_text().splitlines()
    assert len(lines) == 3 and json.loads(lines[-1])["key"] == "c"


def test_latest_row_wins_and_corrupt_middle_raises(tmp_path):
    rows = [row("a", "error"), row("b"), row("a")]
    latest = latest_rows(rows)
    assert [r["key"] for r in latest] == ["b", "a"] and latest[1]["status"] == "ok"
    path = tmp_path / "bad.jsonl"
    path.write_text('{"key": "a"}\nnot json\n{"key": "b"}\n')
    with pytest.raises(ConfigError, match="line 2"):
        read_rows(path)
    assert read_rows(tmp_path / "missing.jsonl") == []


def test_rows_are_strict_json(tmp_path):
    import math

    import numpy as np

    path = tmp_path / "r.jsonl"
    with ResultsWriter(path) as w:
        w.append(
            {
                "key": "a",
                "summary": {"shortest_path_m": math.inf, "spl": np.float32(0.5)},
                "series": {"n_eff": [1.0, math.nan]},
            }
        )

    def refuse(name):
        raise ValueError(name)

    (line,) = path.read_text().splitlines()
    row = json.loads(line, parse_constant=refuse)
    assert row["summary"] == {"shortest_path_m": None, "spl": 0.5}
    assert row["series"]["n_eff"] == [1.0, None]
