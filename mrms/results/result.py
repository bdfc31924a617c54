"""The :class:`Result` of a run: arrays with documented shapes, metrics, files.

Arrays (``T`` recorded samples, ``n`` followers, leader at arm index 0):

=================  ====================  ==========================================
key                shape                 meaning
=================  ====================  ==========================================
``t``              (T,)                  time [s]
``q``              (T, n+1, nq)          configurations (leader first)
``dq``             (T, n+1, nv)          velocities [rad/s]
``tau``            (T, n+1, nv)          applied joint torques [N·m]
``e_p``            (T, n, nv)            position synchronization errors (11)
``e_v``            (T, n, nv)            velocity synchronization errors (11)
``H``              (n, n)                L̄ + B̄ (per joint; the block form is H ⊗ I)
``b``              (n,)                  leader gains (diagonal of B̄)
``q_desired``      (T, nq)               the leader's desired configuration
``leader_acc``     (T, nv)               the leader's true acceleration
``leader_acc_est`` (T, nv)               the controller's estimate (NaN if none)
``theta_f_norm``   (T, n)                ‖θ̂_i‖_F of each follower's compensator
``theta_l_norm``   (T,)                  ‖θ̂_l‖_F of the leader estimator
=================  ====================  ==========================================

``‖𝔼(t)‖`` is the Euclidean norm of all followers' ``[e_p, e_v]`` at time t.
Files: ``result.npz`` (the arrays plus ``metadata_json``, a JSON string, and
``save_id``; never pickled, read with ``allow_pickle=False``) and
``summary.json``, each written atomically, ``summary.json`` last.

A run with a network layer also holds :attr:`Result.network`: the arrays of
:data:`mrms.results.network.NETWORK_KEYS` (``net_*``: what every edge delivered,
when, and the errors the law computed from it), saved beside the others; ``e_p``
and ``e_v`` are then the true errors of the states.

The two files are one unit: ``summary.json`` records the ``save_id``, size
and SHA-256 of the ``result.npz`` it was written with (key ``result_npz``),
and :meth:`Result.load` refuses a folder whose two files come from different
saves (e.g. a save killed between its two renames, or one file copied over).
``summary.json`` is strict JSON: a value that is not finite is written as
``null`` and ``null_reasons`` says why (key path -> reason).
"""

from __future__ import annotations

import errno
import hashlib
import json
import math
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mrms.errors import ResultFileError
from mrms.results._atomic import atomic_write, atomic_write_text
from mrms.results._blocks import rowwise
from mrms.results._checks import (
    check_declared,
    check_metadata,
    check_shapes,
    check_times,
    network_members,
    parse_json,
)
from mrms.results._npz import member_headers

__all__ = ["ARRAY_KEYS", "TIME_KEYS", "Result"]

FloatArray = NDArray[np.float64]

#: Arrays every result holds, in file order.
ARRAY_KEYS: tuple[str, ...] = (
    "t", "q", "dq", "tau", "e_p", "e_v", "H", "b", "q_desired", "leader_acc",
    "leader_acc_est", "theta_f_norm", "theta_l_norm",
)
#: The arrays with a time axis (what a streamed run writes chunk by chunk).
TIME_KEYS: tuple[str, ...] = tuple(k for k in ARRAY_KEYS if k not in ("H", "b"))
#: The folder a streamed run writes its chunks into until it ends (mrms.sim._stream).
PARTIAL = "result.npz.partial"
_MAX_FILE_BYTES = 8 * 1024**3
_MAX_SUMMARY_BYTES = 64 * 1024**2
#: Why the window metrics are null when the window holds no sample.
EMPTY_WINDOW_REASON = "no recorded sample in the metrics window (the second half of the run)"


