"""What made a run: software versions, git commit, and the arms' recorded sources.

Written into every result's metadata by the simulator
(:func:`run_provenance`, :func:`arm_sources`) and read back by replay
(:func:`load_run_arms`) and ``mrms config show DIR``.

Metadata keys (all optional for results written before they existed):

===================  =========================================================
``arm_sources``      one :class:`mrms.robots.origin.ArmOrigin` dict per arm,
                     leader first (``null`` for an arm built without
                     :func:`mrms.load_arm`)
``versions``         ``{"mrms", "pinocchio", "numpy", "python"}``
``git_commit``       commit of the mrms checkout the run came from, with
                     ``"-dirty"`` appended when it had uncommitted changes;
                     absent outside a checkout
===================  =========================================================
"""

from __future__ import annotations

import functools
import logging
import os
import platform
import subprocess
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from mrms.errors import ArmSourceError, DimensionError, MrmsError, ResultFileError

__all__ = ["arm_sources", "check_run_sources", "distinct_sources", "load_run_arms", "roles_text",
           "run_provenance"]

log = logging.getLogger(__name__)

_GIT_TIMEOUT_S = 10.0


@functools.lru_cache(maxsize=1)
def _versions() -> dict[str, str]:
    from importlib import metadata

    import numpy as np

    import mrms

    out = {"mrms": mrms.__version__, "numpy": np.__version__,
           "python": platform.python_version()}
    try:
        out["pinocchio"] = metadata.version("pin")
    except metadata.PackageNotFoundError:  # pragma: no cover - e.g. a conda build
        import pinocchio

        out["pinocchio"] = str(pinocchio.__version__)
    return out


@functools.lru_cache(maxsize=1)
def _git_commit() -> str | None:
    """HEAD of the git checkout holding the ``mrms`` package (None outside one)."""
    root = Path(__file__).resolve().parents[2]
    if not (root / ".git").exists():
        return None
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True,
                              text=True, timeout=_GIT_TIMEOUT_S, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain",
                                "--untracked-files=no", "--", "mrms"],
                               capture_output=True, text=True, timeout=_GIT_TIMEOUT_S,
                               check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return head + ("-dirty" if dirty else "") if head else None


def run_provenance() -> dict[str, Any]:
    """``{"versions": {...}, "git_commit": ...}`` for the result metadata."""
    out: dict[str, Any] = {"versions": dict(_versions())}
    commit = _git_commit()
    if commit:
        out["git_commit"] = commit
    return out


def arm_sources(arms: Sequence[Any]) -> list[dict[str, Any] | None]:
    """``arm.origin.to_dict()`` of each arm (``None`` where an arm has no origin)."""
    return [a.origin.to_dict() if getattr(a, "origin", None) is not None else None for a in arms]


def distinct_sources(metadata: dict[str, Any]) -> list[tuple[list[int], Any]]:
    """The run's distinct arm origins in order of first appearance, with the arm indices.

    Returns:
        ``[(arm indices, ArmOrigin), ...]``; empty for results without ``arm_sources``.

    Raises:
        ResultFileError: Malformed ``arm_sources``.
    """
    from mrms.robots.origin import ArmOrigin

    raw = metadata.get("arm_sources")
    if raw is None:
        return []
    if not isinstance(raw, list):
        raise ResultFileError(f"metadata 'arm_sources' must be a list, got {type(raw).__name__}")
    groups: list[tuple[list[int], Any]] = []
    for k, item in enumerate(raw):
        if item is None:
            continue
        try:
            origin = ArmOrigin.from_dict(item)
        except ResultFileError as exc:
            raise ResultFileError(f"metadata 'arm_sources'[{k}]: {exc}") from None
        for idx, known in groups:
            if known == origin:
                idx.append(k)
                break
        else:
            groups.append(([k], origin))
    return groups


