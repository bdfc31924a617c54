"""Issue 14's acceptance on the registry: a team of the arm with nothing but the arm, a
topology and the around-home path synchronizes inside its limits, or says which limit
prevents it. A few arms in the default set (each about a second with the compiled
loop); every registry arm (chain-N up to 16) in the slow set. The vendor corpus:
tests/corpus/test_sync.py; the table of docs/tuning.md: tests/corpus/sync_table.py.
"""

from __future__ import annotations

import pytest

from mrms.studies.sync import ACCEPTANCE_RMS, REGISTRY_ARMS, acceptance, sync_row

DEFAULT_SET = ("paper-2link", "ur5", "chain-16")


def check(row: dict) -> None:
    """The acceptance for one table row."""
    ok, why = acceptance(row)
    assert ok, why
    if row["meets_acceptance"]:  # the flag agrees with the numbers
        assert row["synchronized"] and row["rms"] <= ACCEPTANCE_RMS
        assert not row["peak_torque_ratio"] > 1.0


@pytest.mark.parametrize("arm", DEFAULT_SET)
def test_a_bare_team_synchronizes(arm: str) -> None:
    row = sync_row(arm, arm)
    check(row)
    assert row["meets_acceptance"], row


@pytest.mark.slow
@pytest.mark.parametrize("arm", [a for a in REGISTRY_ARMS if a not in DEFAULT_SET])
def test_every_registry_arm(arm: str) -> None:
    check(sync_row(arm, arm))
