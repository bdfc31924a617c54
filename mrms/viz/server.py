"""A Meshcat server that mrms starts, binds to loopback, and always stops.

``meshcat.Visualizer()`` starts a server whose web port listens on every
interface and that outlives a killed parent. :class:`ViewerServer` instead
runs :mod:`mrms.viz._server_main` as a child process that

* serves the viewer on ``host`` only (``127.0.0.1`` unless asked otherwise);
  its ZeroMQ control socket is always on ``127.0.0.1``;
* is terminated by :meth:`ViewerServer.close`, on context exit and by an
  ``atexit`` handler (:func:`weakref.finalize`); and dies by itself when the parent process dies
  (``PR_SET_PDEATHSIG`` on Linux when started from the main thread, plus a
  parent-pid watchdog in the child on every platform).
"""

from __future__ import annotations

import logging
import os
import selectors
import socket
import subprocess
import tempfile
import threading
import time
import weakref
from typing import Any

from mrms import _validate as _v
from mrms._child import python_module_command
from mrms.errors import ViewerError

__all__ = ["DEFAULT_HOST", "ViewerError", "ViewerServer", "is_loopback"]

log = logging.getLogger(__name__)

#: The only interface mrms serves on unless the caller passes another host.
DEFAULT_HOST = "127.0.0.1"
_START_TIMEOUT_S = 30.0
_REPLY_TIMEOUT_MS = 60_000
_STOP_TIMEOUT_S = 5.0


