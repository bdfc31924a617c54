"""The Meshcat server process that :class:`mrms.viz.ViewerServer` starts.

Run as ``python -m mrms.viz._server_main --host H [--port P] --parent-pid PID``.
It is meshcat's own ``ZMQWebSocketBridge`` with three changes:

* the web server listens on ``--host`` only (meshcat 0.3.2 calls
  ``app.listen(port)``, which binds every interface);
* the ZeroMQ control socket always binds ``127.0.0.1`` on a free port chosen
  by the OS (``tcp://127.0.0.1:*``), whatever ``--host`` is;
* the process exits when its parent does: ``PR_SET_PDEATHSIG`` on Linux
  (``--die-with-parent``) and, everywhere, a watchdog that polls the parent
  pid twice a second.

It also answers a ``clients`` request with the number of connected browsers.
On start it prints ``zmq_url=...`` and ``web_url=...`` on stdout, like
meshcat's server, for the parent to read.
"""

from __future__ import annotations

import argparse
import ctypes
import errno
import os
import signal
import sys
from typing import Any

__all__ = ["main"]

_PR_SET_PDEATHSIG = 1
_WATCHDOG_MS = 500


def _die_with_parent(parent_pid: int) -> None:
    """Ask Linux to send SIGTERM when the parent goes; exit if it already went."""
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
        except (OSError, AttributeError):  # pragma: no cover - exotic libc
            pass
    if os.getppid() != parent_pid:
        sys.exit(0)


def _bridge_class() -> Any:
    import tornado.web
    import zmq
    from meshcat.servers.zmqserver import (
        VIEWER_HTML,
        VIEWER_ROOT,
        StaticFileHandlerNoCache,
        WebSocketHandler,
        ZMQWebSocketBridge,
    )

    class _App(tornado.web.Application):
        listen_address = "127.0.0.1"

        def listen(self, port: int, address: str | None = None, **kwargs: Any) -> Any:
            try:
                return super().listen(port, address=self.listen_address, **kwargs)
            except OSError as exc:
                if exc.errno == errno.EADDRINUSE:
                    raise  # meshcat then tries the next port
                # Not a busy port (e.g. an address of another machine): stop searching.
                raise RuntimeError(f"cannot listen on {self.listen_address}:{port}: {exc}") from exc

    class Bridge(ZMQWebSocketBridge):  # type: ignore[misc]
        def make_app(self) -> Any:
            app = _App([
                (r"/static/(.*)", StaticFileHandlerNoCache,
                 {"path": VIEWER_ROOT, "default_filename": VIEWER_HTML}),
                (r"/", WebSocketHandler, {"bridge": self}),
            ])
            app.listen_address = self.host
            return app

        def setup_zmq(self, url: str) -> Any:
            sock, stream, _ = super().setup_zmq(url)
            return sock, stream, sock.getsockopt_string(zmq.LAST_ENDPOINT)

        def handle_zmq(self, frames: Any) -> None:
            if frames and frames[0] == b"clients":
                self.zmq_socket.send(str(len(self.websocket_pool)).encode())
                return
            super().handle_zmq(frames)

    return Bridge


def main(argv: list[str] | None = None) -> int:
    """Start the bridge and serve until stopped or orphaned."""
    p = argparse.ArgumentParser(prog="python -m mrms.viz._server_main")
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=None)
    p.add_argument("--parent-pid", type=int, default=None)
    p.add_argument("--die-with-parent", action="store_true")
    args = p.parse_args(argv)
    if args.parent_pid is not None and args.die_with_parent:
        _die_with_parent(args.parent_pid)

    import tornado.ioloop

    bridge = _bridge_class()(zmq_url="tcp://127.0.0.1:*", host=args.host, port=args.port)
    if args.parent_pid is not None:
        def watchdog() -> None:
            if os.getppid() != args.parent_pid:
                tornado.ioloop.IOLoop.current().stop()

        tornado.ioloop.PeriodicCallback(watchdog, _WATCHDOG_MS).start()
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
