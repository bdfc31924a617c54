"""Study tables are written like every other output: atomically, with the usual permissions."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from mrms.studies.network_report import read_network_csv, write_network_csv
from mrms.studies.report import read_csv, write_csv


def _mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


@pytest.fixture
def umask_022():  # type: ignore[no-untyped-def]
    old = os.umask(0o022)
    yield 0o644
    os.umask(old)


def test_study_csvs_get_the_usual_permissions(tmp_path: Path, umask_022: int) -> None:
    # a private temporary file (mkstemp: 0600) renamed into place would stay 0600
    row = {"study": "dof", "arm": "chain-2", "dof": 2, "n_followers": 4, "topology": "paper5",
           "controller": "neuro", "duration_s": 1.0, "dt_s": 0.002, "sync_rms": 0.01,
           "sync_rms_per_entry": 0.0025, "sync_max": 0.02, "tracking_rms_rad": 1e-3,
           "tracking_max_rad": 2e-3, "wall_s": 1.5, "diverged": False}
    scaling = write_csv([row], tmp_path / "new" / "s.csv")
    network = write_network_csv([{"study": "delay", "x": 0.01, "synchronized": True}],
                                tmp_path / "n.csv")
    assert _mode(scaling) == _mode(network) == umask_022
    assert read_csv(scaling) == [row]
    assert read_network_csv(network)[0]["synchronized"] is True
    assert not [p.name for p in tmp_path.rglob(".*")]                   # no temporary left


def test_write_rows_leaves_missing_entries_empty(tmp_path: Path) -> None:
    from mrms.studies.report import write_rows

    path = write_rows([{"a": 1}, {"b": "x"}], ["a", "b"], tmp_path / "t.csv")
    assert path.read_text(encoding="utf-8") == "a,b\n1,\n,x\n"
