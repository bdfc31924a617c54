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
      // replay.html#t=2.5 opens paused at 2.5 s of playback (the time slider's unit).
      var mrms_seek = /[#&]t=([0-9]*\.?[0-9]+)/.exec(window.location.hash);
      if (mrms_seek && viewer.animator.actions.length > 0) {{
        viewer.animator.pause();
        viewer.animator.seek(parseFloat(mrms_seek[1]));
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
        return _HTML.format(title=safe, mainjs=mainjs, commands=commands,
                            title_done=repr(safe + " (loaded)"))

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