def check_run_sources(metadata: dict[str, Any], *, hint: str = "") -> None:
    """Raise if a description the run loaded (its SRDF, its estimate's meshes) moved or changed.

    What re-running a saved run needs: the same files as the run read.

    Args:
        metadata: The run's metadata (``arm_sources``).
        hint: Appended to the message (what to do instead).

    Raises:
        ArmSourceError: A recorded file is missing, unreadable or changed
            (:meth:`mrms.robots.origin.ArmOrigin.check`).
        ResultFileError: Malformed ``arm_sources``.
    """
    for idx, origin in distinct_sources(metadata):
        try:
            origin.check(f"the {roles_text(idx)}")
        except ArmSourceError as exc:
            raise ArmSourceError(f"{exc}{hint}", origin=origin) from None


def _role(k: int) -> str:
    return "leader" if k == 0 else f"follower {k}"


def load_run_arms(
    result: Any,
    arms: Sequence[Any] | None = None,
    *,
    arm_files: Sequence[str | os.PathLike[str]] | None = None,
    package_dirs: Sequence[str | os.PathLike[str]] | None = None,
) -> list[Any]:
    """The arms of a run, leader first, as they were loaded for it.

    Sources, in order: ``arms`` (``Arm`` objects or names, one per arm);
    ``arm_files`` (one file for every arm, or one per distinct recorded
    description in order of first appearance) with the recorded options;
    the recorded ``arm_sources`` (checked against their SHA-256); the
    ``arms`` names of results written before sources were recorded.

    Args:
        result: A :class:`mrms.Result`.
        arms: Explicit arms, leader first.
        arm_files: Description files replacing the recorded ones.
        package_dirs: Folders replacing the recorded ``package_dirs``.

    Raises:
        ArmSourceError: A recorded description is gone or changed (the
            message names its path and hashes and how to override).
        ResultFileError: No usable arm information, or an arm that cannot be loaded.
        DimensionError: Wrong number of arms or files, or an arm whose ``nq``
            differs from the recorded configurations.
    """
    from mrms.robots.loader import load_arm

    n_arms = int(result.q.shape[1])
    md = result.metadata
    names = md.get("arms")
    if arms is not None:
        if arm_files:
            raise ResultFileError("pass either arms=[...] or arm_files=[...], not both")
        loaded = _explicit(list(arms), n_arms, load_arm, package_dirs)
        return _check_nq(loaded, result)
    groups = distinct_sources(md)
    covered = sorted(k for idx, _ in groups for k in idx)
    if groups and covered != list(range(n_arms)):
        missing = sorted(set(range(n_arms)) - set(covered))
        if len(covered) > n_arms or any(k >= n_arms for k in covered):
            raise DimensionError(f"the result holds {n_arms} arms but its 'arm_sources' list has "
                                 f"{len(md['arm_sources'])} entries")
        if arm_files is None and not (isinstance(names, list) and len(names) == n_arms):
            raise ResultFileError(f"the result records no source for arms {missing} and no "
                                  "names; pass arms=[...]")
    if arm_files:
        files = [Path(f) for f in arm_files]
        if groups and len(files) not in (1, len(groups)):
            listing = "; ".join(f"{o.describe()} for the {roles_text(idx)}" for idx, o in groups)
            raise DimensionError(f"{len(files)} arm files given, but the run used "
                                 f"{len(groups)} descriptions: {listing}; give one file for "
                                 f"all arms or one per description, in that order")
        out: list[Any] = [None] * n_arms
        cache: dict[tuple[int, int], Any] = {}
        if not groups:  # an old result: the file replaces every arm
            if len(files) != 1:
                raise DimensionError("this result records no arm sources: give one arm file")
            arm = _load_file(load_arm, files[0], {}, package_dirs, "every arm")
            return _check_nq([arm] * n_arms, result)
        for g, (idx, origin) in enumerate(groups):
            f = files[g if len(files) > 1 else 0]
            key = (g if len(files) > 1 else 0, g)
            if key not in cache:
                try:
                    cache[key] = origin.load(path=f, package_dirs=package_dirs)
                except MrmsError as exc:
                    raise ResultFileError(f"cannot load {f} for the {roles_text(idx)} with the "
                                          f"run's options {origin.options}: {exc}") from exc
            for k in idx:
                out[k] = cache[key]
        for k in range(n_arms):
            if out[k] is None:
                out[k] = out[0]
        return _check_nq(out, result)
    if groups:
        out = [None] * n_arms
        for idx, origin in groups:
            try:
                arm = origin.load(package_dirs=package_dirs, who=f"the {roles_text(idx)}")
            except ArmSourceError as exc:
                raise ArmSourceError(
                    f"{exc}; to use a file at another place or another version of it, pass "
                    "--arm PATH [--package-dir DIR] (Python: arm_files=[PATH], "
                    "package_dirs=[DIR])", origin=origin) from None
            except MrmsError as exc:
                raise ResultFileError(
                    f"cannot load the {roles_text(idx)} from {origin.describe()} with the run's "
                    f"options {origin.options}: {exc}; pass --arm PATH [--package-dir DIR]"
                ) from exc
            for k in idx:
                out[k] = arm
        if any(a is None for a in out):  # arms without a recorded source: by name
            by_name = _explicit(list(names), n_arms, load_arm, package_dirs)
            out = [a if a is not None else b for a, b in zip(out, by_name, strict=True)]
        return _check_nq(out, result)
    if not names:
        raise ResultFileError("the result's metadata has no 'arms' list (leader first) and no "
                              "'arm_sources'; pass arms=[leader, follower1, ...] (CLI: --arm PATH)")
    return _check_nq(_explicit(list(names), n_arms, load_arm, package_dirs, old=True), result)


