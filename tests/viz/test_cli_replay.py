"""``mrms replay`` and ``mrms run --view`` from the command line."""

from __future__ import annotations

import re
import signal
import subprocess
import sys

import psutil

from mrms.cli.main import EXIT_ERROR, main
from tests.viz._helpers import SUBPROCESS_TIMEOUT_S, child_env, gone, listening_addresses


def _mrms(*argv: str) -> list[str]:
    return [sys.executable, "-c", "import sys; from mrms.cli.main import main; "
            "sys.exit(main(sys.argv[1:]))", *argv]


def test_replay_html_writes_one_file_and_reports_its_size(paper_run, capsys):
    out = paper_run / "replay.html"
    assert main(["replay", str(paper_run), "--html", str(out), "--fps", "10",
                 "--geometry", "collision", "--color-by", "error", "--layout", "circle",
                 "--speed", "2"]) == 0
    printed = capsys.readouterr().out
    m = re.search(r"wrote (\S+) \(([\d.]+) MB, (\d+) frames at 10 fps, speed 2\)", printed)
    assert m, printed
    assert m.group(1) == str(out) and out.is_file()
    assert abs(float(m.group(2)) - out.stat().st_size / 1e6) < 0.01
    assert int(m.group(3)) == int(3.5 * 10 / 2) + 1


def test_replay_of_a_missing_run_is_a_one_line_error(tmp_path, capsys):
    assert main(["replay", str(tmp_path / "nope")]) == EXIT_ERROR
    err = capsys.readouterr().err
    assert err.startswith("mrms: error: ") and "no such result file" in err
    assert main(["replay", str(tmp_path), "--fps", "0", "--html", "x.html"]) == EXIT_ERROR


def test_replay_serves_on_loopback_until_ctrl_c_and_leaves_nothing(paper_run):
    proc = subprocess.Popen(_mrms("replay", str(paper_run), "--geometry", "collision",
                                  "--fps", "5"),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=child_env(),
                            # Ctrl-C's default action even under a runner that ignores SIGINT
                            # (a background job of a non-interactive shell does).
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        line = proc.stdout.readline()
        m = re.search(r"(http://127\.0\.0\.1:(\d+)/static/)", line)
        assert m, line + proc.stderr.read() if proc.poll() is not None else line
        servers = psutil.Process(proc.pid).children()
        assert len(servers) == 1
        addrs = listening_addresses(servers[0].pid)
        assert (("127.0.0.1", int(m.group(2))) in addrs) and all(ip == "127.0.0.1"
                                                               for ip, _ in addrs)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(SUBPROCESS_TIMEOUT_S) == 0
        assert "stopped" in proc.stderr.read()
        assert gone(servers[0].pid)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_run_view_prints_the_url_draws_and_cleans_up(tmp_path):
    proc = subprocess.Popen(_mrms("run", "paper-case1", "--duration", "0.5", "--quiet", "--view",
                                  "--out", str(tmp_path)),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=child_env(), stdin=subprocess.DEVNULL)
    out, err = proc.communicate(timeout=SUBPROCESS_TIMEOUT_S)
    assert proc.returncode == 5, err  # 0.5 s: not synchronized (the view works all the same)
    assert re.search(r"live view: http://127\.0\.0\.1:\d+/static/", err)
    m = re.search(r"live view: drew (\d+) of (\d+) samples", err)
    assert m and 1 <= int(m.group(1)) <= int(m.group(2)) == 51  # 0.5 s recorded every 10 ms
    assert "scenario paper-case1" in out
    assert (tmp_path / "result.npz").is_file()
    # the server it started (tagged with its parent's pid) is gone
    tag = f"--parent-pid {proc.pid}"
    servers = [p for p in psutil.process_iter(["cmdline"])
               if tag in " ".join(p.info["cmdline"] or [])]
    assert all(gone(p.pid) for p in servers)
