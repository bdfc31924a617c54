"""Colours of a team in the replay: the shared palette (:mod:`mrms.palette`) and the modes.

The leader is gold; followers take :func:`mrms.palette.follower_colors` (the
same colours as in the plots and topology drawings), or the sync-error map,
or the description's own materials.
"""

from __future__ import annotations

from mrms.palette import (
    LEADER_COLOR,
    error_colormap,
    error_colors,
    follower_colors,
    rgb_to_hex,
    rgb_to_int,
    team_colors,
)

__all__ = ["COLOR_MODES", "LEADER_COLOR", "error_colormap", "error_colors", "follower_colors",
           "rgb_to_hex", "rgb_to_int", "team_colors"]

#: Accepted values of ``color_by``: one colour per follower, the current sync
#: error, or the description's own materials (mesh files and URDF colours).
COLOR_MODES: tuple[str, ...] = ("index", "error", "material")
