""".ci/run prints the versions it tests with (a later failure can be traced to an upgrade)."""

from __future__ import annotations

import importlib.metadata as md
import re
import subprocess
import sys
from pathlib import Path

CI = Path(__file__).resolve().parents[1] / ".ci" / "run"
KEY = ("pin", "numpy", "scipy", "hypothesis", "meshcat", "dask")


def test_ci_prints_the_versions_of_the_key_dependencies_before_the_tests() -> None:
    text = CI.read_text()
    m = re.search(r"^python - <<'PY'\n(.*?)^PY$", text, re.M | re.S)
    assert m, "no version report in .ci/run"
    assert text.index(m.group(0)) < text.rindex("\npytest"), "versions must come before pytest"
    out = subprocess.run([sys.executable, "-c", m.group(1)], capture_output=True, text=True,
                         timeout=120, check=True).stdout
    for name in KEY:
        assert f" {name} {md.version(name)}," in out or out.rstrip().endswith(
            f" {name} {md.version(name)}"), (name, out)
