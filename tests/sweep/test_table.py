"""The sweep CSV: exact values, one line per row, repair of torn tails, resume guards."""

from __future__ import annotations

import logging
import os
from pathlib import Path

import pytest

from mrms.errors import ConfigError
from mrms.results.result import Result
from mrms.sweep.table import (
    SweepTable,
    format_value,
    metric_names,
    parse_cell,
    read_table,
    sidecar_path,
)

COLS = ["point", "replica", "controller.kp", "status", "x", "error", "wall_time_s"]
PLAN = {"version": 1, "grid": [["controller.kp", [1, 2]]]}


def _row(p: int, **kw) -> dict:
    return {"point": p, "replica": 0, "controller.kp": p + 0.5, "status": "ok", "x": 0.1 * p,
            "error": "", "wall_time_s": 1.0, **kw}


def test_metric_names_follow_result_metrics() -> None:
    assert metric_names()[:2] == ("sync_error_rms_window", "sync_error_max_window")
    assert set(metric_names()) >= {"control_effort_rms", "sync_error_final"}
    assert len(metric_names()) == len(set(metric_names()))
    assert "metrics" in dir(Result)


@pytest.mark.parametrize("value", [0.1 + 0.2, 1e-300, -2.5e17, 3, True, "rk4", float("nan")])
def test_cells_round_trip_exactly(value) -> None:
    text = format_value(value)
    if isinstance(value, bool):
        assert text == "true"
    elif isinstance(value, float) and value != value:
        assert text == "nan"
    else:
        assert parse_cell(text) == value


def test_error_messages_become_one_bounded_line() -> None:
    text = format_value("boom\n  at line 2\n\n" + "x" * 2000)
    assert "\n" not in text and text.startswith("boom | at line 2 | x") and len(text) <= 600


def test_append_is_durable_and_finish_sorts(tmp_path: Path) -> None:
    path = tmp_path / "t.csv"
    table = SweepTable.open(path, COLS, PLAN, 3)
    for p in (2, 0):
        table.append(_row(p, error="bad, \"quoted\"" if p == 2 else ""))
        assert path.read_text().count("\n") == 1 + len(table.done)  # on disk already
    table.finish()
    cols, rows = read_table(path)
    assert cols == COLS
    assert [r["point"] for r in rows] == ["0", "2"]
    assert rows[1]["error"] == 'bad, "quoted"'
    assert float(rows[0]["x"]) == 0.0 and float(rows[1]["controller.kp"]) == 2.5
    assert sidecar_path(path).is_file()


def test_files_get_the_usual_permissions(tmp_path: Path) -> None:
    old = os.umask(0o022)
    try:
        table = SweepTable.open(tmp_path / "t.csv", COLS, PLAN, 1)
        table.append(_row(0))
        table.finish()
    finally:
        os.umask(old)
    for path in (tmp_path / "t.csv", sidecar_path(tmp_path / "t.csv")):
        assert os.stat(path).st_mode & 0o777 == 0o644


def test_resume_drops_torn_and_garbage_lines(tmp_path: Path, caplog) -> None:
    path = tmp_path / "t.csv"
    table = SweepTable.open(path, COLS, PLAN, 5)
    for p in (1, 3):
        table.append(_row(p))
    table.close()
    with open(path, "ab") as fh:
        fh.write(b"not,a,row\n")         # wrong field count
        fh.write(b"9,0,1,ok,0,,1\n")     # point out of range
        fh.write(b"3,0,1,ok,0,,1\n")     # duplicate point
        fh.write(b"4,0,1,maybe,0,,1\n")  # unknown status
        fh.write(b"\xff\xfe,\n")         # not UTF-8
        fh.write(b"0,0,0.5,ok,0.0,,0.")  # torn last line (no newline): kill -9 mid-write
    with caplog.at_level(logging.WARNING):
        table = SweepTable.open(path, COLS, PLAN, 5, resume=True)
    assert sorted(table.done) == [1, 3]
    assert "dropped 6 incomplete or invalid line(s)" in caplog.text
    table.append(_row(0))
    table.finish()
    _cols, rows = read_table(path)
    assert [r["point"] for r in rows] == ["0", "1", "3"]


def test_existing_table_needs_resume_or_overwrite(tmp_path: Path) -> None:
    path = tmp_path / "t.csv"
    SweepTable.open(path, COLS, PLAN, 2).close()
    with pytest.raises(ConfigError, match=r"t\.csv exists; pass --resume to continue that "
                                          r"sweep or --overwrite to start again"):
        SweepTable.open(path, COLS, PLAN, 2)
    table = SweepTable.open(path, COLS, PLAN, 2, overwrite=True)
    assert table.done == {}
    table.close()


def test_resume_refuses_another_sweeps_table(tmp_path: Path) -> None:
    path = tmp_path / "t.csv"
    SweepTable.open(path, COLS, PLAN, 2).close()
    with pytest.raises(ConfigError, match=r"t\.csv was written by a different sweep "
                                          r"\(differs in \['grid'\]\)"):
        SweepTable.open(path, COLS, {**PLAN, "grid": []}, 2, resume=True)
    sidecar_path(path).write_text("{not json")
    with pytest.raises(ConfigError, match=r"unreadable sweep description"):
        SweepTable.open(path, COLS, PLAN, 2, resume=True)
    sidecar_path(path).unlink()
    with pytest.raises(ConfigError, match=r"columns \[.*\] differ from this sweep's"):
        SweepTable.open(path, [*COLS, "extra"], PLAN, 2, resume=True)


def test_resume_of_a_missing_table_starts_fresh(tmp_path: Path) -> None:
    table = SweepTable.open(tmp_path / "new.csv", COLS, PLAN, 2, resume=True)
    assert table.done == {}
    table.close()
    assert read_table(tmp_path / "new.csv") == (COLS, [])