def roles_text(idx: Sequence[int]) -> str:
    """``"leader and followers 1-4, 6"`` for arm indices ``[0, 1, 2, 3, 4, 6]``."""
    if len(idx) == 1:
        return _role(idx[0])
    followers = sorted(k for k in idx if k > 0)
    runs: list[str] = []
    start = prev = None
    for k in [*followers, None]:
        if start is not None and (k is None or prev is None or k != prev + 1):
            runs.append(str(start) if start == prev else f"{start}-{prev}")
            start = None
        if k is not None:
            start = k if start is None else start
            prev = k
    parts = ["leader"] if 0 in idx else []
    if runs:
        parts.append(f"follower{'s' if len(followers) > 1 else ''} {', '.join(runs)}")
    return " and ".join(parts)


def _load_file(load_arm: Any, path: Path, options: dict[str, Any],
               package_dirs: Sequence[str | os.PathLike[str]] | None, who: str) -> Any:
    kwargs = dict(options)
    if package_dirs is not None:
        kwargs["package_dirs"] = list(package_dirs)
    try:
        return load_arm(path, **kwargs)
    except MrmsError as exc:
        raise ResultFileError(f"cannot load {path} for {who}: {exc}") from exc


def _explicit(items: list[Any], n_arms: int, load_arm: Any,
              package_dirs: Sequence[str | os.PathLike[str]] | None,
              old: bool = False) -> list[Any]:
    if len(items) != n_arms:
        noun = "arm names" if all(isinstance(x, (str, Path)) for x in items) else "arms"
        raise DimensionError(f"the result holds {n_arms} arms (leader + {n_arms - 1} followers) "
                             f"but {len(items)} {noun} were given: {items}")
    cache: dict[str, Any] = {}
    out = []
    for k, item in enumerate(items):
        if not isinstance(item, (str, Path)):
            out.append(item)
            continue
        key = str(item)
        if key not in cache:
            kwargs = {"package_dirs": list(package_dirs)} if package_dirs else {}
            try:
                cache[key] = load_arm(key, **kwargs)
            except MrmsError as exc:
                hint = ("this result was written before mrms recorded where arms come from (no "
                        "'arm_sources' in its metadata), so only built-in arm names can be "
                        "loaded; pass --arm PATH [--package-dir DIR] (in Python: pass arms=[...] "
                        "or arm_files=[PATH])" if old else "pass arms=[...]")
                raise ResultFileError(f"cannot load the {_role(k)}'s arm {key!r} named in the "
                                      f"result ({exc}); {hint}") from exc
        out.append(cache[key])
    return out


def _check_nq(arms: list[Any], result: Any) -> list[Any]:
    nq = int(result.q.shape[2])
    for k, arm in enumerate(arms):
        if arm.nq != nq:
            raise DimensionError(f"the {_role(k)}'s arm {arm.name} has nq={arm.nq} but the "
                                 f"result's configurations have nq={nq}")
    return arms
