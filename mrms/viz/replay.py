"""Replay a recorded run in Meshcat: a live loopback viewer or one offline HTML file.

Playback uses meshcat's animation (play / pause / time slider / speed in the
viewer's "Animations" panel). Animation frames are taken from the recorded
samples at ``fps`` frames per second of *playback*: frame ``j`` shows the
sample nearest to ``t0 + j * speed / fps``, so ``speed=2`` plays twice as
fast with half the frames, and the HTML size scales with
``duration / speed * fps``.
"""

from __future__ import annotations

import logging
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mrms import _validate as _v
from mrms import limits
from mrms.errors import ConfigError, ResultFileError
from mrms.viz.colors import COLOR_MODES, LEADER_COLOR, error_colors, team_colors
from mrms.viz.server import DEFAULT_HOST

__all__ = ["Replay", "arm_labels", "export_html", "frame_samples", "load_team_arms", "replay",
           "team_colors"]

log = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]
_TRAIL_GREY = (0.35, 0.35, 0.38)
_LABEL_GREY = (0.25, 0.25, 0.28)
_MOTION_SAMPLES = 48  # configurations sampled to find the boxes the arms sweep
_MAX_FPS = 240.0


class Replay:
    """Handle of a replay scene: its URL (if served), its HTML, and cleanup.

    Attributes:
        url: Address of the live viewer, or ``None`` when not served.
        server: The :class:`mrms.viz.ViewerServer`, or ``None``.
        visualizer: The ``meshcat.Visualizer`` of the scene.
        n_frames: Number of animation frames.
        fps: Playback frame rate [1/s].
        speed: Playback speed (simulated seconds per wall-clock second).
        duration: Playback length [s] (wall clock).
    """

    def __init__(self, scene: Any, recorder: Any, server: Any, *, n_frames: int, fps: float,
                 speed: float, title: str) -> None:
        self.scene = scene
        self.visualizer = scene.vis
        self.server = server
        self.url: str | None = server.url if server is not None else None
        self.n_frames = n_frames
        self.fps = fps
        self.speed = speed
        self.duration = (n_frames - 1) / fps if n_frames > 1 else 0.0
        self.title = title
        self._recorder = recorder

    def html(self) -> str:
        """The scene and its animation as one self-contained HTML page."""
        return self._recorder.static_html(self.title)

    def save_html(self, path: str | os.PathLike[str]) -> Path:
        """Write :meth:`html` to ``path`` atomically; returns the path."""
        return self._recorder.save_html(path, self.title)

    def serve_forever(self) -> None:
        """Block until Ctrl-C (KeyboardInterrupt propagates) or the server exits."""
        if self.server is None:
            raise ConfigError("this replay is not served (it was built with serve=False)")
        self.server.serve_forever()

    def close(self) -> None:
        """Stop the server, if any (idempotent)."""
        if self.server is not None:
            self.server.close()

    def __enter__(self) -> Replay:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return (f"Replay(url={self.url!r}, n_frames={self.n_frames}, fps={self.fps:g}, "
                f"speed={self.speed:g})")


