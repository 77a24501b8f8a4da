"""Episode-by-episode and per-group comparison of `cgsim check`: verdicts, paired tests, errors.

Rows here carry only the fields the comparison reads (the integration test uses flown ones).
"""

from __future__ import annotations

import copy

import pytest

from cgsim.errors import ConfigError
from cgsim.experiments.check.compare import (
    BETTER,
    MISSING,
    NEW,
    NO_DATA,
    UNCHANGED,
    WORSE,
    check_rows,
    compare,
)
from cgsim.experiments.check.config import CheckSettings, Tolerance


def row(seed: int, outcome: str = "goal", path: float = 20.0, planner: str = "cn") -> dict:
    spl = 15.0 / path if outcome == "goal" else 0.0
    return {
        "key": f"w|{planner}|seed={seed}|ic=0|abc",
        "config": {"family": "dead_end", "planner": planner, "initial_context_fraction": 0.0},
        "status": "ok",
        "outcome": outcome,
        "summary": {"path_length_m": path, "spl": round(spl, 4), "flight_time_s": path * 1.1},
    }


def error_row(seed: int) -> dict:
    out = row(seed)
    out.update(status="error", outcome=None, summary=None)
    out["error"] = {"type": "RuntimeError", "message": "boom"}
    return out


def scaled(rows: list[dict], factor: float) -> list[dict]:
    """The same episodes with paths (and so SPL and times) ``factor`` times as long."""
    return [
        row(i, r["outcome"], r["summary"]["path_length_m"] * factor) for i, r in enumerate(rows)
    ]


def aggregate(comparison, metric: str, planner: str = "cn"):
    (found,) = [a for a in comparison.aggregates if a.metric == metric and a.group[2] == planner]
    return found


def test_same_rows_are_all_unchanged() -> None:
    rows = [row(i, path=18.0 + i) for i in range(4)] + [row(4, "timeout")]
    comparison = compare(rows, copy.deepcopy(rows), CheckSettings())
    assert not comparison.regression
    assert comparison.counts()[UNCHANGED] == 5
    for a in comparison.aggregates:
        assert a.verdict == UNCHANGED and a.change == 0 and a.p_value == 1.0, a


def test_longer_paths_fail_episodes_and_group_with_a_significant_signed_rank_test() -> None:
    base = [row(i, path=16.0 + i) for i in range(8)]
    now = scaled(base, 1.25)  # the baseline is 20 % shorter than now
    comparison = compare(base, now, CheckSettings())
    assert comparison.regression
    assert all(e.verdict == WORSE and e.fails for e in comparison.episodes)
    assert "path_length_m" in comparison.episodes[0].reasons[0]
    length = aggregate(comparison, "path_length_m")
    assert length.verdict == WORSE and length.fails and length.n == 8
    assert length.change == pytest.approx(0.25 * (16 + 23) / 2)
    # 8 pairs, all worse: the exact two-sided signed-rank p is 2 / 2^8
    assert length.p_value == pytest.approx(2 / 256) and length.significant
    assert 0 < length.ci_low <= length.change <= length.ci_high
    assert aggregate(comparison, "success_rate").verdict == UNCHANGED


def test_shorter_paths_are_better_and_do_not_fail() -> None:
    base = [row(i, path=20.0) for i in range(3)]
    comparison = compare(base, scaled(base, 0.8), CheckSettings())
    assert not comparison.regression
    assert {e.verdict for e in comparison.episodes} == {BETTER}
    assert aggregate(comparison, "path_length_m").verdict == BETTER


def test_tolerance_is_a_bound_not_a_trigger() -> None:
    base = [row(0, path=20.0)]
    settings = CheckSettings(
        tolerances={
            "success_rate": Tolerance(0.0),
            "path_length_m": Tolerance(0.05, relative=True),
            "spl": Tolerance(1.0),
            "flight_time_s": Tolerance(1.0, relative=True),
        }
    )
    at_bound = compare(base, [row(0, path=21.0)], settings)  # exactly 5 % longer
    assert not at_bound.regression and at_bound.episodes[0].verdict == UNCHANGED
    beyond = compare(base, [row(0, path=21.01)], settings)
    assert beyond.regression and beyond.episodes[0].verdict == WORSE


