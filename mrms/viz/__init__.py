"""mrms.viz: watch a team in the browser with Meshcat.

* :func:`replay` — one scene with every arm of a recorded run side by side,
  animated (live loopback viewer, or :meth:`Replay.save_html` /
  :func:`export_html` for one offline HTML file);
* :func:`render_video` — the replay as an MP4 or GIF file (headless
  Chromium frames, ``imageio-ffmpeg`` or Pillow), for slides and papers;
* :class:`LiveView` — a simulator ``observer`` that draws the run while it
  runs, at a fixed frame rate;
* :class:`ViewerServer` — the loopback Meshcat server both use, stopped when
  mrms exits.

meshcat is imported only when one of these is used.
"""

from mrms.viz.live import LiveView
from mrms.viz.replay import Replay, export_html, replay
from mrms.viz.server import ViewerError, ViewerServer
from mrms.viz.video import render_video

__all__ = ["LiveView", "Replay", "ViewerError", "ViewerServer", "export_html", "render_video",
           "replay"]
