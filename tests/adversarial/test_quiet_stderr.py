"""No noise around mrms's one line (issue 16, item 8): urdfdom's ``Error:`` lines are
captured into the message, long messages are cut in the middle, a text file given as
a result is called a text file (``test_result_bombs.py`` covers that one)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from mrms.cli.main import MAX_MESSAGE_CHARS, _bounded

_I = ('<inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" '
      'iyz="0"/></inertial>')
#: urdfdom rejects the damping value, printing three "Error:" lines on fd 2
BAD_DAMPING = (f'<robot name="r"><link name="a">{_I}</link><link name="b">{_I}</link>'
               '<joint name="j" type="revolute"><parent link="a"/><child link="b"/>'
               '<axis xyz="0 0 1"/><limit effort="1" velocity="1" lower="0" upper="1"/>'
               '<dynamics damping="abc"/></joint></robot>')


def test_urdfdom_errors_go_into_the_one_line(tmp_path: Path) -> None:
    path = tmp_path / "damp.urdf"
    path.write_text(BAD_DAMPING)
    proc = subprocess.run([sys.executable, "-m", "mrms.cli.main", "inspect", str(path)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1, proc.stderr
    assert proc.stderr.startswith(f"mrms: error: {path}: Pinocchio could not build a model: ")
    assert proc.stderr.rstrip().endswith("(urdfdom: damping value (abc) is not a valid float)")
    assert "joint.cpp" not in proc.stderr


def test_the_noise_is_there_without_the_capture() -> None:
    """Positive control: Pinocchio's parser itself prints urdfdom's lines on fd 2."""
    pytest.importorskip("pinocchio")
    code = ("import pinocchio as pin, sys\ntry:\n    pin.buildModelFromXML(sys.argv[1])\n"
            "except Exception:\n    pass\n")
    proc = subprocess.run([sys.executable, "-c", code, BAD_DAMPING], capture_output=True,
                          text=True, timeout=300)
    assert "Error:" in proc.stderr and "damping value (abc)" in proc.stderr


def test_long_messages_keep_their_start_and_end() -> None:
    short = "x" * MAX_MESSAGE_CHARS
    assert _bounded(short) == short
    long = "start " + "y" * 300_000 + " end"
    cut = _bounded(long)
    assert len(cut) < MAX_MESSAGE_CHARS
    assert cut.startswith("start yyy") and cut.endswith("yyy end")
    assert "[... 298210 characters cut; MRMS_DEBUG=1 shows all ...]" in cut
