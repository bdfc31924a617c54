"""``import mrms`` stays light: heavy dependencies load where they are used.

Checked in a fresh interpreter by looking at ``sys.modules`` (not by timing):
after ``import mrms`` (and after building the CLI parser, which ``mrms
--help`` does) none of the heavy packages is loaded.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

#: Imported only by the functions that need them (scipy.interpolate alone took
#: ~1 s through scipy.optimize when viapoints imported it at module level).
HEAVY = ("scipy", "pinocchio", "meshcat", "matplotlib", "yourdfpy", "trimesh", "dask",
         "distributed", "tornado", "zmq", "tqdm")

_PROBE = """
import json, sys
{setup}
print(json.dumps(sorted({{m.split(".")[0] for m in sys.modules}} & set({heavy!r}))))
"""


def _loaded_after(setup: str, cwd: Path) -> list[str]:
    code = _PROBE.format(setup=setup, heavy=HEAVY)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=300, cwd=cwd)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("setup", [
    "import mrms",
    "import mrms.trajectories, mrms.team, mrms.control, mrms.sim, mrms.results, mrms.sweep",
    "from mrms.cli.main import _parser\n_parser()",
])
def test_import_loads_no_heavy_dependency(setup: str, tmp_path: Path) -> None:
    assert _loaded_after(setup, tmp_path) == []


def test_the_probe_sees_a_heavy_import(tmp_path: Path) -> None:
    # Positive control: the check is able to fail.
    assert _loaded_after("import mrms\nfrom mrms.trajectories import ViaPoints\n"
                         "ViaPoints([0.0, 1.0, 2.0], [[0.0], [1.0], [0.0]])", tmp_path) == ["scipy"]
