"""The report's verdicts and sentences follow its numbers (issue 15 acceptance): change
one run's number in a fixture and the text that depends on it changes."""

from __future__ import annotations

import copy
import re

import pytest

from mrms.reproduce.paper_data import PAPER_TABLE1_KP
from mrms.reproduce.report import ReportData, fall_then_rise, render_report, synchronized
from mrms.reproduce.runs import paper_runs


def _summary(rms: float, status: str = "ok", sync: bool | None = None) -> dict:
    return {"status": status, "error": "", "sync_error_rms_window": rms,
            "sync_error_max_window": 1.5 * rms, "sync_error_l2_window": 3 * rms,
            "synchronized": (rms <= 0.0628) if sync is None else sync}


@pytest.fixture()
def data() -> ReportData:
    """Every run of the reproduction, with numbers shaped like the real ones: the line
    estimator falls monotonically with Kp, the grid falls then rises."""
    s = {spec.name: _summary(0.04) for spec in paper_runs(False)}
    for k, kp in enumerate(PAPER_TABLE1_KP):
        for rate in ("direct", "inverse"):
            s[f"table1-kp{kp:g}-{rate}"] = _summary(0.05 - 0.001 * k)        # min at Kp = 6
            s[f"table1-kp{kp:g}-{rate}-grid"] = _summary(0.01 + 0.001 * abs(k - 5))  # min at 3
        s[f"kprest-kp{kp:g}-direct"] = _summary(0.1 - 0.005 * k)
        s[f"kprest-kp{kp:g}-direct-grid"] = _summary(0.02 + 0.002 * abs(k - 4))
    s["paper-case1-direct"] = _summary(0.0437)
    s["paper-case1-direct-grid"] = _summary(0.0064)
    s["paper-case4-high-direct"] = _summary(1.315)
    s["paper-case4-high-direct-grid"] = _summary(0.0047)
    s["paper-case3"] = _summary(0.4885)
    s["plant1.1-direct"] = _summary(0.0366)
    return ReportData(summaries=s)


def _line(text: str, start: str) -> str:
    found = [ln for ln in text.splitlines() if ln.startswith(start)]
    assert len(found) == 1, (start, found)
    return found[0]


CASE4_LINE = "* **Both leader frequencies of Case 4 stay synchronized** (rate Γ)"
KP_LINE = "* **Errors first fall then rise with Kp** (rate Γ)"


def test_verdicts_follow_the_numbers(data: ReportData) -> None:
    text = render_report(data)
    line_part, grid_part = text.split("### With the grid estimator")
    assert "does not hold" in _line(line_part, CASE4_LINE)
    assert ": holds" in _line(grid_part.split("## Cases")[0], CASE4_LINE)
    assert "does not hold — minimum RMS 0.039 at Kp = 6" in _line(line_part, KP_LINE)
    assert ": holds — minimum RMS 0.01 at Kp = 3" in _line(grid_part.split("##")[0], KP_LINE)
    assert "Fall then rise holds in 2 of 4 columns." in text
    assert "cannot be judged" not in text
    assert re.search(r"Case 4 at 1\.5 Hz, line vs grid\.\*\* RMS 1\.315 \(synchronized no\) "
                     r"with the line, 0\.0047 \(synchronized yes\) with the grid: the grid "
                     r"lowers it 280× and synchronizes the team", text)


def test_changing_one_number_changes_the_verdict_text(data: ReportData) -> None:
    before = render_report(data)
    changed = copy.deepcopy(data)
    # Kp = 0.5 of the line sweep now far above the rest: the minimum becomes interior
    changed.summaries["table1-kp0.5-direct"]["sync_error_rms_window"] = 97.08
    changed.summaries["table1-kp6-direct"]["sync_error_rms_window"] = 0.06
    after = render_report(changed)
    assert "does not hold" in _line(before.split("### With the grid")[0], KP_LINE)
    assert ": holds — minimum RMS 0.04 at Kp = 5.5" in _line(after.split("### With the grid")[0],
                                                             KP_LINE)
    assert "Fall then rise holds in 3 of 4 columns." in after
    # the grid's Case 4 at 1.5 Hz no longer synchronized: claim and discussion change
    changed = copy.deepcopy(data)
    changed.summaries["paper-case4-high-direct-grid"] = _summary(0.1)
    after = render_report(changed)
    grid_part = after.split("### With the grid estimator")[1].split("## Cases")[0]
    assert "does not hold" in _line(grid_part, CASE4_LINE)
    assert "and synchronizes the team" not in after.split("Case 4 at 1.5 Hz, line vs grid")[1]
    assert "but does not synchronize the team" in after
    # the conventional law no longer 3x worse than the neuro law on its own plant
    changed = copy.deepcopy(data)
    changed.summaries["plant1.1-direct"]["sync_error_rms_window"] = 0.2
    after = render_report(changed)
    start = ("* **The conventional law leaves clearly larger residual errors** (vs the neuro "
             "law, rate Γ, the same plant × 1.1)")
    assert ": holds" in _line(before.split("### With the grid")[0], start)
    assert "does not hold — RMS 0.4885 vs 0.2" in _line(after.split("### With the grid")[0],
                                                        start)


def test_missing_and_failed_runs_are_not_judged(data: ReportData) -> None:
    data.summaries["paper-case4-low-direct"] = {"status": "error", "error": "boom"}
    text = render_report(data)
    assert "cannot be judged" in _line(text.split("### With the grid")[0], CASE4_LINE)
    assert "**1 of" in text and "| paper-case4-low-direct | boom |" in text


def test_judgement_helpers() -> None:
    assert fall_then_rise([3.0, 1.0, 2.0]) == (True, 1)
    assert fall_then_rise([3.0, 1.0, 1.05]) == (False, 1)      # the rise is within the margin
    assert fall_then_rise([1.0, 2.0, 3.0]) == (False, 0)
    assert fall_then_rise([1.0, float("nan")]) == (None, -1)
    assert synchronized({"status": "ok", "sync_error_rms_window": 0.01}) is True
    assert synchronized({"status": "ok", "sync_error_rms_window": 0.1}) is False
    assert synchronized({"status": "ok", "synchronized": False,
                         "sync_error_rms_window": 0.01}) is False      # the verdict decides
    assert synchronized({"status": "error"}) is None and synchronized(None) is None


def test_limits_section_follows_the_limit_reports(data: ReportData) -> None:
    data.arm_limits = {"velocity": 10.0, "lower": -3.1416, "upper": 3.1416,
                       "divergence_bound": 1000.0}
    text = render_report(data)
    assert "100× the paper arm's velocity limit (10 rad/s)" in text
    assert "These runs carry no limit report" in text
    data.limits = {"paper-case1-direct": {"velocity": 0.2, "effort": 0.05,
                                          "position_exceeded": False},
                   "paper-case4-high-direct": {"velocity": 1.3, "effort": 0.1,
                                               "position_exceeded": True}}
    text = render_report(data)
    assert ("over the 2 case runs, the largest peak |q̇|/q̇_max is 1.3 "
            "(paper-case4-high-direct)") in text
    assert "1 leave the position limits (paper-case4-high-direct)" in text
