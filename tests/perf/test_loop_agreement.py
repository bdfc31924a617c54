"""benchmarks/loop_agreement.py: what it prints is the loops' difference, on the test's scales."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mrms.sim._native import available
from tests._scripts import load_script

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "loop_agreement.py"


@pytest.fixture(scope="module")
def tool():  # type: ignore[no-untyped-def]
    return load_script(SCRIPT)


def test_a_row_is_each_pair_on_the_tests_scales(tool, capsys) -> None:  # type: ignore[no-untyped-def]
    assert tool.main(["--only", "paper-case1", "--integrators", "euler",
                      "--duration", "0.02"]) == 0
    lines = capsys.readouterr().out.splitlines()
    row = lines[-1].strip("| ").split(" | ")
    assert row[:2] == ["paper-case1", "euler"]
    pairs = 3 if available()[0] else 1
    values = [float(x) for x in row[2:]]
    assert len(values) == 2 * pairs and len(lines[0].split(" | ")) == 2 + 2 * pairs
    assert all(0 <= v < 1e-12 for v in values[:pairs])        # trajectories: TRAJ_ATOL
    assert all(0 <= v < 1e-10 for v in values[pairs:])        # values: VALUE_RTOL
    # the first cell against an independent computation of the same scaled difference
    exp = tool.experiment("paper-case1", "euler", 0.02)
    a, b = tool.run(exp, "python"), tool.run(exp, "simple")
    worst = max(float(np.max(np.abs(getattr(a, k) - getattr(b, k))))
                / max(float(np.max(np.abs(getattr(b, k)))), 1.0) for k in tool.TRAJ)
    assert float(f"{worst:.1e}") == values[0]


@pytest.mark.parametrize(("args", "message"), [
    (["--only", "panda"], "unknown case(s) ['panda']; valid: paper-case1"),
    (["--integrators", "rk45"], "unknown integrator(s) ['rk45']; valid: euler, rk4"),
    (["--duration", "0"], "--duration must be > 0"),
])
def test_bad_options_are_usage_errors(tool, capsys, args, message) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(SystemExit) as info:
        tool.main(args)
    assert info.value.code == 2
    assert message in capsys.readouterr().err