@dataclass
class Result:
    """Recorded trajectories of a team run plus its metadata. See the module docstring."""

    t: FloatArray
    q: FloatArray
    dq: FloatArray
    tau: FloatArray
    e_p: FloatArray
    e_v: FloatArray
    H: FloatArray
    b: FloatArray
    q_desired: FloatArray
    leader_acc: FloatArray
    leader_acc_est: FloatArray
    theta_f_norm: FloatArray
    theta_l_norm: FloatArray
    metadata: dict[str, Any] = field(default_factory=dict)
    #: the network layer's arrays (``net_*`` keys, time first); empty without a network
    network: dict[str, FloatArray] = field(default_factory=dict)
    #: ``(result.npz, save_id)`` of a streamed run's own file, which :meth:`save` into its
    #: folder does not write again (None: the arrays are the result's own)
    _file: tuple[Path, str] | None = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        T, n, _nq, nv = check_shapes({k: tuple(getattr(self, k).shape) for k in ARRAY_KEYS})
        if self.network:
            from mrms.results.network import network_shapes

            for key, shape in network_shapes(T, n, nv, self.network).items():
                arr = self.network.get(key)
                if arr is None or arr.shape != shape:
                    raise ResultFileError(
                        f"result array {key!r} must have shape {shape}, got "
                        f"{'nothing' if arr is None else arr.shape}")

    # ------------------------------------------------------------ shapes
    @property
    def n_followers(self) -> int:
        """Number of followers n."""
        return int(self.H.shape[0])

    @property
    def dof(self) -> int:
        """Joints per arm (nv)."""
        return int(self.dq.shape[2])

    @property
    def diverged(self) -> bool:
        """True for a partial result saved when the run diverged."""
        return bool(self.metadata.get("diverged", False))

    # ----------------------------------------------------------- metrics
    def sync_error_norm(self) -> FloatArray:
        """‖𝔼(t)‖ = sqrt(Σ_i ‖e_i^p‖² + ‖e_i^v‖²), shape ``(T,)``."""
        return rowwise(lambda ep, ev: np.sqrt(np.sum(ep**2, axis=(1, 2))
                                              + np.sum(ev**2, axis=(1, 2))), self.e_p, self.e_v)

    def _follower_sq(self) -> FloatArray:
        """``‖e_i^p‖² + ‖e_i^v‖²`` per sample and follower, ``(T, n)``."""
        return rowwise(lambda ep, ev: np.sum(ep**2, axis=2) + np.sum(ev**2, axis=2),
                       self.e_p, self.e_v)

    def _position_sq(self) -> FloatArray:
        """``‖e_i^p‖²`` per sample and follower, ``(T, n)``."""
        return rowwise(lambda ep: np.sum(ep**2, axis=2), self.e_p)

    def _torque_sq(self) -> FloatArray:
        """``‖τ_i‖²`` of the followers per sample, ``(T, n)``."""
        return rowwise(lambda tau: np.sum(tau[:, 1:, :] ** 2, axis=2), self.tau)

    def window_mask(self, window: tuple[float, float] | None = None) -> NDArray[np.bool_]:
        """Samples inside ``window`` = (t0, t1) [s]; default: the second half of the run."""
        if window is None:
            t_end = float(self.t[-1]) if self.t.size else 0.0
            window = (0.5 * t_end, t_end)
        t0, t1 = window
        return (self.t >= t0 - 1e-12) & (self.t <= t1 + 1e-12)

    def metrics(self, window: tuple[float, float] | None = None) -> dict[str, float]:
        """Windowed RMS, max and L2 of ‖𝔼(t)‖, and the control effort.

        Args:
            window: (t0, t1) [s]; default the second half of the run (the
                paper's Table 1 window 10–20 s for a 20 s run).

        Returns:
            ``sync_error_rms_window``, ``sync_error_max_window``,
            ``sync_error_l2_window`` (sqrt of the time integral of ‖𝔼‖²),
            ``sync_error_final``, ``position_error_rms_window`` (‖E_p‖ only),
            ``control_effort_rms`` (RMS of ‖τ_i‖ over followers and window) [N·m].
        """
        mask = self.window_mask(window)
        norm = self.sync_error_norm()
        if not mask.any():
            nan = float("nan")
            return {k: nan for k in ("sync_error_rms_window", "sync_error_max_window",
                                     "sync_error_l2_window", "sync_error_final",
                                     "position_error_rms_window", "control_effort_rms")}
        tw, ew = self.t[mask], norm[mask]
        l2 = math.sqrt(float(np.trapezoid(ew**2, tw))) if tw.size > 1 else 0.0
        ep = np.sqrt(rowwise(lambda e: np.sum(e**2, axis=(1, 2)), self.e_p)[mask])
        tau_sq = self._torque_sq()[mask]
        return {
            "sync_error_rms_window": float(np.sqrt(np.mean(ew**2))),
            "sync_error_max_window": float(np.max(ew)),
            "sync_error_l2_window": l2,
            "sync_error_final": float(norm[-1]),
            "position_error_rms_window": float(np.sqrt(np.mean(ep**2))),
            "control_effort_rms": float(np.sqrt(np.mean(tau_sq))),
        }

    def per_follower_rms(self, window: tuple[float, float] | None = None) -> FloatArray:
        """RMS over the window of each follower's ‖[e_i^p, e_i^v]‖, shape ``(n,)``."""
        mask = self.window_mask(window)
        if not mask.any():
            return np.full(self.n_followers, np.nan)
        return np.sqrt(np.mean(self._follower_sq()[mask], axis=0))

    def performance(self, band: float | None = None) -> dict[str, Any]:
        """Settling time in an ε band, RMS after it, peak / RMS torque and control energy,
        team-wide and per follower (:func:`mrms.results.performance.performance`)."""
        from mrms.results.performance import performance

        return performance(self, band)

    def per_follower_metrics(self, window: tuple[float, float] | None = None
                             ) -> dict[str, FloatArray]:
        """Each follower's metrics over the window (default the second half), shape ``(n,)`` each.

        Returns:
            ``sync_error_rms_window``, ``sync_error_max_window``, ``sync_error_final``
            (of ‖[e_i^p, e_i^v]‖), ``position_error_rms_window`` (‖e_i^p‖) and
            ``control_effort_rms`` (RMS of ‖τ_i‖) [N·m]; NaN for an empty window.
        """
        mask = self.window_mask(window)
        n = self.n_followers
        if not mask.any():
            nan = np.full(n, np.nan)
            return {k: nan.copy() for k in ("sync_error_rms_window", "sync_error_max_window",
                                            "sync_error_final", "position_error_rms_window",
                                            "control_effort_rms")}
        e = np.sqrt(self._follower_sq())  # (T, n)
        ep = np.sqrt(self._position_sq()[mask])
        tau = self._torque_sq()[mask]
        return {
            "sync_error_rms_window": np.sqrt(np.mean(e[mask] ** 2, axis=0)),
            "sync_error_max_window": np.max(e[mask], axis=0),
            "sync_error_final": e[-1].copy(),
            "position_error_rms_window": np.sqrt(np.mean(ep**2, axis=0)),
            "control_effort_rms": np.sqrt(np.mean(tau, axis=0)),
        }

    def leader_estimate_error(self, window: tuple[float, float] | None = None, *,
                              unbiased: bool = False) -> list[float | None]:
        """Relative error of the leader-acceleration estimate per joint over ``window``.

        ``RMS(â_l,j − q̈_l,j) / RMS(q̈_l,j)`` (default window: the second half). With
        ``unbiased``, the window's mean of ``â_l,j − q̈_l,j`` is removed first: a constant
        the estimator shares with every follower's compensator (only ``â_l − ĥ_i``
        acts, ``docs/tuning.md``), so that what remains measures whether the estimator
        represents the leader's acceleration. None for a law without an estimate
        (``leader_acc_est`` NaN) or a joint whose true acceleration is ~0 there (RMS
        below 1e-9 rad/s²), where a ratio means nothing.
        """
        mask = self.window_mask(window)
        est, true = self.leader_acc_est[mask], self.leader_acc[mask]
        out: list[float | None] = []
        for j in range(self.dof):
            e, a = est[:, j], true[:, j]
            if not e.size or not np.all(np.isfinite(e)):
                out.append(None)
                continue
            d = e - a
            if unbiased:
                d = d - np.mean(d)
            scale = float(np.sqrt(np.mean(a**2)))
            out.append(float(np.sqrt(np.mean(d**2))) / scale if scale > 1e-9 else None)
        return out

    def limit_report(self) -> dict[str, Any] | None:
        """Peak ratios and time at the followers' limits
        (:func:`mrms.results.limits.limit_report`)."""
        from mrms.results.limits import limit_report

        return limit_report(self)

    def verdict(self) -> Any:
        """Synchronized or not, and why (:func:`mrms.results.verdict.verdict`)."""
        from mrms.results.verdict import verdict

        return verdict(self)

    @property
    def synchronized(self) -> bool:
        """The verdict (:func:`mrms.results.verdict.verdict`)."""
        return bool(self.verdict().synchronized)

    def summary(self) -> dict[str, Any]:
        """The ``summary.json`` content: metadata essentials, metrics, limits and the verdict.

        Strict JSON values: a metric that is not finite is ``None`` (``null``)
        and ``null_reasons`` maps its key path (e.g. ``sync_error_rms_window``
        or ``per_follower_rms_window[2]``) to the reason; numpy's own warnings about
        such values (a result whose times are not finite) are not printed.
        """
        with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
            return self._summary()

    def _summary(self) -> dict[str, Any]:
        md = self.metadata
        out: dict[str, Any] = {
            "scenario": md.get("scenario", ""),
            "controller": md.get("controller", {}).get("name", "")
            if isinstance(md.get("controller"), dict) else md.get("controller", ""),
            "n_followers": self.n_followers,
            "dof": self.dof,
            "duration_s": float(self.t[-1]) if self.t.size else 0.0,
            "dt_s": md.get("dt_s"),
            "integrator": md.get("integrator"),
            "arms": md.get("arms"),
            "learning_rate_reading": md.get("controller", {}).get("rate_reading")
            if isinstance(md.get("controller"), dict) else None,
        }
        out.update(self.metrics())
        out["per_follower_rms_window"] = self.per_follower_rms().tolist()
        out["performance"] = self.performance()
        out["wall_time_s"] = md.get("wall_time_s")
        out["diverged"] = self.diverged
        v = self.verdict()
        out["synchronized"] = v.synchronized
        out["verdict"] = v.to_dict()
        out["leader_acc_rel_error_window"] = self.leader_estimate_error()
        out["leader_acc_rel_error_window_unbiased"] = self.leader_estimate_error(unbiased=True)
        out["limits"] = self.limit_report()
        if self.diverged:
            out["divergence"] = md.get("divergence")
        out["controller_params"] = md.get("controller")
        if isinstance(md.get("network"), dict):
            from mrms.results.network import network_summary

            out["network"] = network_summary(md["network"])
        reasons: dict[str, str] = {}
        if not self.window_mask().any():
            reasons.update({k: EMPTY_WINDOW_REASON for k in self.metrics()})
            reasons.update({f"per_follower_rms_window[{i}]": EMPTY_WINDOW_REASON
                            for i in range(self.n_followers)})
        strict = _strict(_jsonable(out), "", reasons)
        strict["null_reasons"] = reasons
        return strict

    # -------------------------------------------------------------- files
    def save(self, directory: str | Path) -> Path:
        """Write ``result.npz`` and ``summary.json`` into ``directory`` atomically.

        Each file is replaced atomically, ``summary.json`` last; other files in
        ``directory`` are left alone. A process killed between the two
        renames leaves a pair that :meth:`load` refuses (never a silent mix).
        To write a whole run folder as one unit, and under the CLI's
        ``--overwrite`` policy, save into the temporary folder of
        ``mrms.results._outputs.write_output_dir``.

        Returns:
            The path of ``result.npz``.

        Raises:
            ResultFileError: The folder cannot be created or written (the previous
                files, if any, are left intact).
        """
        directory = Path(directory)
        source = self._file
        if source is not None and source[0].is_file() and \
                source[0] == (directory / "result.npz").resolve():
            return self._save_summary(source[0], source[1])
        arrays: dict[str, Any] = {k: np.ascontiguousarray(getattr(self, k), dtype=np.float64)
                                  for k in ARRAY_KEYS}
        for k, a in self.network.items():
            arrays[k] = np.ascontiguousarray(a, dtype=np.float64)
        arrays["metadata_json"] = np.array(json.dumps(_jsonable(self.metadata)))
        save_id = uuid.uuid4().hex
        arrays["save_id"] = np.array(save_id)
        summary = self.summary()
        npz = directory / "result.npz"
        try:
            directory.mkdir(parents=True, exist_ok=True)
            # first: summary.json names this very file. Streamed to the file (numpy
            # writes each array in chunks), never a second copy of the arrays in memory.
            with atomic_write(npz, "w+b") as fh:
                np.savez(fh, **arrays)
                size = fh.tell()
                fh.seek(0)
                digest = hashlib.sha256()
                for block in iter(lambda: fh.read(1 << 20), b""):
                    digest.update(block)
            summary["result_npz"] = {"save_id": save_id, "bytes": size,
                                     "sha256": digest.hexdigest()}
            text = json.dumps(summary, indent=2, allow_nan=False) + "\n"
            atomic_write_text(directory / "summary.json", text)
        except OSError as exc:
            hint = ("free some space or choose another disk"
                    if exc.errno in (errno.ENOSPC, errno.EDQUOT) else "choose a writable folder")
            raise ResultFileError(
                f"cannot write the result into {directory}: {exc.strerror or exc} ({hint})"
            ) from exc
        return npz

    def _save_summary(self, npz: Path, save_id: str) -> Path:
        """``summary.json`` beside the streamed run's own ``result.npz`` (not rewritten)."""
        summary = self.summary()
        try:
            digest = hashlib.sha256()
            with open(npz, "rb") as fh:
                for block in iter(lambda: fh.read(1 << 20), b""):
                    digest.update(block)
            summary["result_npz"] = {"save_id": save_id, "bytes": npz.stat().st_size,
                                     "sha256": digest.hexdigest()}
            text = json.dumps(summary, indent=2, allow_nan=False) + "\n"
            atomic_write_text(npz.parent / "summary.json", text)
        except OSError as exc:
            raise ResultFileError(f"cannot write the summary into {npz.parent}: "
                                  f"{exc.strerror or exc}") from exc
        return npz

    @classmethod
    def load(cls, path: str | Path, *, mmap: bool | None = None) -> Result:
        """Read a result from ``result.npz`` (or a folder holding one).

        A ``summary.json`` beside a ``result.npz`` must come from the same
        save (see the module docstring); a lone ``result.npz`` is complete
        on its own.

        The ``.npy`` headers are checked before any array is decompressed:
        kinds, shapes against each other, and the memory the arrays declare
        against the memory available (``MRMS_MAX_MEMORY``, :mod:`mrms.limits`).
        Then ``t`` must be finite, within ±1e12 s and strictly increasing, and
        the metadata keys mrms reads back must have their types.

        Args:
            path: ``result.npz`` or its folder.
            mmap: Map the arrays with a time axis read-only from the file instead of
                reading them (None, default: for a streamed run's file, whose arrays are
                stored uncompressed and may not fit in memory; it is then not counted
                against the memory available).

        Raises:
            ResultFileError: Missing/corrupt file or not an ``.npz`` (saying what
                it is), object arrays or pickles, missing keys, wrong shapes or
                dtypes, more memory than there is, bad times or metadata; a
                ``summary.json`` that belongs to another save than the ``result.npz``.
        """
        path = Path(path)
        if path.is_dir():
            if path.name == PARTIAL:
                path = path.parent / "result.npz"
            elif not (path / "result.npz").exists() and (path / PARTIAL).is_dir():
                raise ResultFileError(_partial_message(path))
            else:
                path = path / "result.npz"
        if not path.is_file():
            if (path.parent / PARTIAL).is_dir():
                raise ResultFileError(_partial_message(path.parent))
            raise ResultFileError(f"{path}: no such result file")
        if path.stat().st_size > _MAX_FILE_BYTES:
            raise ResultFileError(f"{path}: file larger than {_MAX_FILE_BYTES} bytes")
        if path.suffix.lower() == ".csv":
            raise ResultFileError(f"{path}: is a table, not a result file (result.npz); a sweep's "
                                  "table is plotted with `mrms plot FILE.csv`")
        try:
            fh = open(path, "rb")  # noqa: SIM115 - one open for the checks and the read
        except OSError as exc:
            raise ResultFileError(f"{path}: cannot read ({exc.strerror or exc})") from exc
        with fh:
            members = member_headers(fh, path)
            network_keys = network_members(members, path)
            if mmap is None:
                mmap = "recording" in members
            mapped = (*TIME_KEYS, *network_keys) if mmap else ()
            _T, n, nq, nv = check_declared(members, ARRAY_KEYS, path, extra=network_keys,
                                           mapped=mapped)
            try:
                fh.seek(0)
                with np.load(fh, allow_pickle=False) as npz:
                    arrays = {k: npz[k] for k in ARRAY_KEYS if k not in mapped}
                    network = {k: npz[k] for k in network_keys if k not in mapped}
                    meta_text = str(npz["metadata_json"])
                    save_id = str(npz["save_id"]) if "save_id" in npz.files else None
            except ValueError as exc:
                if "pickle" in str(exc).lower() or "object" in str(exc).lower():
                    raise ResultFileError(
                        f"{path}: holds object arrays or pickled data, which mrms never reads "
                        "(results are plain numeric arrays)"
                    ) from exc
                raise ResultFileError(f"{path}: not a valid result file: {exc}") from exc
            except Exception as exc:  # zipfile.BadZipFile, OSError, EOFError, zlib errors
                raise ResultFileError(f"{path}: not a valid result file ({type(exc).__name__}: "
                                      f"{exc})") from exc
        if mapped:
            from mrms.results._npz import map_members

            arrays.update(map_members(path, TIME_KEYS))
            network.update(map_members(path, network_keys))
        metadata = parse_json(meta_text, path, "metadata_json")
        if not isinstance(metadata, dict):
            raise ResultFileError(f"{path}: metadata must be a JSON object")
        try:
            check_times(arrays["t"])
            check_metadata(metadata, n=n, nq=nq, nv=nv)
        except ResultFileError as exc:
            raise ResultFileError(f"{path}: {exc}") from None
        if path.name == "result.npz" and (path.parent / "summary.json").exists():
            _check_unit(path, path.parent / "summary.json", save_id)
        try:
            return cls(**arrays, metadata=metadata, network=network)
        except ResultFileError as exc:
            raise ResultFileError(f"{path}: {exc}") from None


