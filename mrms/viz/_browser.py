"""Headless Chromium driven over the DevTools protocol: screenshots of a replay page.

One browser process renders many frames of one page (``mrms replay --mp4``):
the page is opened from a file with every host name unresolvable (no
network), then for each frame ``mrms_seek(t)`` is evaluated and a PNG is
captured. The browser runs with the flags that work headless on this kind
of machine (no sandbox as root, no GPU: SwiftShader's WebGL), in a private
profile folder, listening for DevTools on 127.0.0.1 only, and is killed
when the :class:`HeadlessBrowser` closes (also at interpreter exit).

The WebSocket client is tornado's (a dependency of meshcat).
"""

from __future__ import annotations

import asyncio
import base64
import json
import os
import re
import shutil
import subprocess
import tempfile
import threading
import weakref
from pathlib import Path
from typing import Any

from mrms.errors import ViewerError

__all__ = ["CHROMIUM_FLAGS", "HeadlessBrowser", "find_chromium"]

#: Flags headless Chromium needs here (see docs/replay.md).
CHROMIUM_FLAGS: tuple[str, ...] = (
    "--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
    "--disable-background-networking", "--host-resolver-rules=MAP * ~NOTFOUND",
    "--hide-scrollbars", "--mute-audio", "--no-first-run", "--no-default-browser-check",
)
_START_TIMEOUT_S = 60.0
_CALL_TIMEOUT_S = 120.0
_MAX_MESSAGE = 256 * 1024 * 1024


def find_chromium() -> str | None:
    """Path of a Chromium/Chrome executable (``$MRMS_CHROMIUM`` first), or None."""
    env = os.environ.get("MRMS_CHROMIUM", "").strip()
    if env:
        return env if Path(env).is_file() else shutil.which(env)
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        path = shutil.which(name)
        if path:
            return path
    return None


def _kill(proc: subprocess.Popen[bytes], profile: str) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    shutil.rmtree(profile, ignore_errors=True)


class HeadlessBrowser:
    """One headless Chromium page of ``width`` x ``height`` pixels.

    Args:
        width, height: Viewport size [px].
        chromium: Executable (default :func:`find_chromium`).

    Raises:
        ViewerError: No Chromium, or it did not start.
    """

    def __init__(self, width: int = 1280, height: int = 800, chromium: str | None = None) -> None:
        exe = chromium or find_chromium()
        if exe is None:
            raise ViewerError("rendering a replay needs Chromium; install it (Debian: apt-get "
                              "install chromium) or set MRMS_CHROMIUM to its path")
        self.width, self.height = int(width), int(height)
        self._profile = tempfile.mkdtemp(prefix="mrms-chromium-")
        cmd = [exe, *CHROMIUM_FLAGS, f"--user-data-dir={self._profile}",
               "--remote-debugging-address=127.0.0.1", "--remote-debugging-port=0",
               f"--window-size={self.width},{self.height}", "about:blank"]
        self._proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                      stdin=subprocess.DEVNULL)
        self._finalizer = weakref.finalize(self, _kill, self._proc, self._profile)
        self._loop = asyncio.new_event_loop()
        self._ids = 0
        self._session: str | None = None
        try:
            url = self._devtools_url()
            self._ws = self._run(self._connect(url))
            self._open_page()
        except BaseException:
            self.close()
            raise

    # --------------------------------------------------------------- setup
    def _devtools_url(self) -> str:
        found: list[str] = []
        lines: list[str] = []

        def read() -> None:
            assert self._proc.stderr is not None
            for raw in self._proc.stderr:
                line = raw.decode("utf-8", "replace")
                lines.append(line)
                m = re.search(r"DevTools listening on (ws://\S+)", line)
                if m:
                    found.append(m.group(1))
                    break
            # keep draining so that Chromium never blocks on a full pipe
            for _ in self._proc.stderr:
                pass

        reader = threading.Thread(target=read, daemon=True)
        reader.start()
        reader.join(_START_TIMEOUT_S)
        if not found:
            tail = "".join(lines[-5:]).strip()
            raise ViewerError(f"headless Chromium did not start (exit {self._proc.poll()}): "
                              f"{tail[-800:]}")
        return found[0]

    async def _connect(self, url: str) -> Any:
        from tornado.websocket import websocket_connect

        return await websocket_connect(url, max_message_size=_MAX_MESSAGE)

    def _run(self, coro: Any) -> Any:
        return self._loop.run_until_complete(asyncio.wait_for(coro, _CALL_TIMEOUT_S))

    async def _call(self, method: str, params: dict[str, Any] | None = None,
                    session: str | None = None) -> dict[str, Any]:
        self._ids += 1
        mid = self._ids
        msg: dict[str, Any] = {"id": mid, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        await self._ws.write_message(json.dumps(msg))
        while True:
            raw = await self._ws.read_message()
            if raw is None:
                raise ViewerError(f"headless Chromium closed the connection during {method}")
            reply = json.loads(raw)
            if reply.get("id") == mid:
                if "error" in reply:
                    raise ViewerError(f"headless Chromium: {method} failed: {reply['error']}")
                return dict(reply.get("result", {}))

    def call(self, method: str, **params: Any) -> dict[str, Any]:
        """Send one DevTools command to the page; returns its result."""
        return dict(self._run(self._call(method, params, self._session)))

    def _open_page(self) -> None:
        target = self._run(self._call("Target.createTarget", {"url": "about:blank"}))
        attached = self._run(self._call("Target.attachToTarget",
                                        {"targetId": target["targetId"], "flatten": True}))
        self._session = attached["sessionId"]
        self.call("Page.enable")
        self.call("Runtime.enable")
        self.call("Emulation.setDeviceMetricsOverride", width=self.width, height=self.height,
                  deviceScaleFactor=1, mobile=False)

    # ---------------------------------------------------------------- use
    def load(self, path: str | os.PathLike[str], ready: str = "typeof mrms_seek === 'function'",
             timeout_s: float = _CALL_TIMEOUT_S) -> None:
        """Open a local file and wait until the JavaScript expression ``ready`` is true."""
        self.call("Page.navigate", url=Path(path).resolve().as_uri())
        import time

        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.evaluate(f"document.readyState === 'complete' && ({ready})"):
                return
            time.sleep(0.05)
        raise ViewerError(f"the page {path} did not finish loading within {timeout_s:g} s")

    def evaluate(self, expression: str) -> Any:
        """Evaluate JavaScript in the page; returns the value (JSON-able results)."""
        reply = self.call("Runtime.evaluate", expression=expression, returnByValue=True,
                          awaitPromise=True)
        if "exceptionDetails" in reply:
            raise ViewerError(f"JavaScript error in the replay page: "
                              f"{reply['exceptionDetails'].get('text', '')} "
                              f"{reply['exceptionDetails'].get('exception', {})}")
        return reply.get("result", {}).get("value")

    def screenshot(self) -> bytes:
        """A PNG of the viewport."""
        data = self.call("Page.captureScreenshot", format="png", fromSurface=True)["data"]
        return base64.b64decode(data)

    def close(self) -> None:
        """Close the browser and remove its profile (idempotent)."""
        ws = getattr(self, "_ws", None)
        if ws is not None:
            try:
                ws.close()
            except Exception:  # pragma: no cover - the process is killed anyway
                pass
            self._ws = None
        self._finalizer()
        if not self._loop.is_closed():
            self._loop.close()

    def __enter__(self) -> HeadlessBrowser:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
