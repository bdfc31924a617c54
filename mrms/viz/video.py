"""Videos of a replay for slides and papers: ``mrms replay DIR --mp4 OUT.mp4`` (or ``--gif``).

The replay page (:func:`mrms.viz.replay`, offline HTML) is opened in one
headless Chromium (:mod:`mrms.viz._browser`); for each video frame ``j``
the page shows playback time ``j / fps`` (``mrms_seek``) and a screenshot
is taken. Frames are encoded as they come: H.264 MP4 through the ffmpeg
that ``imageio-ffmpeg`` ships (no system ffmpeg needed), or an animated
GIF with Pillow (frames reduced to a 256-colour palette, kept in memory
until the end, so GIFs are limited to 1200 frames). The file is written
under a temporary name in the target folder and renamed when complete.

A video frame is a replay animation frame (the replay is built at the
video's frame rate), so frame ``j`` shows the recorded sample nearest to
``t0 + j · speed / fps``.
"""

from __future__ import annotations

import io
import logging
import math
import os
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from mrms.errors import ConfigError, ViewerError

__all__ = ["VIDEO_FORMATS", "render_video"]

log = logging.getLogger(__name__)

#: File suffixes :func:`render_video` writes.
VIDEO_FORMATS: tuple[str, ...] = (".mp4", ".gif")
_MAX_FRAMES = {".mp4": 36_000, ".gif": 1_200}
_MAX_SIZE = 3840
_DEFAULT_FPS = {".mp4": 30.0, ".gif": 10.0}
# meshcat's "Open Controls" panel (dat.GUI) has no place in a video
_HIDE_CONTROLS = ("document.querySelectorAll('.dg.ac, .dg.main')"
                  ".forEach(function (e) { e.style.display = 'none'; }); true")


def _check_size(width: Any, height: Any) -> tuple[int, int]:
    for name, v in (("width", width), ("height", height)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not (
                16 <= v <= _MAX_SIZE) or v % 2:
            raise ConfigError(f"video {name} must be an even number of pixels in [16, "
                              f"{_MAX_SIZE}], got {v!r}")
    return int(width), int(height)


def render_video(result: Any, path: str | os.PathLike[str], *, width: int = 1280,
                 height: int = 800, fps: float | None = None, speed: float = 1.0,
                 progress: bool | None = None, **options: Any) -> Path:
    """Render the replay of ``result`` into an MP4 or GIF file.

    Args:
        result: A :class:`mrms.Result` or its folder.
        path: Output file ending in ``.mp4`` or ``.gif``.
        width, height: Frame size [px] (even numbers; default 1280 x 800).
        fps: Video frames per second (default 30 for MP4, 10 for GIF).
        speed: Playback speed (2 = twice as fast, half the frames).
        progress: Show a progress bar on stderr (default: when stderr is a terminal).
        **options: Other :func:`mrms.viz.replay` keywords (``color_by``,
            ``ghost``, ``geometry``, ``layout``, ...; no server options).

    Returns:
        The path written.

    Raises:
        ConfigError: Unknown suffix, bad size or fps, too many frames, or
            server options.
        ViewerError: Chromium is missing or failed.
    """
    from mrms.results._atomic import atomic_write
    from mrms.viz._browser import HeadlessBrowser
    from mrms.viz.replay import replay

    out = Path(path)
    suffix = out.suffix.lower()
    if suffix not in VIDEO_FORMATS:
        raise ConfigError(f"video file must end in one of {list(VIDEO_FORMATS)}, got {out.name!r}")
    width, height = _check_size(width, height)
    fps = _DEFAULT_FPS[suffix] if fps is None else fps
    if isinstance(fps, bool) or not isinstance(fps, (int, float)) or not (
            math.isfinite(fps) and 0 < fps <= 60):
        raise ConfigError(f"video fps must be a number in (0, 60], got {fps!r}")
    for key in ("host", "port", "open_browser", "serve", "loop"):
        if key in options:
            raise ConfigError(f"a video is rendered without a server; remove option {key!r}")
    rep = replay(result, serve=False, fps=fps, speed=speed, loop=False, **options)
    n_frames = rep.n_frames
    if n_frames > _MAX_FRAMES[suffix]:
        raise ConfigError(
            f"the video would have {n_frames} frames, more than {_MAX_FRAMES[suffix]} for "
            f"{suffix}; raise speed or lower fps")
    bar = _progress(n_frames, progress, out.name)
    with tempfile.TemporaryDirectory(prefix="mrms-video-") as tmp:
        page = rep.save_html(Path(tmp) / "replay.html")
        with HeadlessBrowser(width, height) as browser:
            browser.load(page)
            browser.evaluate(_HIDE_CONTROLS)
            frames = _frames(browser, n_frames, fps, bar)
            if suffix == ".mp4":
                _write_mp4(out, frames, width, height, fps)
            else:
                with atomic_write(out, "wb") as fh:
                    _write_gif(fh, frames, fps)
    if bar is not None:
        bar.close()
    log.info("wrote %s: %d frames at %g fps, %dx%d", out, n_frames, fps, width, height)
    return out


def _progress(total: int, enabled: bool | None, name: str) -> Any:
    if enabled is None:
        enabled = sys.stderr.isatty()
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=f"rendering {name}", unit="frame", file=sys.stderr,
                dynamic_ncols=True)


def _frames(browser: Any, n_frames: int, fps: float, bar: Any) -> Any:
    """RGB arrays (height, width, 3) of playback times 0, 1/fps, ..."""
    from PIL import Image

    for j in range(n_frames):
        browser.evaluate(f"mrms_seek({j / fps!r})")
        png = browser.screenshot()
        with Image.open(io.BytesIO(png)) as img:
            frame = np.asarray(img.convert("RGB"))
        if bar is not None:
            bar.update(1)
        yield frame


def _write_mp4(out: Path, frames: Any, width: int, height: int, fps: float) -> None:
    try:
        import imageio_ffmpeg
    except ImportError as exc:  # pragma: no cover - a dependency of mrms
        raise ViewerError("writing MP4 needs the imageio-ffmpeg package (pip install "
                          "imageio-ffmpeg)") from exc
    from mrms.results._atomic import usual_mode

    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{out.stem}.", suffix=".mp4", dir=out.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        writer = imageio_ffmpeg.write_frames(
            str(tmp), (width, height), fps=fps, codec="libx264", pix_fmt_in="rgb24",
            pix_fmt_out="yuv420p", quality=8, macro_block_size=2, ffmpeg_log_level="error")
        writer.send(None)
        try:
            for frame in frames:
                if frame.shape[:2] != (height, width):
                    raise ViewerError(f"Chromium returned a {frame.shape[1]}x{frame.shape[0]} "
                                      f"frame for a {width}x{height} video")
                writer.send(np.ascontiguousarray(frame))
        finally:
            writer.close()
        os.chmod(tmp, usual_mode())  # mkstemp made it 0600
        os.replace(tmp, out)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _write_gif(fh: Any, frames: Any, fps: float) -> None:
    from PIL import Image

    images = [Image.fromarray(f).quantize(colors=255, method=Image.Quantize.MEDIANCUT)
              for f in frames]
    if not images:
        raise ViewerError("no frames to write")
    images[0].save(fh, format="GIF", save_all=True, append_images=images[1:], loop=0,
                   duration=int(round(1000.0 / fps)), optimize=False, disposal=1)
