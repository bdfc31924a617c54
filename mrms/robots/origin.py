"""Where an arm came from: enough to load the same arm again, and to notice if it changed.

:func:`mrms.load_arm` attaches an :class:`ArmOrigin` to every arm it returns
(``arm.origin``): the name or path it was given, the resolved description
file and the SHA-256 of its bytes, and every keyword it was called with
(package folders, locked joints, SRDF, home, gravity, and any option added
later), with relative paths made absolute, and the SHA-256 of every mesh file an
``inertia_from`` estimate read (those meshes set the arm's masses and
inertias as much as the description does). Results store one origin per arm
(``metadata["arm_sources"]``), so a run can be replayed, plotted and re-run
from its folder alone, and a description that moved or changed since the run
(or whose estimate's meshes did) is refused with its path and hashes instead of
being drawn or re-run wrongly.

:func:`record_origin` is the decorator that does the recording; it is
generic over ``load_arm``'s keywords, so a new loading option is recorded
without changes here (list it in :data:`PATH_OPTIONS` if it holds paths).
"""

from __future__ import annotations

import functools
import hashlib
import inspect
import logging
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, TypeVar

from mrms import _validate as _v
from mrms.errors import ArmSourceError, ResultFileError

__all__ = ["ORIGIN_KINDS", "PATH_OPTIONS", "ArmOrigin", "file_sha256", "record_origin"]

log = logging.getLogger(__name__)

#: ``ArmOrigin.kind`` values: a registry name, a generated ``chain-N``, or a file.
ORIGIN_KINDS: tuple[str, ...] = ("builtin", "generated", "file")
#: Keywords of ``load_arm`` holding paths: a path or a list of paths, made absolute.
PATH_OPTIONS: frozenset[str] = frozenset({"package_dirs", "srdf"})
#: Keywords that change how an arm is loaded, not which arm it is (not recorded).
_NOT_RECORDED: frozenset[str] = frozenset({"geometry"})
#: Keywords ``load_arm`` also takes as one string for a list of one.
_LIST_OPTIONS: frozenset[str] = frozenset({"package_dirs", "lock_joints"})
_HASH_CHUNK = 1 << 20

F = TypeVar("F", bound=Callable[..., Any])