def replay(
    result: Any,
    *,
    layout: str = "auto",
    spacing: float | None = None,
    color_by: str = "index",
    trails: bool = True,
    speed: float = 1.0,
    fps: float = 30,
    geometry: str = "light",
    host: str = DEFAULT_HOST,
    port: int | None = None,
    open_browser: bool = False,
    serve: bool = True,
    loop: bool = True,
    arms: Sequence[Any] | None = None,
    arm_files: Sequence[str | os.PathLike[str]] | None = None,
    package_dirs: Sequence[str | os.PathLike[str]] | None = None,
    labels: bool = True,
    ghost: bool = False,
) -> Replay:
    """Build a Meshcat scene of every arm of a run and animate it.

    Args:
        result: A :class:`mrms.Result` or the folder / ``result.npz`` of one.
        layout: ``"auto"`` (default: one row, or several rows one behind the
            other, whichever draws every arm largest), ``"row"``, ``"rows"``
            or ``"circle"``.
        spacing: Distance between bases [m]; default 2.2 x the largest reach.
        color_by: ``"index"`` (each follower its own colour), ``"error"``
            (each follower coloured by its current ‖[e_p, e_v]‖, blue = 0 to
            red = the run's maximum; the leader gold either way) or
            ``"material"`` (every arm in its description's own colours: mesh
            materials and URDF colours; trails keep the team colours).
        trails: Draw each end effector's path as a line.
        speed: Playback speed; 1 is real time.
        fps: Animation frames per second of playback (decimation).
        geometry: ``"light"`` (default: visual meshes decimated to
            20 000 triangles per arm, small HTML), ``"visual"`` (full visual
            meshes) or ``"collision"``.
        host: Interface the viewer listens on (loopback by default).
        port: Web port; default the first free one from 7000.
        open_browser: Open the viewer in the default browser.
        serve: Start a viewer server; ``False`` only builds the scene (for
            :meth:`Replay.save_html`).
        loop: Repeat the animation (otherwise it plays once).
        arms: Leader then followers (``Arm`` objects or names), instead of
            the arms the result records.
        arm_files: Description files replacing the recorded ones (one for
            every arm, or one per distinct description, leader's first); the
            recorded loading options (locked joints, home, ...) still apply.
        package_dirs: Mesh folders replacing the recorded ``package_dirs``.
        labels: Write "leader" / "follower i" over each arm, in its colour.
        ghost: Draw the leader's pose as a translucent gold ghost on every
            follower, so that lag shows at a glance.

    Returns:
        A :class:`Replay`; close it (or use it as a context manager) to stop
        the server.

    Raises:
        ConfigError: Invalid option values (the message lists valid ones).
        ArmSourceError: An arm's recorded description moved or changed since
            the run (its path and SHA-256 are named; pass ``arm_files``).
        ResultFileError: The result names no arms, or an arm cannot be loaded.
        DimensionError: The arms do not match the recorded configurations.
        ViewerError: The server could not start.
    """
    import meshcat

    from mrms.results.result import Result
    from mrms.viz._scene import TeamScene
    from mrms.viz._window import SceneRecorder

    if not isinstance(result, Result):
        result = Result.load(result)
    _check_options(color_by=color_by, speed=speed, fps=fps, trails=trails, layout=layout,
                   geometry=geometry)
    team = load_team_arms(result, arms, arm_files=arm_files, package_dirs=package_dirs)
    _load_geometry(team, geometry)  # after _check_options: geometry is valid
    idx = frame_samples(result.t, speed=speed, fps=fps)
    colors = team_colors(len(team))
    frame_colors = None
    vmax: float | None = None
    if color_by == "error":
        err = np.sqrt(np.sum(result.e_p**2, axis=2) + np.sum(result.e_v**2, axis=2))  # (T, n)
        frame_colors = np.empty((idx.size, len(team), 3))
        frame_colors[:, 0] = LEADER_COLOR
        vmax = float(np.nanmax(err)) if err.size else None
        frame_colors[:, 1:] = error_colors(err[idx], vmax=vmax)
    T = result.t.size
    motion = result.q[np.unique(np.linspace(0, T - 1, min(T, _MOTION_SAMPLES)).round()
                                .astype(int))]

    server = None
    live = None
    if serve:
        from mrms.viz.server import ViewerServer

        server = ViewerServer(host=host, port=port)
        live = server.window()
    try:
        recorder = SceneRecorder(live)
        vis = meshcat.Visualizer(window=recorder)
        start_colors = colors if frame_colors is None else frame_colors[0]
        scene = TeamScene(vis, team, start_colors, layout=layout, spacing=spacing,
                          geometry=geometry, material_colors=color_by == "material",
                          motion=motion, ghosts=ghost)
        if labels:
            label_colors = colors.copy()
            if color_by == "error":  # follower colours change: labels in plain dark grey
                label_colors[1:] = _LABEL_GREY
            scene.draw_labels(arm_labels(team), label_colors)
        if color_by == "error":
            scene.draw_colorbar(vmax if vmax and vmax > 0 else 1.0,
                                "‖[e_p, e_v]‖ [rad, rad/s]")
        paths = scene.tip_paths(result.q)
        scene.frame_motion(paths)
        if trails:
            trail_colors = colors.copy()
            if color_by == "error":
                trail_colors[1:] = _TRAIL_GREY
            scene.draw_trails(paths, trail_colors)
        scene.display(result.q[idx[0]])
        if idx.size > 1:
            anim = scene.animation(result.q[idx], fps, frame_colors)
            vis.set_animation(anim, play=True, repetitions=math.inf if loop else 1)
    except BaseException:
        if server is not None:
            server.close()
        raise
    title = f"mrms replay: {result.metadata.get('scenario', '') or 'run'}"
    rep = Replay(scene, recorder, server, n_frames=int(idx.size), fps=float(fps),
                 speed=float(speed), title=title)
    log.info("replay of %d arms: %d frames at %g fps, speed %g", len(team), idx.size, fps, speed)
    if open_browser and rep.url:
        import webbrowser

        webbrowser.open(rep.url, new=2)
    return rep


def arm_labels(arms: Sequence[Any]) -> list[str]:
    """``"leader"``, ``"follower 1"``, ...; with the arm's name when the team mixes arms."""
    mixed = len({a.name for a in arms}) > 1
    out = []
    for k, arm in enumerate(arms):
        role = "leader" if k == 0 else f"follower {k}"
        out.append(f"{role} ({arm.name})" if mixed else role)
    return out


