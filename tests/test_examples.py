"""Every example in examples/ runs headless in its short mode.

The short mode is the environment variable ``MRMS_EXAMPLE_QUICK=1``; outputs go
to ``MRMS_EXAMPLE_OUT`` (examples/README.md states the contract).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = sorted((Path(__file__).resolve().parents[1] / "examples").glob("*.py"))
# Seconds one example may take in its short mode on a loaded 2-core machine.
EXAMPLE_TIMEOUT_S = 300


def test_examples_exist_and_are_indexed() -> None:
    assert EXAMPLES, "examples/ has no scripts"
    index = (EXAMPLES[0].parent / "README.md").read_text(encoding="utf-8")
    for path in EXAMPLES:
        assert path.name in index, f"{path.name} is not listed in examples/README.md"


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.name for p in EXAMPLES])
def test_example_runs_in_quick_mode(path: Path, tmp_path: Path) -> None:
    env = {**os.environ, "MRMS_EXAMPLE_QUICK": "1", "MRMS_EXAMPLE_OUT": str(tmp_path),
           "MPLBACKEND": "Agg"}
    proc = subprocess.run([sys.executable, str(path)], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=EXAMPLE_TIMEOUT_S, check=False)
    assert proc.returncode == 0, f"{path.name} failed:\n{proc.stdout}\n{proc.stderr}"
    assert any(tmp_path.iterdir()), f"{path.name} wrote nothing to MRMS_EXAMPLE_OUT"
