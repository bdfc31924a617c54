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


def test_both_study_tables_are_read_by_one_reader(tmp_path: Path) -> None:
    from mrms.studies.report import read_rows, write_rows

    path = write_rows([{"name": "a", "n": 3, "ok": True, "x": 0.5},
                       {"name": "b", "n": 4, "ok": False, "x": float("nan")},
                       {"name": "c"}], ["name", "n", "ok", "x"], tmp_path / "t.csv")
    rows = read_rows(path, text=("name",), ints=("n",), flags=("ok",))
    assert rows[0] == {"name": "a", "n": 3, "ok": True, "x": 0.5}
    assert rows[1]["ok"] is False and rows[1]["x"] != rows[1]["x"]          # NaN back
    assert rows[2]["n"] is None and rows[2]["ok"] is None and rows[2]["x"] != rows[2]["x"]
    # the network reader: a flag the row did not have stays unknown
    net = write_network_csv([{"study": "delay", "x": 0.01}], tmp_path / "n.csv")
    assert read_network_csv(net)[0]["synchronized"] is None


@pytest.mark.parametrize(("text", "match"), [
    ("study,dof,diverged,wall_s\ndof,two,False,1.0\n", r"line 2, column 'dof': 'two' is not an "
                                                       r"integer"),
    ("study,dof,diverged,wall_s\ndof,2,maybe,1.0\n",
     r"line 2, column 'diverged': 'maybe' is not True or False"),
    ("study,dof,diverged,wall_s\ndof,2,False,1.0\ndof,2,False,fast\n",
     r"line 3, column 'wall_s': 'fast' is not a number"),
    ("study,dof,diverged,wall_s\ndof,2,False\n", r"line 2 does not have one cell per column of "
                                                 r"the header \(4\)"),
    ("study,dof,diverged,wall_s\ndof,2,False,1.0,9\n", r"line 2 does not have one cell per "
                                                       r"column"),
])
def test_a_damaged_study_table_names_the_line_and_column(tmp_path: Path, text: str,
                                                          match: str) -> None:
    from mrms.errors import ResultFileError

    path = tmp_path / "s.csv"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ResultFileError, match=r"s\.csv: " + match):
        read_csv(path)