class ViewerServer:
    """A loopback Meshcat server in a child process.

    Args:
        host: Interface the web viewer listens on; ``"127.0.0.1"`` (loopback)
            by default. ``"0.0.0.0"`` exposes it to the network.
        port: Web port; by default the first free port from 7000.
        timeout: Seconds to wait for the server to start.

    Raises:
        ViewerError: If the server does not start (e.g. the port is taken).

    Example:
        >>> with ViewerServer() as server:  # doctest: +SKIP
        ...     vis = server.visualizer()
        ...     print(server.url)
    """

    def __init__(self, host: str = DEFAULT_HOST, port: int | None = None, *,
                 timeout: float = _START_TIMEOUT_S) -> None:
        if not isinstance(host, str) or not host:
            raise ViewerError(f"host must be a non-empty string such as '127.0.0.1', got {host!r}")
        if port is not None:
            port = _v.integer(port, "port", 1, 65535, error=ViewerError)
        try:
            socket.getaddrinfo(host, port or 0, type=socket.SOCK_STREAM)
        except OSError as exc:
            raise ViewerError(f"cannot listen on host {host!r}: {exc}; use an address of this "
                              "machine such as '127.0.0.1' (loopback, the default)") from exc
        if not is_loopback(host):
            log.warning("the meshcat viewer will listen on %s: reachable from other machines",
                        host)
        self.host = host
        self.requested_port = port
        self._windows: list[Any] = []
        self._stderr = tempfile.TemporaryFile()
        # Not `python -m`: that would put the working directory first on the server's
        # sys.path, and a mrms/ folder there would shadow the installed package.
        cmd = python_module_command("mrms.viz._server_main", "--host", host,
                                    "--parent-pid", str(os.getpid()), unbuffered=True)
        if port is not None:
            cmd += ["--port", str(port)]
        if threading.current_thread() is threading.main_thread():
            # PR_SET_PDEATHSIG fires when the creating *thread* ends: only safe from main.
            cmd.append("--die-with-parent")
        env = dict(os.environ)
        env.pop("PYTHONSTARTUP", None)
        self._proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                      stderr=self._stderr, env=env, start_new_session=True)
        # Runs on close(), on garbage collection and, via atexit, at interpreter exit.
        self._finalizer = weakref.finalize(self, _stop_process, self._proc)
        try:
            self.zmq_url, self.url = self._read_urls(timeout)
        except BaseException:
            self.close()
            raise
        self.port = int(self.url.rsplit(":", 1)[1].split("/", 1)[0])
        threading.Thread(target=_drain, args=(self._proc.stdout,), daemon=True,
                         name=f"mrms-meshcat-{self._proc.pid}").start()
        log.info("meshcat server pid %d at %s (control %s)", self._proc.pid, self.url, self.zmq_url)

    # ---------------------------------------------------------------- start
    def _read_urls(self, timeout: float) -> tuple[str, str]:
        assert self._proc.stdout is not None
        fd = self._proc.stdout.fileno()
        found: dict[str, str] = {}
        buf = b""
        deadline = time.monotonic() + timeout
        sel = selectors.DefaultSelector()
        sel.register(fd, selectors.EVENT_READ)
        try:
            while len(found) < 2:
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    raise ViewerError(f"the meshcat server did not start within {timeout:g} s"
                                      f"{self._stderr_tail()}")
                if not sel.select(min(remaining, 0.5)):
                    if self._proc.poll() is not None:
                        break
                    continue
                chunk = os.read(fd, 4096)  # unbuffered: select() must see what is unread
                if not chunk:
                    break
                buf += chunk
                *lines, buf = buf.split(b"\n")
                for line in lines:
                    key, _, value = line.decode("utf-8", "replace").strip().partition("=")
                    if key in ("zmq_url", "web_url") and value:
                        found[key] = value
        finally:
            sel.close()
        if len(found) < 2:
            code = self._proc.wait()
            tail = self._stderr_tail()
            if "Address already in use" in tail:
                raise ViewerError(f"port {self.requested_port} on {self.host} is already in use; "
                                  "pick another --port or leave it out to use a free one")
            raise ViewerError(f"the meshcat server exited with status {code} before it was ready "
                              f"(host {self.host!r}){tail}")
        return found["zmq_url"], found["web_url"]

    def _stderr_tail(self) -> str:
        try:
            self._stderr.seek(0)
            lines = self._stderr.read().decode("utf-8", "replace").strip().splitlines()
        except (OSError, ValueError):
            return ""
        return (": " + " | ".join(lines[-3:])) if lines else ""

    # ---------------------------------------------------------------- state
    @property
    def pid(self) -> int:
        """Process id of the server."""
        return int(self._proc.pid)

    @property
    def running(self) -> bool:
        """True until the server process has exited."""
        return self._proc.poll() is None

    def window(self) -> Any:
        """A new meshcat window (ZeroMQ connection) to this server; closed by :meth:`close`."""
        if not self.running:
            raise ViewerError(f"the meshcat server for {self.url} is not running")
        window = _window_class()(self.zmq_url, self.url)
        self._windows.append(window)
        return window

    def visualizer(self) -> Any:
        """A ``meshcat.Visualizer`` connected to this server (no server of its own)."""
        import meshcat

        return meshcat.Visualizer(window=self.window())

    def clients(self) -> int:
        """Number of browsers connected right now."""
        import zmq

        sock: Any = zmq.Context.instance().socket(zmq.REQ)
        sock.setsockopt(zmq.LINGER, 0)
        sock.setsockopt(zmq.RCVTIMEO, 5000)
        try:
            sock.connect(self.zmq_url)
            sock.send(b"clients")
            return int(sock.recv().decode())
        except zmq.error.Again as exc:
            raise ViewerError(f"the meshcat server at {self.url} did not answer") from exc
        finally:
            sock.close()

    def wait_for_client(self, timeout: float | None = None, poll: float = 0.2) -> bool:
        """Block until a browser connects or ``timeout`` seconds pass.

        Returns:
            True if a browser is connected.
        """
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            if self.clients() > 0:
                return True
            if deadline is not None and time.monotonic() >= deadline:
                return False
            time.sleep(poll)

    def serve_forever(self, poll: float = 0.5) -> None:
        """Sleep until the server exits or the user presses Ctrl-C (which propagates)."""
        while self.running:
            time.sleep(poll)

    # ---------------------------------------------------------------- close
    def close(self) -> None:
        """Disconnect every visualizer and stop the server (idempotent)."""
        for window in self._windows:
            window.close()
        self._windows.clear()
        self._finalizer()
        if not self._stderr.closed:
            self._stderr.close()

    def __enter__(self) -> ViewerServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "running" if self.running else "stopped"
        return f"ViewerServer(url={self.url!r}, pid={self.pid}, {state})"


