"""A meshcat "window" that records the scene (for offline HTML) and can forward it live.

meshcat's ``Visualizer`` sends every command through its window. This one
keeps the latest command per (type, path, property), like meshcat's server
tree, and writes them as one self-contained HTML page with the animation
*last*: meshcat's own ``static_html()`` walks its tree root first, so the
animation (stored at the root) is bound before the meshes exist and colour
tracks on meshes are lost. Sending to a live server, the animation is
stored at ``/meshcat/_animation`` instead of the root for the same reason
(browsers that connect later receive it after the meshes).
"""

from __future__ import annotations

import base64
import os
from collections import OrderedDict
from pathlib import Path
from typing import Any

__all__ = ["SceneRecorder", "pack", "pack_transform"]

#: Server-side path of the animation (see the module docstring).
ANIMATION_PATH = "/meshcat/_animation"

_HTML = r"""<!DOCTYPE html>
<html>
  <head><meta charset="utf-8"><title>{title}</title></head>
  <body>
    <div id="meshcat-pane"></div>
    <script>
{mainjs}
    </script>
    <script>
      var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
      // base64 msgpack meshcat commands, applied synchronously and in order: the
      // animation comes after the meshes it animates.
      var mrms_commands = [
{commands}
      ];
      function mrms_decode(s) {{
        var bin = atob(s), n = bin.length, out = new Uint8Array(n);
        for (var i = 0; i < n; i++) out[i] = bin.charCodeAt(i);
        return out;
      }}
      for (var i = 0; i < mrms_commands.length; i++) {{
        viewer.handle_command_bytearray(mrms_decode(mrms_commands[i]));
        mrms_commands[i] = null;
      }}
      // The nearest camera distance from which every framed point is in view in this
      // window's aspect (the search of mrms.viz.layout.camera_distance), on every resize.
      var mrms_fit = {fit};
      function mrms_fits(d, aspect) {{
        var e = mrms_fit.elevation * Math.PI / 180, tv = Math.tan(mrms_fit.fov * Math.PI / 360);
        var c = Math.cos(e), s = Math.sin(e), lim = 1 - mrms_fit.border;
        for (var i = 0; i < mrms_fit.points.length; i++) {{
          var p = mrms_fit.points[i];
          // camera at d (0, -c, s) looking at the origin; right (1, 0, 0), up (0, s, c)
          var rx = p[0], ry = p[1] + d * c, rz = p[2] - d * s;
          var depth = ry * c - rz * s;
          if (depth <= 0.05) return false;
          if (Math.abs(rx) / (depth * tv * aspect) > lim) return false;
          if (Math.abs(ry * s + rz * c) / (depth * tv) > lim) return false;
        }}
        return true;
      }}
      function mrms_refit() {{
        if (!mrms_fit) return;
        var aspect = window.innerWidth / Math.max(window.innerHeight, 1);
        var lo = 0, hi = 1;
        while (!mrms_fits(hi, aspect) && hi < 1e6) hi *= 2;
        for (var k = 0; k < 40; k++) {{
          var mid = 0.5 * (lo + hi);
          if (mrms_fits(mid, aspect)) hi = mid; else lo = mid;
        }}
        var d = Math.max(hi, 0.3), e = mrms_fit.elevation * Math.PI / 180;
        // world offset (0, -d cos e, d sin e) in the camera's y-up frame: (x, z, -y)
        viewer.handle_command({{type: "set_property", property: "position",
                               path: "/Cameras/default/rotated/<object>",
                               value: [0, d * Math.sin(e), d * Math.cos(e)]}});
      }}
      mrms_refit();
      window.addEventListener("resize", mrms_refit);
      // Show playback time t [s], paused (video frames and #t= links use this).
      function mrms_seek(t) {{
        if (viewer.animator.actions.length > 0) {{
          viewer.animator.pause();
          viewer.animator.seek(t);
        }}
        viewer.render();
        return t;
      }}
      // replay.html#t=2.5 opens paused at 2.5 s of playback (the time slider's unit).
      var mrms_hash = /[#&]t=([0-9]*\.?[0-9]+)/.exec(window.location.hash);
      if (mrms_hash && viewer.animator.actions.length > 0) {{
        mrms_seek(parseFloat(mrms_hash[1]));
      }}
      document.title = {title_done};
    </script>
    <style>
      body {{ margin: 0; }}
      #meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
    </style>
  </body>
</html>
"""


def pack(data: dict[str, Any]) -> bytes:
    """msgpack bytes of a lowered meshcat command (floats in single precision)."""
    import umsgpack

    return bytes(umsgpack.packb(data, force_float_precision="single"))


