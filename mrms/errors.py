"""Exception hierarchy of mrms.

Every error the library raises on purpose derives from :class:`MrmsError`.
Each subclass also derives from the matching built-in exception, so callers
can catch either ``mrms.TopologyError`` or plain ``ValueError``.
Messages name the offending file, link, joint, follower or configuration key
and, where there is a finite set of valid choices, list them.
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "ArmNotFoundError",
    "ArmSourceError",
    "ConfigError",
    "DimensionError",
    "MeshNotFoundError",
    "MrmsError",
    "OutputError",
    "ResultFileError",
    "SimulationDiverged",
    "TopologyError",
    "URDFError",
    "URDFPhysicsError",
    "URDFSecurityError",
    "URDFStructureError",
    "URDFSyntaxError",
    "ViewerError",
    "XacroError",
]


class MrmsError(Exception):
    """Root of all mrms exceptions."""


class ArmNotFoundError(MrmsError, LookupError):
    """A registry name that is neither a built-in arm nor an existing file."""


class URDFError(MrmsError, ValueError):
    """A URDF that mrms refuses to use. Subclasses say why."""


class URDFSyntaxError(URDFError):
    """Malformed, empty, truncated or binary XML; not a ``<robot>`` document."""


class URDFSecurityError(URDFError):
    """Entities, DTDs, XInclude, or mesh paths that leave the allowed roots."""


class URDFStructureError(URDFError):
    """Kinematic structure problems: cycles, several roots, no movable joint..."""


class URDFPhysicsError(URDFError):
    """Non-physical inertial data: mass <= 0 or non-finite, bad inertia."""


class MeshNotFoundError(URDFError, FileNotFoundError):
    """A mesh the URDF references does not exist under the package roots."""


class XacroError(URDFError):
    """A xacro file could not be expanded (or the ``xacro`` package is not installed)."""


class TopologyError(MrmsError, ValueError):
    """A communication graph mrms cannot use (e.g. no spanning tree)."""


class ConfigError(MrmsError, ValueError):
    """An invalid configuration value; the message names its key path."""


class DimensionError(MrmsError, ValueError):
    """Shapes that do not fit: DOF mismatches between arms, gains, trajectories."""


class ResultFileError(MrmsError, ValueError):
    """A result file that is missing, corrupt, or holds forbidden content."""


class ArmSourceError(ResultFileError):
    """A run's recorded arm description is gone or has changed since the run.

    Attributes:
        origin: The recorded :class:`mrms.robots.origin.ArmOrigin`.
    """

    def __init__(self, message: str, *, origin: Any = None) -> None:
        super().__init__(message)
        self.origin = origin


class OutputError(MrmsError, ValueError):
    """An output path a command refuses to write: it exists (no ``--overwrite``),
    is not a regular file or folder, or is one of the command's inputs."""


class ViewerError(MrmsError, RuntimeError):
    """The Meshcat server could not start, or stopped answering."""


class SimulationDiverged(MrmsError, RuntimeError):
    """The simulated state became non-finite or left its sanity bound.

    Attributes:
        time: Simulation time [s] at which divergence was detected.
        arm: Index of the offending arm (0 = leader, 1..n = followers).
        joint: Name of the offending joint (or its index as a string).
        result: The partial :class:`mrms.Result` up to the last finite sample,
            flagged ``diverged=True``; ``None`` if nothing was recorded.
    """

    def __init__(
        self,
        message: str,
        *,
        time: float,
        arm: int,
        joint: str,
        result: Any = None,
    ) -> None:
        super().__init__(message)
        self.time = time
        self.arm = arm
        self.joint = joint
        self.result = result
