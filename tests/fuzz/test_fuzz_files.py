"""Files cgsim writes and reads back, damaged: results JSONL, predictor checkpoints, MCAP logs.
Each is read, or refused with a CgsimError; a results file repaired for resuming keeps every
complete row."""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import pytest
import torch
from fuzz_support import clean, damaged, fuzz_settings
from hypothesis import given
from hypothesis import strategies as st

from cgsim.errors import CgsimError
from cgsim.experiments.report import write_report
from cgsim.experiments.results import ResultsWriter, read_rows
from cgsim.predict.config import ModelConfig, PredictorConfig
from cgsim.predict.diffusion import load_checkpoint, save_checkpoint
from cgsim.predict.model import DenoiserUNet
from cgsim.record import McapRecorder, log_info, read_log, recover
from cgsim.record.synthetic import SyntheticFlightConfig, replay_events, synthetic_events

ROW_VALUES = st.one_of(
    st.none(), st.booleans(), st.integers(-5, 5), st.floats(), st.text(max_size=5)
)
ROWS = st.lists(
    st.fixed_dictionaries(
        {"key": st.text(min_size=1, max_size=6)},
        optional={"status": st.sampled_from(["ok", "error", 3]), "outcome": ROW_VALUES},
    ),
    max_size=5,
)


def complete_rows(raw: bytes) -> list[dict]:
    """The rows a reader must find: every JSON line that is a row and ends with a newline, or
    is the last line (a row whose newline never reached the disk)."""
    rows = []
    for line in raw.split(b"\n"):
        try:
            row = json.loads(line)
        except (ValueError, RecursionError):
            continue
        if isinstance(row, dict) and "key" in row:
            rows.append(row)
    return rows


@pytest.mark.fuzz
@fuzz_settings(60)
@given(ROWS, st.data())
def test_results_files(rows, data) -> None:
    text = "".join(json.dumps(r) + "\n" for r in rows).encode()
    raw = damaged(text, data) if data.draw(st.booleans(), label="damage") else text
    with tempfile.TemporaryDirectory() as name:
        path = Path(name) / "r.jsonl"
        path.write_bytes(raw)
        if clean(lambda: read_rows(path)) == "error":
            return  # a damaged middle line: named, never guessed around
        before = read_rows(path)
        assert before == complete_rows(raw)  # a last row without its newline counts
        with ResultsWriter(path):
            pass  # what a resumed sweep does first: repair the tail
        assert read_rows(path) == before  # no complete row lost
        assert path.read_bytes().endswith(b"\n") or not path.read_bytes()


def row_with(summary: object, **fields: object) -> dict:
    return {
        "key": "k",
        "status": "ok",
        "outcome": "goal",
        "config": {"world": "w", "planner": "p"},
        "summary": summary,
        **fields,
    }


# rows a results file may hold (only "key" is checked on reading) that crash `cgsim report`
ODD_ROWS = {
    "no outcome": {"key": "k", "status": "ok", "config": {"world": "w", "planner": "p"}},
    "no summary": row_with(None),
    "summary without spl": row_with({"path_length_m": 1.0}),
    "text as a number": row_with({"spl": "", "path_length_m": 1.0, "success": True}),
    "mixed world names": row_with({"spl": 1.0}, config={"world": True, "planner": "p"}),
}


@pytest.mark.parametrize("row", list(ODD_ROWS.values()), ids=list(ODD_ROWS))
def test_report_of_an_odd_row_is_a_clean_error(tmp_path, row) -> None:
    path = tmp_path / "r.jsonl"
    good = row_with({"spl": 1.0, "path_length_m": 2.0, "success": True}, key="good")
    path.write_text(json.dumps(good) + "\n" + json.dumps(row) + "\n")
    clean(lambda: write_report(path, tmp_path / "report"))


@pytest.fixture(scope="module")
def checkpoint_bytes() -> bytes:
    cfg = PredictorConfig(model=ModelConfig(base_channels=4, time_dim=4, tile=16))
    cfg.sampler.stride = 8
    with tempfile.TemporaryDirectory() as name:
        path = Path(name) / "p.pt"
        save_checkpoint(path, DenoiserUNet(cfg.model), cfg, {"step": 1})
        return path.read_bytes()


@fuzz_settings(40)
@given(st.data())
def test_damaged_checkpoints(checkpoint_bytes, data) -> None:
    bad = damaged(checkpoint_bytes, data)
    with tempfile.TemporaryDirectory() as name:
        path = Path(name) / "p.pt"
        path.write_bytes(bad)
        if bad != checkpoint_bytes:
            # a change the zip container does not notice must still fail the checksum
            outcome = clean(lambda: load_checkpoint(path, torch.device("cpu")))
            assert outcome == "error" or _same_weights(bad, checkpoint_bytes)


def _same_weights(a: bytes, b: bytes) -> bool:
    """Damage outside the weights (e.g. in zip padding) may leave a loadable, correct file."""
    with tempfile.TemporaryDirectory() as name:
        pa, pb = Path(name) / "a.pt", Path(name) / "b.pt"
        pa.write_bytes(a)
        pb.write_bytes(b)
        cpu = torch.device("cpu")
        wa, wb = (load_checkpoint(p, cpu)[0].state_dict() for p in (pa, pb))
        return wa.keys() == wb.keys() and all(torch.equal(wa[k], wb[k]) for k in wa)


@pytest.fixture(scope="module")
def log_bytes() -> bytes:
    with tempfile.TemporaryDirectory() as name:
        path = Path(name) / "f.mcap"
        replay_events(McapRecorder(path), synthetic_events(SyntheticFlightConfig(duration_s=1.0)))
        return path.read_bytes()


@fuzz_settings(25)
@given(st.data())
def test_damaged_logs(log_bytes, data) -> None:
    with tempfile.TemporaryDirectory() as name:
        path = Path(name) / "f.mcap"
        path.write_bytes(damaged(log_bytes, data))
        clean(lambda: log_info(path))
        clean(lambda: read_log(path))
        try:
            recover(path, Path(name) / "out.mcap")
        except CgsimError:
            return
        clean(lambda: read_log(Path(name) / "out.mcap"))