def file_sha256(path: str | Path) -> str:
    """Hex SHA-256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(_HASH_CHUNK), b""):
            h.update(chunk)
    return h.hexdigest()


@dataclass(frozen=True)
class ArmOrigin:
    """How an arm was loaded (see the module docstring).

    Attributes:
        kind: ``"builtin"``, ``"generated"`` (``chain-N``) or ``"file"``.
        name: The name or path exactly as given to :func:`mrms.load_arm`.
        path: Resolved absolute path of the description file (URDF, MJCF,
            xacro); ``""`` for generated arms.
        sha256: SHA-256 of the description file's bytes (``""`` if generated).
        options: Every other keyword ``load_arm`` was called with (paths absolute).
        srdf_sha256: SHA-256 of the SRDF file, if one was given.
        inertia_meshes: ``{absolute path: SHA-256}`` of the mesh files an
            ``inertia_from`` estimate read, in the order read (empty without one).
    """

    kind: Literal["builtin", "generated", "file"]
    name: str
    path: str = ""
    sha256: str = ""
    options: dict[str, Any] = field(default_factory=dict)
    srdf_sha256: str = ""
    inertia_meshes: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        _v.choice(self.kind, "arm origin kind", ORIGIN_KINDS, error=ResultFileError)
        _v.string(self.name, "arm origin name", empty=False, error=ResultFileError)
        object.__setattr__(self, "options",
                           _v.table(self.options, "arm origin options", error=ResultFileError))
        meshes = _v.table(self.inertia_meshes, "arm origin inertia_meshes", error=ResultFileError)
        if not all(isinstance(k, str) and isinstance(v, str) for k, v in meshes.items()):
            raise ResultFileError("arm origin inertia_meshes must be a table of mesh path -> "
                                  f"sha256 strings, got {self.inertia_meshes!r}")
        object.__setattr__(self, "inertia_meshes", meshes)

    # ------------------------------------------------------------ plain data
    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly dictionary (what results store)."""
        out: dict[str, Any] = {"kind": self.kind, "name": self.name, "path": self.path,
                               "sha256": self.sha256, "options": dict(self.options)}
        if self.srdf_sha256:
            out["srdf_sha256"] = self.srdf_sha256
        if self.inertia_meshes:
            out["inertia_meshes"] = dict(self.inertia_meshes)
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> ArmOrigin:
        """Inverse of :meth:`to_dict`.

        Raises:
            ResultFileError: Not a table, or unknown / ill-typed keys.
        """
        data = _v.table(data, "an arm source", error=ResultFileError)
        _v.known_keys(data, "arm source", ("kind", "name", "path", "sha256", "options",
                                           "srdf_sha256", "inertia_meshes"),
                      error=ResultFileError)
        for key in ("kind", "name", "path", "sha256", "srdf_sha256"):
            if key in data:
                _v.string(data[key], f"arm source.{key}", error=ResultFileError)
        return cls(**data)

    def arm_table(self) -> str | dict[str, Any]:
        """The arm as an experiment-file entry (``arms = [...]``): a name or a table."""
        target = self.path if self.kind == "file" else self.name
        if not self.options:
            return target
        return {"urdf": target, **self.options}

    def describe(self) -> str:
        """One line: the description and its hash."""
        if self.kind == "generated":
            return f"generated arm {self.name!r}"
        short = self.sha256[:12] if self.sha256 else "unknown"
        what = f"built-in arm {self.name!r} from {self.path}" if self.kind == "builtin" \
            else self.path
        return f"{what} (sha256 {short}…)"

    # -------------------------------------------------------------- loading
    def check(self, who: str = "", *, meshes: bool = True) -> None:
        """Raise if the description file is gone or its bytes changed since the load.

        The SRDF and the meshes an ``inertia_from`` estimate read are checked
        the same way. Built-in arms are identified by their name: a different
        file (another ``example-robot-data`` install) is logged, not refused.

        Args:
            who: Whose description it is, for the message (``"the leader"``).
            meshes: Also check the estimate's meshes at their recorded paths
                (:meth:`load` skips this when other package folders are given,
                and compares the meshes it then reads by content instead).

        Raises:
            ArmSourceError: A file arm whose description, SRDF or estimate mesh
                is missing, unreadable or changed.
        """
        if self.kind == "generated" or not self.path:
            return
        path = Path(self.path)
        of = f" of {who}" if who else ""
        try:
            now = file_sha256(path)
        except OSError as exc:
            if self.kind == "builtin":
                return  # load_arm(name) finds the installed copy
            raise ArmSourceError(
                f"the arm description {self.path}{of} (sha256 {self.sha256}) "
                f"cannot be read: {exc.strerror or exc}; it was moved or deleted",
                origin=self) from exc
        if self.sha256 and now != self.sha256:
            if self.kind == "builtin":
                log.warning("built-in arm %r: %s changed since the run (sha256 was %s, now %s)",
                            self.name, self.path, self.sha256, now)
                return
            raise ArmSourceError(
                f"the arm description {self.path}{of} has changed since the run: sha256 was "
                f"{self.sha256}, now {now}", origin=self)
        srdf = self.options.get("srdf")
        if self.srdf_sha256 and isinstance(srdf, str) and self.kind == "file":
            try:
                srdf_now = file_sha256(srdf)
            except OSError as exc:
                raise ArmSourceError(f"the SRDF {srdf}{of} (sha256 {self.srdf_sha256}) "
                                     f"cannot be read: {exc.strerror or exc}",
                                     origin=self) from exc
            if srdf_now != self.srdf_sha256:
                raise ArmSourceError(f"the SRDF {srdf}{of} has changed since the run: sha256 was "
                                     f"{self.srdf_sha256}, now {srdf_now}", origin=self)
        if meshes:
            self._check_meshes(of)

    def _estimate_text(self) -> str:
        return (f"from which its inertials were estimated (inertia_from="
                f"{self.options.get('inertia_from')!r})")

    def _check_meshes(self, of: str) -> None:
        """The estimate's meshes at their recorded paths (see :meth:`check`)."""
        for mesh, recorded in self.inertia_meshes.items():
            try:
                now = file_sha256(mesh)
            except OSError as exc:
                if self.kind == "builtin":
                    continue
                raise ArmSourceError(
                    f"the mesh {mesh}{of} (sha256 {recorded}), {self._estimate_text()}, cannot be "
                    f"read: {exc.strerror or exc}; it was moved or deleted (if its package "
                    "moved, pass --package-dir DIR)", origin=self) from exc
            if now != recorded:
                if self.kind == "builtin":
                    log.warning("built-in arm %r: mesh %s changed since the run (sha256 was %s, "
                                "now %s)", self.name, mesh, recorded, now)
                    continue
                raise ArmSourceError(
                    f"the mesh {mesh}{of}, {self._estimate_text()}, has changed since the run: "
                    f"sha256 was {recorded}, now {now}; the arm's masses and inertias would "
                    "differ from the run's", origin=self)

    def _check_same_estimate(self, arm: Any, of: str) -> None:
        """The meshes the reloaded ``arm``'s estimate read hold the run's bytes.

        Compared by content in the order read, so meshes found in other package
        folders (``package_dirs=``) are accepted when they are the same files.
        """
        if self.kind == "builtin" or not self.inertia_meshes:
            return
        now = [(p, file_sha256(p)) for p in getattr(arm, "inertia_meshes", ())]
        was = list(self.inertia_meshes.items())
        for (old_path, old_hash), (new_path, new_hash) in zip(was, now, strict=False):
            if old_hash != new_hash:
                raise ArmSourceError(
                    f"the mesh {new_path}{of} (the run read {old_path}), "
                    f"{self._estimate_text()}, differs from the run's: sha256 was {old_hash}, "
                    f"now {new_hash}; the arm's masses and inertias would differ from the run's",
                    origin=self)
        if len(now) != len(was):
            raise ArmSourceError(
                f"the inertia estimate{of} (inertia_from={self.options.get('inertia_from')!r}) "
                f"read {len(now)} mesh files where the run read {len(was)} "
                f"({', '.join(was_p for was_p, _ in was)}); the arm's masses and inertias would "
                "differ from the run's", origin=self)

    def load(self, *, path: str | Path | None = None,
             package_dirs: Sequence[str | Path] | None = None, verify: bool = True,
             who: str = "", **overrides: Any) -> Any:
        """Load the arm again with the recorded options.

        Args:
            path: Another description file to load instead (the recorded
                options still apply; no hash check).
            package_dirs: Replace the recorded ``package_dirs``.
            verify: Check the recorded file first (:meth:`check`); ignored with ``path``.
            who: Whose arm it is, for error messages.
            **overrides: Other ``load_arm`` keywords to replace.

        Raises:
            ArmSourceError: The recorded file is missing or changed.
            URDFError, ArmNotFoundError, ConfigError: As :func:`mrms.load_arm`.
        """
        from mrms.robots.loader import load_arm

        options = dict(self.options)
        if package_dirs is not None:
            options["package_dirs"] = [str(p) for p in package_dirs]
        options.update(overrides)
        if path is not None:
            return load_arm(path, **options)
        if verify:
            self.check(who, meshes=package_dirs is None)
        target = self.path if self.kind == "file" else self.name
        arm = load_arm(target, **options)
        if verify:
            try:
                self._check_same_estimate(arm, f" of {who}" if who else "")
            except OSError as exc:  # pragma: no cover - read a moment ago by the loader
                raise ArmSourceError(f"cannot hash the meshes of the inertia estimate: {exc}",
                                     origin=self) from exc
        return arm