def test_one_success_lost_fails_episode_and_group_with_the_exact_sign_test() -> None:
    base = [row(i) for i in range(5)]
    now = copy.deepcopy(base)
    now[2] = row(2, "timeout")
    comparison = compare(base, now, CheckSettings())
    assert comparison.regression
    failed = [e for e in comparison.episodes if e.fails]
    assert [e.key for e in failed] == [base[2]["key"]]
    assert failed[0].reasons[0] == "success lost: goal -> timeout"
    rate = aggregate(comparison, "success_rate")
    assert rate.verdict == WORSE and rate.fails
    assert rate.baseline == 1.0 and rate.current == pytest.approx(0.8)
    assert rate.p_value == 1.0 and not rate.significant  # one discordant pair: p = 1
    # path length and time are compared over the pairs that reached the goal in both
    assert aggregate(comparison, "path_length_m").n == 4
    # five of five lost: exact sign test p = 2 / 2^5
    all_lost = compare(base, [row(i, "collision") for i in range(5)], CheckSettings())
    assert aggregate(all_lost, "success_rate").p_value == pytest.approx(2 / 32)


def test_require_significance_and_report_mode() -> None:
    base = [row(i, path=20.0) for i in range(3)]
    now = scaled(base, 1.25)
    lenient = CheckSettings(require_significance=True, episode_metrics_fail=False)
    comparison = compare(base, now, lenient)
    length = aggregate(comparison, "path_length_m")
    # three pairs cannot reach p < 0.05 (exact two-sided minimum 0.25): shown, not failed
    assert length.verdict == WORSE and not length.significant and not length.fails
    assert all(e.verdict == WORSE and not e.fails for e in comparison.episodes)
    assert not comparison.regression


def test_episodes_in_one_file_only_are_reported() -> None:
    base = [row(0), row(1)]
    now = [row(1), row(2)]
    comparison = compare(base, now, CheckSettings())
    verdicts = {e.key: e.verdict for e in comparison.episodes}
    assert verdicts == {row(0)["key"]: MISSING, row(1)["key"]: UNCHANGED, row(2)["key"]: NEW}
    assert comparison.regression  # a baseline episode that was not flown cannot pass
    only_new = compare([row(1)], now, CheckSettings())
    assert not only_new.regression and only_new.counts()[NEW] == 1
    assert aggregate(only_new, "path_length_m").n == 1  # pairs only


def test_errors_compare_as_outcomes() -> None:
    now_error = compare([row(0)], [error_row(0)], CheckSettings())
    assert now_error.regression and now_error.episodes[0].verdict == WORSE
    assert "RuntimeError: boom" in now_error.episodes[0].reasons[0]
    both = compare([error_row(0)], [error_row(0)], CheckSettings())
    assert not both.regression and both.episodes[0].verdict == UNCHANGED
    fixed = compare([error_row(0)], [row(0)], CheckSettings())
    assert not fixed.regression and fixed.episodes[0].verdict == BETTER
    # a group with no flight that reached the goal in both has nothing to compare its paths on
    failing = compare([row(0, "timeout")], [row(0, "timeout")], CheckSettings())
    assert aggregate(failing, "path_length_m").verdict == NO_DATA


def test_groups_are_per_planner() -> None:
    base = [row(0), row(0, planner="oracle", path=15.0)]
    now = [row(0), row(0, planner="oracle", path=19.0)]
    comparison = compare(base, now, CheckSettings())
    assert aggregate(comparison, "path_length_m", "cn").verdict == UNCHANGED
    assert aggregate(comparison, "path_length_m", "oracle").verdict == WORSE


def test_verdict_is_deterministic() -> None:
    base = [row(i, path=15.0 + 3 * i) for i in range(6)]
    now = [row(i, path=15.5 + 2.5 * i + (i % 2)) for i in range(6)]
    first = [a.to_dict() for a in compare(base, now, CheckSettings()).aggregates]
    second = [a.to_dict() for a in compare(base, now, CheckSettings()).aggregates]
    assert first == second


@pytest.mark.parametrize(
    ("edit", "named"),
    [
        (lambda r: r.pop("key"), "'key'"),
        (lambda r: r.update(status="done"), "'status' = 'done'"),
        (lambda r: r.update(outcome=3), "'outcome' = 3"),
        (lambda r: r.update(summary=None), "'summary' = None"),
        (lambda r: r["summary"].update(spl="high"), "'summary.spl' = 'high'"),
        (lambda r: r["summary"].pop("path_length_m"), "'summary.path_length_m' = None"),
    ],
)
def test_bad_rows_name_episode_and_field(edit, named: str) -> None:
    bad = row(0)
    edit(bad)
    with pytest.raises(ConfigError) as info:
        check_rows([row(1), bad], "base.jsonl")
    assert str(info.value).startswith("base.jsonl: ") and named in str(info.value)