def export_html(result: Any, path: str | os.PathLike[str], **options: Any) -> Path:
    """Write the replay of ``result`` as one self-contained HTML file (no server).

    Args:
        result: A :class:`mrms.Result` or the folder of one.
        path: Output file; written atomically (temp file, then ``os.replace``).
        **options: Any keyword of :func:`replay` except the server ones.

    Returns:
        The path written.
    """
    for key in ("host", "port", "open_browser", "serve"):
        if key in options:
            raise ConfigError(f"export_html does not start a server; remove option {key!r}")
    return replay(result, serve=False, **options).save_html(path)


# --------------------------------------------------------------------- helpers
def frame_samples(t: FloatArray, *, speed: float = 1.0, fps: float = 30) -> NDArray[np.intp]:
    """Indices of the recorded samples shown at each animation frame.

    Frame ``j`` (played at ``j / fps`` s) shows the sample nearest to
    simulated time ``t[0] + j * speed / fps``.

    Args:
        t: Recorded times [s], shape ``(T,)``, increasing.
        speed: Playback speed.
        fps: Frames per second of playback.

    Returns:
        Integer array of shape ``(F,)`` with
        ``F = floor((t[-1] - t[0]) * fps / speed) + 1``.

    Raises:
        ResultFileError: ``t`` is empty, or its span is not finite.
        ConfigError: ``F`` exceeds the limit ``MRMS_MAX_REPLAY_FRAMES``
            (:mod:`mrms.limits`); nothing has been allocated.
    """
    t = np.asarray(t, dtype=float)
    if t.size == 0:
        raise ResultFileError("the result holds no samples (t is empty); nothing to replay")
    span = float(t[-1] - t[0])
    if not math.isfinite(span) or span < 0:
        raise ResultFileError(f"the recorded times must be finite and increasing, got t[0] = "
                              f"{t[0]!r} and t[-1] = {t[-1]!r}")
    n = int(math.floor(span * fps / speed + 1e-9)) + 1
    limits.check("replay_frames", n, where="replay",
                 what=f"the replay would have {n} animation frames (simulated duration "
                      f"{span:g} s x fps {fps:g} / speed {speed:g})",
                 hint="or play it faster (--speed) or with fewer frames per second (--fps)")
    times = t[0] + np.arange(n) * (speed / fps)
    right = np.clip(np.searchsorted(t, times), 1, max(t.size - 1, 1))
    left = right - 1
    if t.size == 1:
        return np.zeros(n, dtype=np.intp)
    nearer_left = (times - t[left]) <= (t[right] - times)
    return np.where(nearer_left, left, right).astype(np.intp)


def load_team_arms(result: Any, arms: Sequence[Any] | None = None, *,
                   arm_files: Sequence[str | os.PathLike[str]] | None = None,
                   package_dirs: Sequence[str | os.PathLike[str]] | None = None) -> list[Any]:
    """The arms of a run, leader first (see :func:`mrms.results.provenance.load_run_arms`).

    Raises:
        ArmSourceError: A recorded description moved or changed (path and hashes named).
        ResultFileError: No arm information, or an arm that cannot be loaded.
        DimensionError: Wrong number of arms, or an arm whose ``nq`` differs
            from the recorded configurations.
    """
    from mrms.results.provenance import load_run_arms

    return load_run_arms(result, arms, arm_files=arm_files, package_dirs=package_dirs)


def _load_geometry(team: Sequence[Any], kind: str) -> None:
    """Load every distinct arm's meshes now, so a missing mesh says how to point at it."""
    from mrms.errors import MeshNotFoundError
    from mrms.viz._meshes import source_kind

    for arm in {id(a): a for a in team}.values():
        try:
            arm.geometry(source_kind(kind))
        except MeshNotFoundError as exc:
            raise MeshNotFoundError(
                f"{exc}; if the meshes moved since the run, replay with --package-dir DIR "
                "(Python: package_dirs=[DIR]), and --arm PATH [--package-dir DIR] for a moved "
                "description") from exc


def _check_options(*, color_by: str, speed: float, fps: float, trails: bool, layout: str,
                   geometry: str) -> None:
    from mrms.viz._scene import GEOMETRY_KINDS
    from mrms.viz.layout import LAYOUTS

    _v.choice(layout, "layout", LAYOUTS)
    _v.choice(geometry, "geometry", GEOMETRY_KINDS)
    _v.choice(color_by, "color_by", COLOR_MODES)
    _v.real(speed, "speed (1 = real time)", 0.0, low_open=True)
    _v.real(fps, "fps", 0.0, _MAX_FPS, low_open=True)
    _v.boolean(trails, "trails")