# ------------------------------------------------------------------ recording
def record_origin(load: F) -> F:
    """Decorate ``load_arm`` so that the arm it returns carries its :class:`ArmOrigin`."""
    signature = inspect.signature(load)

    @functools.wraps(load)
    def wrapper(name_or_path: Any, *args: Any, **kwargs: Any) -> Any:
        arm = load(name_or_path, *args, **kwargs)
        try:
            bound = signature.bind(name_or_path, *args, **kwargs)
        except TypeError:  # pragma: no cover - load() accepted the call
            return arm
        options = {k: v for k, v in bound.arguments.items()
                   if k != next(iter(signature.parameters)) and k not in _NOT_RECORDED}
        try:
            origin = make_origin(name_or_path, arm, options)
        except OSError as exc:  # the file was readable a moment ago
            log.warning("cannot record where arm %s came from: %s", arm.name, exc)
            return arm
        object.__setattr__(arm, "origin", origin)
        return arm

    return wrapper  # type: ignore[return-value]


def make_origin(name_or_path: Any, arm: Any, options: Mapping[str, Any]) -> ArmOrigin:
    """The :class:`ArmOrigin` of ``arm``, loaded by ``load_arm(name_or_path, **options)``."""
    from mrms.robots.registry import ARM_SPECS

    key = str(name_or_path)
    recorded = {k: _plain(k, v) for k, v in options.items() if not _is_default(v)}
    srdf = recorded.get("srdf")
    srdf_hash = file_sha256(srdf) if isinstance(srdf, str) and Path(srdf).is_file() else ""
    meshes = {str(p): file_sha256(p) for p in getattr(arm, "inertia_meshes", ())}
    source = str(getattr(arm, "source", ""))
    if key in ARM_SPECS:
        path = source if Path(source).is_file() else ""
        return ArmOrigin("builtin", key, path, file_sha256(path) if path else "", recorded,
                         srdf_hash, meshes)
    if source.startswith("generated:"):
        return ArmOrigin("generated", key, "", "", recorded, srdf_hash, meshes)
    resolved = Path(key).expanduser().resolve()
    return ArmOrigin("file", key, str(resolved), file_sha256(resolved), recorded, srdf_hash,
                     meshes)


def _is_default(value: Any) -> bool:
    if value is None:
        return True
    try:
        return len(value) == 0 and not isinstance(value, (int, float))
    except TypeError:
        return False


def _abs_dir(item: str | Path) -> str:
    """A package folder made absolute; in ``"NAME=DIR"`` (a package mapping) only DIR."""
    text = str(item)
    name, sep, folder = text.partition("=")
    if sep and not isinstance(item, Path) and "/" not in name and "\\" not in name and name:
        return f"{name}={Path(folder).expanduser().resolve()}"
    return str(Path(text).expanduser().resolve())


def _plain(key: str, value: Any) -> Any:
    """JSON/TOML-friendly copy; path options resolved to absolute strings."""
    import numpy as np

    if key in PATH_OPTIONS:
        if isinstance(value, (str, Path)) and key not in _LIST_OPTIONS:
            return str(Path(value).expanduser().resolve())
        values = [value] if isinstance(value, (str, Path)) else value
        return [_abs_dir(p) for p in values]
    if key in _LIST_OPTIONS and isinstance(value, str):
        return [value]
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Mapping):
        return {str(k): _plain("", v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain("", v) for v in value]
    return value
