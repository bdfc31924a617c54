"""``mrms run`` prints the literature's metrics: the team line and one row per follower,
the same numbers as summary.json's ``performance``."""

from __future__ import annotations

import json
from pathlib import Path

from mrms.cli.main import main


def test_run_prints_a_per_follower_table(capsys, tmp_path: Path) -> None:
    main(["run", "paper-case1", "--duration", "0.3", "--quiet", "--out", str(tmp_path / "r")])
    out = capsys.readouterr().out
    perf = json.loads((tmp_path / "r" / "summary.json").read_text())["performance"]
    lines = out.splitlines()
    head = next(i for i, line in enumerate(lines) if "settled [s]" in line)
    rows = [line.split() for line in lines[head + 1: head + 1 + len(perf["followers"])]]
    assert [int(r[0]) for r in rows] == [1, 2, 3, 4]
    for row, f in zip(rows, perf["followers"], strict=True):
        assert float(row[1]) == float(f"{f['rms_window']:.4g}")
        assert float(row[5]) == float(f"{f['torque_peak']:.4g}")
        assert float(row[7]) == float(f"{f['control_energy']:.4g}")
        assert row[3] == ("never" if f["settling_time"] is None
                          else f"{f['settling_time']:.4g}")
    assert f"settling into ε = {perf['band']:.3g}" in out