def is_loopback(host: str) -> bool:
    """True if every address ``host`` resolves to is a loopback address."""
    import ipaddress

    try:
        infos = socket.getaddrinfo(host, 0, type=socket.SOCK_STREAM)
        return all(ipaddress.ip_address(str(info[4][0]).split("%")[0]).is_loopback
                   for info in infos)
    except (OSError, ValueError):
        return False


def _stop_process(proc: subprocess.Popen[bytes]) -> None:
    """Terminate, then kill, the server; close its pipe."""
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(_STOP_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    if proc.stdout is not None:
        try:
            proc.stdout.close()
        except OSError:  # pragma: no cover
            pass


def _drain(stream: Any) -> None:
    """Read the server's stdout so it never blocks on a full pipe."""
    try:
        for line in iter(stream.readline, b""):
            log.debug("meshcat server: %s", line.decode("utf-8", "replace").rstrip())
    except (OSError, ValueError):
        pass


_WINDOW_CLASS: Any = None


def _window_class() -> Any:
    """A meshcat ``ViewerWindow`` that connects quietly, times out and can close.

    meshcat 0.3.2's window prints the URL, blocks forever on a dead server and
    has no ``close()`` (``Visualizer.close()`` raises AttributeError).
    """
    global _WINDOW_CLASS
    if _WINDOW_CLASS is not None:
        return _WINDOW_CLASS
    import zmq
    from meshcat.visualizer import ViewerWindow

    class QuietWindow(ViewerWindow):  # type: ignore[misc]
        def __init__(self, zmq_url: str, web_url: str) -> None:
            self.server_proc = None
            self.zmq_url = zmq_url
            self.web_url = web_url
            self.zmq_socket: Any = None
            self._dealer: Any = None
            self.connect_zmq()

        def connect_zmq(self) -> None:
            self.zmq_socket = self.context.socket(zmq.REQ)
            self.zmq_socket.setsockopt(zmq.LINGER, 0)
            self.zmq_socket.setsockopt(zmq.RCVTIMEO, _REPLY_TIMEOUT_MS)
            self.zmq_socket.connect(self.zmq_url)

        def _call(self, frames: list[bytes]) -> bytes:
            if self.zmq_socket is None:
                raise ViewerError(f"the viewer at {self.web_url} was closed")
            try:
                self.zmq_socket.send_multipart(frames)
                return bytes(self.zmq_socket.recv())
            except zmq.error.Again as exc:
                self.close()
                raise ViewerError(f"the meshcat server at {self.web_url} did not answer within "
                                  f"{_REPLY_TIMEOUT_MS / 1000:g} s (was it stopped?)") from exc

        def send_packed(self, kind: str, path: str, packed: bytes) -> None:
            self._call([kind.encode("utf-8"), path.encode("utf-8"), packed])

        def send_packed_batch(self, commands: list[tuple[str, str, bytes]]) -> None:
            """Send many commands, then collect the replies (one pipelined batch)."""
            if self.zmq_socket is None:
                raise ViewerError(f"the viewer at {self.web_url} was closed")
            if self._dealer is None:
                self._dealer = self.context.socket(zmq.DEALER)
                self._dealer.setsockopt(zmq.LINGER, 0)
                self._dealer.setsockopt(zmq.RCVTIMEO, _REPLY_TIMEOUT_MS)
                self._dealer.connect(self.zmq_url)
            try:
                for kind, path, packed in commands:
                    self._dealer.send_multipart([b"", kind.encode("utf-8"),
                                                 path.encode("utf-8"), packed])
                for _ in commands:
                    self._dealer.recv_multipart()
            except zmq.error.Again as exc:
                self.close()
                raise ViewerError(f"the meshcat server at {self.web_url} did not answer within "
                                  f"{_REPLY_TIMEOUT_MS / 1000:g} s (was it stopped?)") from exc

        def send(self, command: Any) -> None:
            from mrms.viz._window import pack

            data = command.lower()
            self.send_packed(data["type"], data["path"], pack(data))

        def get_scene(self) -> str:
            return self._call([b"get_scene"]).decode("utf-8")

        def close(self) -> None:
            if self.zmq_socket is not None:
                self.zmq_socket.close()
                self.zmq_socket = None
            if self._dealer is not None:
                self._dealer.close()
                self._dealer = None

    _WINDOW_CLASS = QuietWindow
    return QuietWindow
