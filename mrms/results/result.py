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
Files: ``result.npz`` (the arrays plus ``metadata_json``, a JSON string;
never pickled, read with ``allow_pickle=False``) and ``summary.json``, both
written atomically.
"""

from __future__ import annotations

import io
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mrms.errors import ResultFileError
from mrms.results._atomic import atomic_write_bytes, atomic_write_text

__all__ = ["ARRAY_KEYS", "Result"]

FloatArray = NDArray[np.float64]

#: Arrays every result holds, in file order.
ARRAY_KEYS: tuple[str, ...] = (
    "t", "q", "dq", "tau", "e_p", "e_v", "H", "b", "q_desired", "leader_acc",
    "leader_acc_est", "theta_f_norm", "theta_l_norm",
)
_MAX_FILE_BYTES = 8 * 1024**3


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

    def __post_init__(self) -> None:
        T = self.t.shape[0]
        n = self.H.shape[0]
        if self.q.ndim != 3 or self.q.shape[:2] != (T, n + 1):
            raise ResultFileError(f"result array 'q' must have shape (T={T}, n+1={n + 1}, nq), "
                                  f"got {self.q.shape}")
        nv = self.dq.shape[2] if self.dq.ndim == 3 else -1
        expected = {
            "dq": (T, n + 1, nv), "tau": (T, n + 1, nv), "e_p": (T, n, nv), "e_v": (T, n, nv),
            "t": (T,), "H": (n, n), "b": (n,), "q_desired": (T, self.q.shape[2]),
            "leader_acc": (T, nv),
            "leader_acc_est": (T, nv), "theta_f_norm": (T, n), "theta_l_norm": (T,),
        }
        for key, shape in expected.items():
            arr = getattr(self, key)
            if arr.shape != shape:
                raise ResultFileError(f"result array {key!r} must have shape {shape}, "
                                      f"got {arr.shape}")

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
        return np.sqrt(np.sum(self.e_p**2, axis=(1, 2)) + np.sum(self.e_v**2, axis=(1, 2)))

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
        ep = np.sqrt(np.sum(self.e_p[mask] ** 2, axis=(1, 2)))
        tau_f = self.tau[mask, 1:, :]
        return {
            "sync_error_rms_window": float(np.sqrt(np.mean(ew**2))),
            "sync_error_max_window": float(np.max(ew)),
            "sync_error_l2_window": l2,
            "sync_error_final": float(norm[-1]),
            "position_error_rms_window": float(np.sqrt(np.mean(ep**2))),
            "control_effort_rms": float(np.sqrt(np.mean(np.sum(tau_f**2, axis=2)))),
        }

    def per_follower_rms(self, window: tuple[float, float] | None = None) -> FloatArray:
        """RMS over the window of each follower's ‖[e_i^p, e_i^v]‖, shape ``(n,)``."""
        mask = self.window_mask(window)
        e2 = np.sum(self.e_p[mask] ** 2, axis=2) + np.sum(self.e_v[mask] ** 2, axis=2)
        return np.sqrt(np.mean(e2, axis=0))

    def summary(self) -> dict[str, Any]:
        """The ``summary.json`` content: metadata essentials plus metrics."""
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
        out["wall_time_s"] = md.get("wall_time_s")
        out["diverged"] = self.diverged
        if self.diverged:
            out["divergence"] = md.get("divergence")
        out["controller_params"] = md.get("controller")
        return _jsonable(out)

    # -------------------------------------------------------------- files
    def save(self, directory: str | Path) -> Path:
        """Write ``result.npz`` and ``summary.json`` into ``directory`` atomically.

        Returns:
            The path of ``result.npz``.

        Raises:
            ResultFileError: The folder cannot be created or written (the previous
                files, if any, are left intact).
        """
        directory = Path(directory)
        arrays = {k: np.ascontiguousarray(getattr(self, k), dtype=np.float64) for k in ARRAY_KEYS}
        arrays["metadata_json"] = np.array(json.dumps(_jsonable(self.metadata)))
        buf = io.BytesIO()
        np.savez(buf, **arrays)
        summary = json.dumps(self.summary(), indent=2, allow_nan=True) + "\n"
        npz = directory / "result.npz"
        try:
            directory.mkdir(parents=True, exist_ok=True)
            atomic_write_bytes(npz, buf.getvalue())
            atomic_write_text(directory / "summary.json", summary)
        except OSError as exc:
            raise ResultFileError(
                f"cannot write the result into {directory}: {exc.strerror or exc} "
                "(choose a writable folder)"
            ) from exc
        return npz

    @classmethod
    def load(cls, path: str | Path) -> Result:
        """Read a result from ``result.npz`` (or a folder holding one).

        Raises:
            ResultFileError: Missing/corrupt file, object arrays or pickles,
                missing keys, wrong shapes or dtypes.
        """
        path = Path(path)
        if path.is_dir():
            path = path / "result.npz"
        if not path.is_file():
            raise ResultFileError(f"{path}: no such result file")
        if path.stat().st_size > _MAX_FILE_BYTES:
            raise ResultFileError(f"{path}: file larger than {_MAX_FILE_BYTES} bytes")
        try:
            with np.load(path, allow_pickle=False) as npz:
                missing = [k for k in ARRAY_KEYS + ("metadata_json",) if k not in npz.files]
                if missing:
                    raise ResultFileError(f"{path}: missing arrays {missing}")
                arrays = {}
                for k in ARRAY_KEYS:
                    a = npz[k]
                    if a.dtype != np.float64:
                        raise ResultFileError(f"{path}: array {k!r} must be float64, got {a.dtype}")
                    arrays[k] = a
                meta_arr = npz["metadata_json"]
                if meta_arr.dtype.kind != "U" or meta_arr.shape != ():
                    raise ResultFileError(f"{path}: 'metadata_json' must be a JSON string")
                metadata = json.loads(str(meta_arr))
        except ResultFileError:
            raise
        except ValueError as exc:
            if "pickle" in str(exc).lower() or "object" in str(exc).lower():
                raise ResultFileError(
                    f"{path}: holds object arrays or pickled data, which mrms never reads "
                    "(results are plain numeric arrays)"
                ) from exc
            raise ResultFileError(f"{path}: not a valid result file: {exc}") from exc
        except Exception as exc:  # zipfile.BadZipFile, OSError, EOFError, json errors
            raise ResultFileError(f"{path}: not a valid result file ({type(exc).__name__}: "
                                  f"{exc})") from exc
        if not isinstance(metadata, dict):
            raise ResultFileError(f"{path}: metadata must be a JSON object")
        try:
            return cls(**arrays, metadata=metadata)
        except ResultFileError as exc:
            raise ResultFileError(f"{path}: {exc}") from None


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
