"""Commands started from a folder that holds a ``mrms/`` directory use the installed mrms.

The parent of a clone holds ``mrms/`` (the clone, with ``mrms/robots/`` of
URDFs); a user may also have a stray ``mrms/__init__.py`` there. Neither may
reach the sweep's worker processes or the Meshcat server process. The decoy
package leaves a marker file and raises when imported, so an import of it is
seen even where the process would otherwise carry on.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from mrms.sweep import read_table

#: Failure guard for one CLI process on a loaded 2-core machine (not a timing claim).
PROCESS_TIMEOUT_S = 300

#: A console-script stand-in: like the installed ``mrms`` script, its own folder
#: (not the working directory) is first on sys.path.
_LAUNCHER = ("import sys\nfrom mrms.cli.main import main\n\n"
             "if __name__ == '__main__':\n    sys.exit(main())\n")


def _decoy(tmp_path: Path, kind: str) -> tuple[Path, Path]:
    """A working directory holding a decoy ``mrms/``, and the decoy's marker file."""
    cwd, marker = tmp_path / "cwd", tmp_path / "decoy-was-imported"
    (cwd / "mrms" / "robots").mkdir(parents=True)  # what the parent of a clone holds
    (cwd / "mrms" / "robots" / "arm.urdf").write_text("<robot name='decoy'/>")
    if kind == "package":
        (cwd / "mrms" / "__init__.py").write_text(
            f"open({str(marker)!r}, 'a').write('imported\\n')\n"
            "raise ImportError('the decoy mrms/ of the working directory was imported')\n")
    return cwd, marker


def _mrms(tmp_path: Path, cwd: Path, *args: str) -> subprocess.CompletedProcess[str]:
    launcher = tmp_path / "bin" / "mrms_cli.py"
    launcher.parent.mkdir(exist_ok=True)
    launcher.write_text(_LAUNCHER)
    return subprocess.run([sys.executable, str(launcher), *args], cwd=cwd, capture_output=True,
                          text=True, timeout=PROCESS_TIMEOUT_S)


@pytest.mark.parametrize("kind", ["clone", "package"])
def test_sweep_workers_import_the_installed_package(tmp_path: Path, kind: str) -> None:
    cwd, marker = _decoy(tmp_path, kind)
    proc = _mrms(tmp_path, cwd, "sweep", "paper-case1", "--set", "sim.duration=0.2",
                 "--set", "sim.dt=0.005", "--grid", "controller.kp=1,2", "--workers", "2",
                 "--quiet", "--out", "x.csv")
    rows = read_table(cwd / "x.csv")[1]
    assert [r["error"] for r in rows] == ["", ""]
    assert [r["status"] for r in rows] == ["ok", "ok"]
    assert proc.returncode == 0, proc.stderr
    assert not marker.exists()


_SERVER = textwrap.dedent("""
    import json, sys
    from mrms.viz import ViewerServer
    with ViewerServer() as server:
        print(json.dumps({"url": server.url}), flush=True)
""")


def test_the_viewer_server_imports_the_installed_package(tmp_path: Path) -> None:
    cwd, marker = _decoy(tmp_path, "package")
    script = tmp_path / "bin" / "serve.py"
    script.parent.mkdir()
    script.write_text(_SERVER)
    proc = subprocess.run([sys.executable, str(script)], cwd=cwd, capture_output=True,
                          text=True, timeout=PROCESS_TIMEOUT_S)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["url"].startswith("http://127.0.0.1:")
    assert not marker.exists()
