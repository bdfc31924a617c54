"""Locating the robots shipped by the ``example-robot-data`` wheel.

The PyPI wheel (6.0.0) installs URDF, SRDF and meshes under
``cmeel.prefix/share/example-robot-data/robots`` but no Python loader, so
mrms finds the folder through :mod:`importlib.metadata`. Meshes resolve
only with ``package_dirs`` set to the ``cmeel.prefix/share`` folder itself.
"""

from __future__ import annotations

import functools
import importlib.metadata
from pathlib import Path

from mrms.errors import ArmNotFoundError

__all__ = ["erd_robots_dir", "erd_share_dir"]


@functools.lru_cache(maxsize=1)
def erd_share_dir() -> Path:
    """The ``cmeel.prefix/share`` folder holding ``example-robot-data``.

    Raises:
        ArmNotFoundError: If the wheel is not installed or has another layout.
    """
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError as exc:
        raise ArmNotFoundError(
            "the package 'example-robot-data' is not installed; "
            "install it with `pip install example-robot-data`"
        ) from exc
    share = Path(str(dist.locate_file("cmeel.prefix/share")))
    if not (share / "example-robot-data" / "robots").is_dir():
        raise ArmNotFoundError(
            f"example-robot-data {dist.version} is installed but has no "
            f"'cmeel.prefix/share/example-robot-data/robots' folder (looked in {share})"
        )
    return share


def erd_robots_dir() -> Path:
    """The ``.../share/example-robot-data/robots`` folder."""
    return erd_share_dir() / "example-robot-data" / "robots"