def pack_transform(path: str, matrix: Any) -> bytes:
    """The bytes :func:`pack` gives for ``SetTransform(matrix, path)``, 20x faster.

    A ``set_transform`` command is ``{"type", "path", "matrix": 16 floats}``
    (column-major); this writes that msgpack map directly.
    """
    import numpy as np

    p = path.encode("utf-8")
    if len(p) < 32:
        head = bytes([0xA0 | len(p)])
    elif len(p) < 256:
        head = bytes([0xD9, len(p)])
    else:
        head = bytes([0xDA]) + len(p).to_bytes(2, "big")
    cells = np.empty(16, dtype=[("tag", "u1"), ("value", ">f4")])
    cells["tag"] = 0xCA  # float 32
    cells["value"] = np.asarray(matrix, dtype=float).T.reshape(16)
    return b"".join((_TRANSFORM_PREFIX, head, p, _MATRIX_KEY, cells.tobytes()))


_TRANSFORM_PREFIX = b"\x83\xa4type\xadset_transform\xa4path"
_MATRIX_KEY = b"\xa6matrix\xdc\x00\x10"


class SceneRecorder:
    """Stand-in for ``meshcat.visualizer.ViewerWindow``.

    Args:
        live: Optional connected window (see :mod:`mrms.viz.server`) that
            receives every command too.
    """

    def __init__(self, live: Any = None) -> None:
        self.live = live
        self.web_url = getattr(live, "web_url", None)
        self._state: OrderedDict[tuple[str, str, str], bytes] = OrderedDict()
        self._animation: bytes | None = None
        #: Camera framing the page recomputes for its window (see TeamScene.frame).
        self.camera_fit: dict[str, Any] | None = None

    # ----------------------------------------------------- window protocol
    def send(self, command: Any) -> None:
        """Record (and forward) one meshcat command."""
        data = command.lower()
        kind, path = data["type"], data["path"]
        packed = pack(data)
        if kind == "set_animation":
            self._animation = packed
            path = ANIMATION_PATH
        elif kind == "delete":
            prefix = path.rstrip("/") + "/"
            for key in [k for k in self._state if k[1] == path or k[1].startswith(prefix)]:
                del self._state[key]
        else:
            self._state[(kind, path, str(data.get("property", "")))] = packed
        if self.live is not None:
            self.live.send_packed(kind, path, packed)

    def send_transforms(self, items: list[tuple[str, Any]]) -> None:
        """Set many transforms at once: ``items`` are ``(path, 4x4 matrix)``.

        Forwarded to the live window as one pipelined batch (no round trip
        per command).
        """
        packed = [(path, pack_transform(path, m)) for path, m in items]
        for path, data in packed:
            self._state[("set_transform", path, "")] = data
        if self.live is not None:
            self.live.send_packed_batch([("set_transform", path, data) for path, data in packed])

    def close(self) -> None:
        """Close the live window, if any."""
        if self.live is not None:
            self.live.close()

    # ------------------------------------------------------------- export
    def commands(self) -> list[bytes]:
        """The scene as packed commands, animation last."""
        out = list(self._state.values())
        if self._animation is not None:
            out.append(self._animation)
        return out

    def static_html(self, title: str = "mrms replay") -> str:
        """One self-contained HTML page (viewer code and scene inline; no network).

        Opened as ``page.html#t=SECONDS`` it starts paused at that playback time.
        """
        from meshcat.servers.zmqserver import VIEWER_ROOT

        mainjs = Path(VIEWER_ROOT, "main.min.js").read_text(encoding="utf-8")
        commands = ",\n".join(
            '"' + base64.b64encode(c).decode("ascii") + '"'
            for c in self.commands())
        safe = title.replace("<", "").replace(">", "").replace("&", "")
        import json

        return _HTML.format(title=safe, mainjs=mainjs, commands=commands,
                            fit=json.dumps(self.camera_fit), title_done=repr(safe + " (loaded)"))

    def save_html(self, path: str | os.PathLike[str], title: str = "mrms replay") -> Path:
        """Write :meth:`static_html` to ``path`` atomically (temp file + ``os.replace``)."""
        from mrms.results._atomic import atomic_write

        path = Path(path)
        data = self.static_html(title).encode("utf-8")
        umask = os.umask(0)
        os.umask(umask)
        with atomic_write(path, "wb") as fh:
            if hasattr(os, "fchmod"):  # mkstemp makes 0600; a page is meant to be shared
                os.fchmod(fh.fileno(), 0o666 & ~umask)
            fh.write(data)
        return path
