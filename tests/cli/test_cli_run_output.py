"""What ``mrms run`` prints: the header before the progress bar, the bar in simulated
seconds, and a word when nothing is saved (issue #19 item 6)."""

from __future__ import annotations

import os
import pty
import re
import subprocess
import sys

import pytest

from mrms.cli.main import main
from tests.viz._helpers import SUBPROCESS_TIMEOUT_S, child_env


def test_without_out_it_says_nothing_is_saved_and_how_to_save(capsys):
    assert main(["run", "paper-case1", "--duration", "0.05", "--quiet"]) in (0, 5)
    out = capsys.readouterr().out
    assert "nothing was saved: add --out DIR to write result.npz and summary.json" in out
    assert out.index("scenario paper-case1: controller neuro") == 0


def test_with_out_it_says_what_it_wrote(tmp_path, capsys):
    assert main(["run", "paper-case1", "--duration", "0.05", "--quiet", "--out",
                 str(tmp_path)]) in (0, 5)
    out = capsys.readouterr().out
    assert f"wrote {tmp_path / 'result.npz'}" in out and "nothing was saved" not in out


@pytest.mark.skipif(not hasattr(pty, "openpty"), reason="needs a pseudo-terminal (POSIX)")
def test_in_a_terminal_the_header_comes_first_and_the_bar_counts_simulated_seconds():
    """Run the CLI on a pseudo-terminal (so it shows its bar) and read the screen in order."""
    import fcntl
    import struct
    import termios

    master, slave = pty.openpty()
    # a terminal of 24 x 120 characters (a fresh pty has size 0, and tqdm draws nothing)
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 120, 0, 0))
    code = "import sys; from mrms.cli.main import main; sys.exit(main(sys.argv[1:]))"
    proc = subprocess.Popen([sys.executable, "-c", code, "run", "paper-case1", "--duration",
                             "0.3"], stdin=slave, stdout=slave, stderr=slave, env=child_env(),
                            close_fds=True)
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 65536)
        except OSError:  # the child closed the terminal
            break
        if not data:
            break
        chunks.append(data)
    os.close(master)
    assert proc.wait(SUBPROCESS_TIMEOUT_S) == 5          # 0.3 s: saved, not synchronized yet
    screen = b"".join(chunks).decode("utf-8", "replace")
    header = screen.index("scenario paper-case1: controller neuro")
    bars = [m.start() for m in re.finditer(r"simulated:", screen)]
    assert bars and header < bars[0], screen[:2000]
    # the bar's unit is simulated seconds: it ends at the run's 0.30 s
    assert re.search(r"\d\.\d\d/0\.30 s", screen), screen[:2000]
