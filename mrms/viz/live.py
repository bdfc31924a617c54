"""Draw a simulation while it runs: a throttled observer for :class:`mrms.sim.Simulator`.

The simulator calls its ``observer(t, q)`` at every recorded sample.
:class:`LiveView` accepts at most ``fps`` samples per second of *wall-clock*
time and returns at once for calls that come sooner; an accepted sample is
copied into a one-slot mailbox and drawn by a background thread (newest
sample wins if drawing falls behind), so the simulation never waits for the
browser. The cost left to the run is the copy and the drawing thread's share
of the interpreter (forward kinematics and one pipelined ZeroMQ batch of
transforms per frame). After the run, :meth:`LiveView.show_result` turns the
scene into a replay of the whole run.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mrms import _validate as _v
from mrms.viz.server import DEFAULT_HOST

__all__ = ["LiveView"]

log = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]
_TRAIL_PERIOD_S = 0.5  # wall-clock seconds between trail redraws
_TRAIL_POINTS = 600


class LiveView:
    """A live Meshcat view of a team, usable as a simulator observer.

    Args:
        arms: Leader first, then followers (``Arm`` objects).
        layout: ``"row"`` or ``"circle"``.
        spacing: Distance between bases [m]; default from the arms' reach.
        trails: Draw the recent end-effector paths.
        fps: Largest number of frames drawn per wall-clock second.
        geometry: ``"light"`` (decimated visual), ``"visual"`` or ``"collision"`` meshes.
        host: Interface the viewer listens on (loopback by default).
        port: Web port; default the first free one from 7000.
        open_browser: Open the viewer in the default browser.

    Attributes:
        url: Address of the viewer.
        calls: Observer calls received.
        frames_drawn: Frames actually drawn.
        draw_time: Wall-clock time spent drawing [s].

    Example:
        >>> view = LiveView.attach(sim)  # doctest: +SKIP
        >>> result = sim.run()           # drawn at <= 30 fps  # doctest: +SKIP
        >>> view.close()  # doctest: +SKIP
    """

    def __init__(self, arms: Sequence[Any], *, layout: str = "row", spacing: float | None = None,
                 trails: bool = True, fps: float = 30, geometry: str = "light",
                 host: str = DEFAULT_HOST, port: int | None = None,
                 open_browser: bool = False) -> None:
        _v.real(fps, "live view fps", 0.0, low_open=True)
        import meshcat

        from mrms.viz._scene import TeamScene
        from mrms.viz._window import SceneRecorder
        from mrms.viz.replay import team_colors
        from mrms.viz.server import ViewerServer

        self.arms = list(arms)
        self.colors = team_colors(len(self.arms))
        self.min_interval = 1.0 / float(fps)
        self.server = ViewerServer(host=host, port=port)
        try:
            self._recorder = SceneRecorder(self.server.window())
            vis = meshcat.Visualizer(window=self._recorder)
            self.scene = TeamScene(vis, self.arms, self.colors, layout=layout, spacing=spacing,
                                   geometry=geometry)
            self.scene.display(np.stack([a.q_home for a in self.arms]))
        except BaseException:
            self.server.close()
            raise
        self.url: str = self.server.url
        self.trails = bool(trails)
        self.calls = 0
        self.frames_drawn = 0
        self.draw_time = 0.0
        self.error: BaseException | None = None
        self._last_accept = -math.inf
        self._last_trail = -math.inf
        self._trail: list[list[FloatArray]] = [[] for _ in self.arms]
        self._cv = threading.Condition()
        self._slot: tuple[float, FloatArray] | None = None
        self._busy = False
        self._stop = False
        self._lock = threading.Lock()  # one user of the scene at a time
        self._thread = threading.Thread(target=self._draw_loop, daemon=True,
                                        name=f"mrms-live-view-{self.server.pid}")
        self._thread.start()
        if open_browser:
            import webbrowser

            webbrowser.open(self.url, new=2)

    @classmethod
    def attach(cls, sim: Any, **options: Any) -> LiveView:
        """A view of ``sim``'s team, installed as ``sim.observer``; options as for the class."""
        view = cls([sim.team.leader, *sim.team.followers], **options)
        sim.observer = view
        return view

    # ------------------------------------------------------------ observer
    def __call__(self, t: float, q_all: FloatArray) -> None:
        """Queue ``q_all`` (shape ``(n_arms, nq)``) for drawing, unless the last is too recent."""
        self.calls += 1
        now = time.perf_counter()
        if now - self._last_accept < self.min_interval or self._stop:
            return
        self._last_accept = now
        with self._cv:
            self._slot = (float(t), np.array(q_all, dtype=float))
            self._cv.notify()

    def _draw_loop(self) -> None:
        while True:
            with self._cv:
                while self._slot is None and not self._stop:
                    self._cv.wait()
                if self._stop:
                    return
                _, q_all = self._slot  # type: ignore[misc]
                self._slot = None
                self._busy = True
            start = time.perf_counter()
            try:
                with self._lock:
                    self.scene.display(q_all)
                    if self.trails:
                        self._update_trails(q_all, start)
                self.frames_drawn += 1
            except Exception as exc:  # e.g. the server was stopped: stop drawing, keep running
                log.warning("live view stopped drawing: %s", exc)
                self.error = exc
                self._stop = True
            finally:
                self.draw_time += time.perf_counter() - start
                with self._cv:
                    self._busy = False
                    self._cv.notify_all()

    def flush(self, timeout: float = 10.0) -> None:
        """Wait until the queued sample, if any, has been drawn."""
        deadline = time.monotonic() + timeout
        with self._cv:
            while (self._slot is not None or self._busy) and not self._stop:
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    break
                self._cv.wait(remaining)

    def _update_trails(self, q_all: FloatArray, now: float) -> None:
        from mrms.viz._scene import tip_positions

        for k, arm in enumerate(self.arms):
            buf = self._trail[k]
            buf.append(tip_positions(arm, np.asarray(q_all[k])[None])[0])
            del buf[:-_TRAIL_POINTS]
        if now - self._last_trail >= _TRAIL_PERIOD_S:
            self._last_trail = now
            self._draw_trails()

    def _draw_trails(self) -> None:
        import meshcat.geometry as mg

        from mrms.viz.colors import rgb_to_int

        for k, buf in enumerate(self._trail):
            if len(buf) < 2:
                continue
            pts = np.array(buf, dtype=np.float32).T
            material = mg.LineBasicMaterial(color=rgb_to_int(self.colors[k]))
            self.scene.vis[f"{self.scene.roots[k]}/trail"].set_object(
                mg.Line(mg.PointsGeometry(pts), material))

    # ---------------------------------------------------------------- after
    def show_result(self, result: Any, *, speed: float = 1.0, fps: float = 30) -> None:
        """Replace the live picture by a looping replay of ``result`` (same scene)."""
        import math as _math

        from mrms.viz.replay import frame_samples

        self.flush()
        self._stop_thread()
        idx = frame_samples(result.t, speed=speed, fps=fps)
        with self._lock:
            if self.trails:
                self.scene.draw_trails(self.scene.tip_paths(result.q), self.colors)
            self.scene.display(result.q[idx[0]])
            if idx.size > 1:
                anim = self.scene.animation(result.q[idx], fps)
                self.scene.vis.set_animation(anim, play=True, repetitions=_math.inf)

    def html(self) -> str:
        """The current scene as one self-contained HTML page."""
        return str(self._recorder.static_html("mrms live view"))

    def stats(self) -> dict[str, float]:
        """Observer calls, frames drawn and drawing time [s]."""
        return {"calls": self.calls, "frames_drawn": self.frames_drawn,
                "draw_time_s": self.draw_time}

    def _stop_thread(self) -> None:
        with self._cv:
            self._stop = True
            self._cv.notify_all()
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join(10.0)

    def close(self) -> None:
        """Stop drawing and stop the server (idempotent)."""
        self._stop_thread()
        self.server.close()

    def __enter__(self) -> LiveView:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
