"""Writer details: scan encodings (level, tilted, other), rate limit, config errors, protocol."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cgsim.errors import ConfigError
from cgsim.record import McapRecorder, RecorderConfig, read_log
from cgsim.record.scan_plane import fit_scan_plane, quat_wxyz_to_rotation, rotation_to_quat_wxyz
from cgsim.run.recorder import NullRecorder, Recorder, TeeRecorder
from cgsim.world.grid import OccupancyMap

MAP = OccupancyMap(np.eye(8, dtype=bool), 0.5, (1.0, -2.0), "diag")


def _recorder(path, **cfg) -> McapRecorder:
    rec = McapRecorder(path, RecorderConfig(**cfg))
    rec.start({"world": "diag", "seed": 1}, MAP, 1.5)
    return rec


def _ring(n: int, tilt_rad: float = 0.0) -> np.ndarray:
    a = np.linspace(-np.pi, np.pi, n, endpoint=False)
    d = np.column_stack([np.cos(a), np.sin(a), np.zeros(n)])
    c, s = np.cos(tilt_rad), np.sin(tilt_rad)
    return d @ np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]).T  # pitched about y


def test_scans_level_tilted_and_irregular_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    irregular = rng.normal(size=(50, 3))
    irregular /= np.linalg.norm(irregular, axis=1, keepdims=True)
    scans = [_ring(360), _ring(90, 0.2), irregular]
    ranges = [rng.uniform(0.1, 4.9, len(d)) for d in scans]
    rec = _recorder(tmp_path / "s.mcap")
    for i, (d, r) in enumerate(zip(scans, ranges, strict=True)):
        r[::7] = 5.0  # misses at max range
        rec.log_scan(0.2 * i, np.array([1.0, 2.0, 1.0]), d, r, 5.0)  # at scan_period_s
    rec.close({})
    log = read_log(tmp_path / "s.mcap")
    for frame, d, r in zip(log.scans, scans, ranges, strict=True):
        np.testing.assert_allclose(frame.dirs_w, d, atol=1e-6 if frame is log.scans[2] else 1e-9)
        np.testing.assert_allclose(frame.ranges_m, r, rtol=1e-6)
        np.testing.assert_array_equal(frame.hit, r < 5.0)
        assert frame.max_range_m == 5.0
    assert fit_scan_plane(scans[1]) is not None and fit_scan_plane(irregular) is None


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(lambda v: np.linalg.norm(v) > 0.1))
def test_quaternion_rotation_round_trip(v):
    q = np.asarray(v) / np.linalg.norm(v)
    r = quat_wxyz_to_rotation(q)
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
    back = rotation_to_quat_wxyz(r)
    assert min(np.abs(back - q).max(), np.abs(back + q).max()) < 1e-9  # q and -q: one rotation


def test_state_rate_limited_to_state_period(tmp_path):
    rec = _recorder(tmp_path / "r.mcap", state_period_s=0.01)
    z3, q = np.zeros(3), np.array([1.0, 0, 0, 0])
    for k in range(501):  # 1 s at 500 Hz
        rec.log_state(k / 500, z3, q, z3, z3, z3, np.zeros(4))
    rec.close({})
    assert len(read_log(tmp_path / "r.mcap").states) == 101  # 100 Hz, both ends


def test_existing_file_is_not_overwritten(tmp_path):
    path = tmp_path / "x.mcap"
    path.write_bytes(b"keep me")
    with pytest.raises(ConfigError, match="exists"):
        McapRecorder(path).start({}, MAP, 1.0)
    assert path.read_bytes() == b"keep me"


@pytest.mark.parametrize(
    "field, value",
    [
        ("flush_period_s", 0.0),
        ("compression", "gzip"),
        ("state_period_s", -1.0),
        ("sample_quantum_m", 0.0),
        ("max_flown_points", 1),
    ],
)
def test_bad_config_names_field_and_value(field, value):
    with pytest.raises(ConfigError, match=field) as exc:
        RecorderConfig(**{field: value})
    assert str(value) in str(exc.value)


def test_bad_calls_raise(tmp_path):
    rec = _recorder(tmp_path / "b.mcap")
    with pytest.raises(ValueError, match="level"):
        rec.log_text(0.0, "loud", "x")
    with pytest.raises(ValueError, match="grid name"):
        rec.log_grid(0.0, "../etc", np.zeros((2, 2)), 0.1, (0, 0))
    with pytest.raises(ValueError, match=">= 0"):
        rec.log_metrics(-1.0, {"a": 1.0})
    rec.log_metrics(0.5, {"nan_metric": float("nan")})
    rec.close({"ok": True})
    t, v = read_log(tmp_path / "b.mcap").metrics["nan_metric"]
    assert t.tolist() == [0.5] and np.isnan(v[0])


def test_recorders_satisfy_protocol():
    for r in (NullRecorder(), TeeRecorder(), McapRecorder("unused.mcap")):
        assert isinstance(r, Recorder)


def test_telemetry_is_what_json_writes():
    """The state log's telemetry, formatted in one string operation, is json.dumps' output;
    values json cannot write as plain numbers (nan, inf) and other lengths go through json."""
    import json

    from cgsim.record.encoders import telemetry_json as _telemetry_json

    rng = np.random.default_rng(5)
    cases = [
        (rng.normal(size=3).tolist(), rng.normal(size=3).tolist(), rng.uniform(0, 0.2, 4).tolist()),
        ([0.0, -0.0, 1e-300], [1e300, 2.5, -3.0], [0.1, 0.2, 0.3, 0.4]),
        ([float("nan"), 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0, float("inf")]),
        ([1.0, 2.0], [0.0, 0.0, 0.0], [0.1] * 6),
    ]
    for vel, setpoint_vel, thrust in cases:
        expected = {"vel_w": vel, "setpoint_vel_w": setpoint_vel, "motor_thrust_n": thrust}
        assert _telemetry_json(vel, setpoint_vel, thrust) == json.dumps(expected).encode()
