"""The Meshcat server mrms starts: loopback only, and never left behind.

Listening sockets are read with psutil and cross-checked with ``ss -ltnp``
when available. Orphan checks run a child Python that starts a server and
then exits normally, exits without running atexit handlers (``os._exit``),
or is killed with SIGKILL; the server must disappear every time.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap

import psutil
import pytest

from mrms.viz import ViewerError, ViewerServer, replay
from tests.viz._helpers import (
    SUBPROCESS_TIMEOUT_S,
    child_env,
    gone,
    listening_addresses,
    ss_listening,
)

LOOPBACK = "127.0.0.1"


def _assert_loopback_only(pid: int, expected_ports: int = 2) -> list[tuple[str, int]]:
    found = listening_addresses(pid)
    assert len(found) == expected_ports, found  # web port + ZeroMQ control port
    assert all(ip == LOOPBACK for ip, _ in found), found
    via_ss = ss_listening(pid)
    if via_ss is not None:
        assert sorted(via_ss) == sorted(found)
    return found


def test_server_listens_on_loopback_only_and_stops_on_close():
    server = ViewerServer()
    try:
        found = _assert_loopback_only(server.pid)
        assert server.url == f"http://{LOOPBACK}:{server.port}/static/"
        assert (LOOPBACK, server.port) in found
        assert server.zmq_url.startswith(f"tcp://{LOOPBACK}:")
        assert server.clients() == 0
        assert server.wait_for_client(timeout=0.3) is False
    finally:
        server.close()
    assert gone(server.pid)
    assert not server.running
    server.close()  # idempotent
    with pytest.raises(ViewerError, match="is not running"):
        server.window()


def test_replay_server_is_loopback_and_closed_by_the_context_manager(paper_run):
    with replay(paper_run, fps=5, geometry="collision") as rep:
        pid = rep.server.pid
        _assert_loopback_only(pid)
        assert rep.url.startswith(f"http://{LOOPBACK}:")
    assert gone(pid)


def test_another_host_is_honoured_but_the_control_socket_stays_on_loopback():
    # 127.0.0.2 is another loopback address on Linux: a host other than the default
    # without opening anything to the network.
    if not sys.platform.startswith("linux"):
        pytest.skip("127.0.0.0/8 is routed to loopback only on Linux")
    with ViewerServer(host="127.0.0.2") as server:
        found = dict((port, ip) for ip, port in listening_addresses(server.pid))
        assert found[server.port] == "127.0.0.2"
        zmq_port = int(server.zmq_url.rsplit(":", 1)[1])
        assert found[zmq_port] == LOOPBACK
    assert gone(server.pid)


def test_a_taken_port_and_a_foreign_host_fail_with_clear_messages():
    with ViewerServer() as first:
        with pytest.raises(ViewerError, match=rf"port {first.port} on 127.0.0.1 is already in use"):
            ViewerServer(port=first.port)
    with pytest.raises(ViewerError, match=r"cannot listen on host 'no-such-host\.invalid'"):
        ViewerServer(host="no-such-host.invalid")
    with pytest.raises(ViewerError, match=r"port must be an integer in \[1, 65535\], got 70000"):
        ViewerServer(port=70000)
    with pytest.raises(ViewerError, match=r"port must be an integer in \[1, 65535\], got True"):
        ViewerServer(port=True)


def test_a_visualizer_fails_cleanly_once_its_server_is_gone():
    server = ViewerServer()
    vis = server.visualizer()
    vis["a"].set_property("visible", True)
    server.close()
    with pytest.raises(ViewerError, match="was closed"):
        vis["a"].set_property("visible", False)


_CHILD = textwrap.dedent("""
    import os, sys
    from mrms.viz import ViewerServer
    server = ViewerServer()
    print(server.pid, flush=True)
    sys.stdin.readline()     # blocks until the parent has seen the server running
    how = sys.argv[1]
    if how == "exit":
        sys.exit(0)          # atexit / finalizer path
    if how == "os-exit":
        os._exit(0)          # no atexit: PR_SET_PDEATHSIG and the watchdog
    sys.stdin.readline()     # "kill": the parent SIGKILLs us while we wait here
""")


@pytest.mark.parametrize("how", ["exit", "os-exit", "kill"])
def test_no_orphan_server_after_the_parent_process_ends(how):
    # Events, not timing: the child holds its server until we have seen it
    # running (a line on its stdin), then ends as ``how`` says; ``gone`` polls
    # with a generous deadline only as a failure guard.
    child = subprocess.Popen([sys.executable, "-c", _CHILD, how], stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, text=True, env=child_env())
    try:
        line = child.stdout.readline()
        assert line.strip().isdigit(), line
        server_pid = int(line)
        assert psutil.Process(server_pid).status() != psutil.STATUS_ZOMBIE
        if how == "kill":
            child.send_signal(signal.SIGKILL)
        else:
            child.stdin.write("go\n")
            child.stdin.flush()
        child.wait(SUBPROCESS_TIMEOUT_S)
        assert gone(server_pid), f"meshcat server {server_pid} outlived its parent ({how})"
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
        child.stdin.close()
        child.stdout.close()


def test_is_loopback_tells_private_from_exposed_hosts():
    from mrms.viz.server import is_loopback

    assert all(is_loopback(h) for h in ("127.0.0.1", "localhost", "127.0.0.2"))
    assert not any(is_loopback(h) for h in ("0.0.0.0", "8.8.8.8", "no-such-host.invalid"))