def _partial_message(folder: Path) -> str:
    """What a folder holding only a streamed run's chunks is."""
    chunks = folder / PARTIAL / "t.f64"
    try:
        samples = chunks.stat().st_size // 8
    except OSError:
        samples = 0
    return (f"{folder}: holds the partial recording of a streamed run that did not finish "
            f"({PARTIAL}/, {samples} samples written), not a result: the run was interrupted "
            "before it ended; run it again (nothing in the folder is a result file)")


def _check_unit(npz: Path, summary_path: Path, save_id: str | None) -> None:
    """Refuse a ``summary.json`` and ``result.npz`` written by different saves."""
    folder = npz.parent

    def mixed(why: str) -> ResultFileError:
        return ResultFileError(
            f"{folder}: not a complete run: result.npz and summary.json come from different "
            f"saves ({why}); a save was interrupted or one file was replaced. Run or save it "
            "again (mrms run ... --out DIR --overwrite)")

    try:
        if summary_path.stat().st_size > _MAX_SUMMARY_BYTES:
            raise ResultFileError(f"{summary_path}: larger than {_MAX_SUMMARY_BYTES} bytes; "
                                  "not a summary written by mrms")
        summary = json.loads(summary_path.read_text(encoding="utf-8"))
    except RecursionError:
        raise ResultFileError(f"{summary_path}: JSON nested too deep to read; the run is "
                              "incomplete: run or save it again") from None
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise ResultFileError(f"{summary_path}: unreadable ({type(exc).__name__}: {exc}); "
                              "the run is incomplete: run or save it again") from exc
    manifest = summary.get("result_npz") if isinstance(summary, dict) else None
    if manifest is None:
        if save_id is not None:
            raise mixed("summary.json names no result.npz, result.npz has save id "
                        f"{save_id[:12]}")
        return  # both written before saves were tied together (mrms < 0.2)
    if not isinstance(manifest, dict):
        raise ResultFileError(f"{summary_path}: 'result_npz' must be an object")
    if manifest.get("save_id") != save_id:
        raise mixed(f"summary.json is of save {str(manifest.get('save_id'))[:12]}, result.npz "
                    f"of {'none' if save_id is None else save_id[:12]}")
    size = npz.stat().st_size
    if manifest.get("bytes") != size:
        raise mixed(f"summary.json expects {manifest.get('bytes')} bytes, result.npz has {size}")
    digest = hashlib.sha256()
    with open(npz, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    if manifest.get("sha256") != digest.hexdigest():
        raise mixed("the SHA-256 of result.npz is not the one summary.json recorded")


def _strict(obj: Any, path: str, reasons: dict[str, str]) -> Any:
    """``obj`` with non-finite floats as None; ``reasons[path]`` says why (kept if set)."""
    if isinstance(obj, float) and not math.isfinite(obj):
        what = "NaN" if math.isnan(obj) else ("+inf" if obj > 0 else "-inf")
        reasons.setdefault(path, f"the value was {what}")
        return None
    if isinstance(obj, dict):
        return {k: _strict(v, f"{path}.{k}" if path else str(k), reasons) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_strict(v, f"{path}[{i}]", reasons) for i, v in enumerate(obj)]
    return obj


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (np.floating,)):
        return float(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    if isinstance(obj, Path):
        return str(obj)
    return obj
