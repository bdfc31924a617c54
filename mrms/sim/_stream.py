"""A recording streamed to disk in bounded chunks while the run goes (opt-in).

``Simulator(..., stream_to=DIR)`` (``mrms run --stream --out DIR``) records into
buffers of :func:`chunk_samples` samples (at most ``MRMS_MAX_STREAM_CHUNK`` bytes,
:mod:`mrms.limits`) and appends each full chunk to raw files in
``DIR/result.npz.partial/``. When the run ends (finished or diverged) the chunks
become ``DIR/result.npz``, an ordinary result file (uncompressed members, written
to a temporary name and renamed, then the partial folder is removed), and the
run's :class:`~mrms.results.Result` maps its arrays read-only from that file
(:func:`mrms.results._npz.map_members`): the recording is never in memory whole.

A run killed before its end leaves only ``result.npz.partial/``: never a file
that looks like a result; :meth:`Result.load` on that folder says what it is.
"""

from __future__ import annotations

import json
import os
import shutil
import uuid
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING, Any, BinaryIO

import numpy as np

from mrms.errors import ResultFileError
from mrms.results.result import PARTIAL, TIME_KEYS
from mrms.sim._recorder import Recorder

if TYPE_CHECKING:  # pragma: no cover
    from mrms.results.result import Result
    from mrms.team.team import Team

__all__ = ["PARTIAL", "STREAMED_KEYS", "StreamRecorder", "chunk_samples", "check_target"]

#: The recorded arrays (time first), as in :data:`mrms.results.result.ARRAY_KEYS`.
STREAMED_KEYS = TIME_KEYS
#: Arrays whose last samples must be finite (as :meth:`Recorder.result` trims).
_CHECKED = ("q", "dq", "tau", "e_p", "e_v", "leader_acc", "theta_f_norm", "theta_l_norm")
_BLOCK = 1 << 20


def chunk_samples(per_sample: int, n_rec: int) -> int:
    """Samples held in memory by a streamed run: as many as ``MRMS_MAX_STREAM_CHUNK`` bytes
    hold (at least one), at most the run's ``n_rec``."""
    from mrms import limits

    return max(1, min(n_rec, limits.get("stream_chunk") // max(per_sample, 1)))


def check_target(folder: str | os.PathLike[str]) -> Path:
    """The folder a run streams into: refused if it holds a result or a partial recording
    (nothing saved is replaced), created if missing."""
    folder = Path(folder)
    for name in ("result.npz", PARTIAL, "summary.json"):
        if (folder / name).exists():
            raise ResultFileError(f"{folder}: already holds {name}; stream a run into an empty "
                                  "folder (nothing saved is replaced)")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ResultFileError(f"{folder}: cannot create the folder to stream into "
                              f"({exc.strerror or exc})") from exc
    return folder


class StreamRecorder(Recorder):
    """:class:`Recorder` of ``chunk`` samples flushed to ``folder/result.npz.partial``.

    Loops use it as a :class:`Recorder`; before each sample :meth:`record` and
    :meth:`record_team` flush a full buffer, and :meth:`fit` shortens a compiled
    loop's step range to what the buffer still holds.
    """

    streamed = True

    def __init__(self, folder: Path, n_rec: int, n: int, m: int, nq: int, chunk: int) -> None:
        super().__init__(min(chunk, n_rec), n, m, nq)
        self.chunk = min(chunk, n_rec)
        self.folder = Path(folder)
        self.partial = self.folder / PARTIAL
        #: samples already on disk
        self.flushed = 0
        #: the buffer each partial file holds the chunks of (``network.*``: the network's)
        self._buffers: dict[str, np.ndarray] = {k: getattr(self, k) for k in STREAMED_KEYS}
        try:
            self.partial.mkdir()
            info = {"what": "the chunks of a streamed mrms run; not a result until the run "
                            "ends (then they become result.npz)",
                    "shapes": {k: list(v.shape[1:]) for k, v in self._buffers.items()},
                    "planned_samples": n_rec}
            (self.partial / "README.json").write_text(json.dumps(info, indent=1) + "\n")
            self._files: dict[str, BinaryIO] = {
                k: open(self.partial / f"{k}.f64", "wb")  # noqa: SIM115 - closed in result()
                for k in STREAMED_KEYS}
        except OSError as exc:
            raise self._error(exc) from exc

    def attach_network(self, recorder: Any) -> None:
        """Record the network layer's buffers too (:class:`~mrms.sim._netrecord.NetworkRecorder`
        of this recorder's chunk length): flushed with the chunks, finalized into the
        ``net_*`` members of ``result.npz``."""
        self.network = recorder
        try:
            for k in recorder.BUFFERS:
                self._buffers[f"network.{k}"] = getattr(recorder, k)
                self._files[f"network.{k}"] = open(  # noqa: SIM115 - closed in result()
                    self.partial / f"network.{k}.f64", "wb")
        except OSError as exc:
            raise self._error(exc) from exc

    def _error(self, exc: OSError) -> ResultFileError:
        return ResultFileError(f"{self.folder}: cannot write the streamed recording "
                               f"({exc.strerror or exc})")

    # ------------------------------------------------------------ recording
    def flush(self) -> None:
        """Append the buffered samples to the partial files; the buffer is empty again."""
        k = self.k
        if k:
            try:
                for key, fh in self._files.items():
                    fh.write(np.ascontiguousarray(self._buffers[key][:k]).data)
            except OSError as exc:
                raise self._error(exc) from exc
        self.flushed += k
        self.k = 0

    def record(self, *args: Any) -> None:  # type: ignore[override]
        if self.k == self.chunk:
            self.flush()
        super().record(*args)

    def record_team(self, *args: Any) -> None:  # type: ignore[override]
        if self.k == self.chunk:
            self.flush()
        super().record_team(*args)

    def fit(self, k: int, stop: int, every: int, n_steps: int) -> int:
        """The end (<= ``stop``, > ``k``) of a step range whose samples fit in the buffer,
        flushing it first when full."""
        if self.k == self.chunk:
            self.flush()
        free = self.chunk - self.k
        hi = min(stop, n_steps + 1)
        count = (hi - 1) // every - (k - 1) // every + (
            1 if hi == n_steps + 1 and n_steps % every else 0)
        if count <= free:
            return stop
        first = -(-k // every) * every
        return first + (free - 1) * every + 1

    # ---------------------------------------------------------------- end
    def result(self, team: Team, metadata: dict[str, Any],
               network: tuple[Any, dict[str, Any]] | None = None) -> Result:
        """Write ``result.npz`` from the chunks (finite samples only) and map it;
        ``network``: (runtime, connectivity report) of a run with a network layer, whose
        ``net_*`` arrays and ``metadata["network"]`` go into the file too."""
        from mrms.results._npz import map_members
        from mrms.results.network import NETWORK_KEYS
        from mrms.results.result import Result, _jsonable

        self.flush()
        for fh in self._files.values():
            fh.close()
        total = self._finite_samples(self.flushed)
        H = np.array(team.topology.H, dtype=float)
        b = team.topology.leader_gains.astype(float)
        if network is not None:
            from mrms.sim._netrecord import network_stats

            metadata["network"] = network_stats(network[0], self._last_time(total), network[1])
        metadata = dict(metadata)
        metadata["recording"] = {"streamed": True, "chunk_samples": self.chunk}
        save_id = uuid.uuid4().hex
        small = {"H": H, "b": b, "metadata_json": np.array(json.dumps(_jsonable(metadata))),
                 "save_id": np.array(save_id), "recording": np.array("streamed")}
        npz = self.folder / "result.npz"
        try:
            self._write(npz, total, small, None if network is None else network[0])
            shutil.rmtree(self.partial)
        except OSError as exc:
            raise self._error(exc) from exc
        arrays: dict[str, Any] = dict(map_members(npz, STREAMED_KEYS))
        net_arrays = dict(map_members(npz, NETWORK_KEYS)) if network is not None else {}
        result = Result(**arrays, H=H, b=b, metadata=metadata, network=net_arrays)
        result._file = (npz.resolve(), save_id)
        return result

    def _map(self, name: str, count: int) -> np.memmap:
        """The first ``count`` samples of the partial file ``name``, mapped read-only."""
        return np.memmap(self.partial / f"{name}.f64", dtype=np.float64, mode="r",
                         shape=(count, *self._buffers[name].shape[1:]))

    def _last_time(self, total: int) -> float:
        """The time of the last kept sample (0 with none), as the in-memory run reports it."""
        return float(self._map("t", total)[total - 1]) if total else 0.0

    def _finite_samples(self, total: int) -> int:
        """``total`` less the trailing samples holding a non-finite value (a diverged end)."""
        if not total:
            return 0
        maps = {k: self._map(k, self.flushed) for k in _CHECKED}
        while total > 0 and not all(np.all(np.isfinite(a[total - 1])) for a in maps.values()):
            total -= 1
        del maps
        return total

    def _write(self, npz: Path, total: int, small: dict[str, np.ndarray],
               net: Any = None) -> None:
        from mrms.results._atomic import atomic_write

        with atomic_write(npz, "wb") as fh, \
                zipfile.ZipFile(fh, "w", zipfile.ZIP_STORED, allowZip64=True) as zf:
            for key in ("t", "q", "dq", "tau", "e_p", "e_v"):
                self._member(zf, key, total)
            for key in ("H", "b"):
                with zf.open(f"{key}.npy", "w", force_zip64=True) as out:
                    np.lib.format.write_array(out, small[key], allow_pickle=False)
            for key in ("q_desired", "leader_acc", "leader_acc_est", "theta_f_norm",
                        "theta_l_norm"):
                self._member(zf, key, total)
            if net is not None:
                self._network_members(zf, total, net)
            for key in ("metadata_json", "save_id", "recording"):
                with zf.open(f"{key}.npy", "w", force_zip64=True) as out:
                    np.lib.format.write_array(out, small[key], allow_pickle=False)

    def _member(self, zf: zipfile.ZipFile, key: str, total: int) -> None:
        shape = (total, *self._buffers[key].shape[1:])
        left = 8 * int(np.prod(shape))
        with zf.open(f"{key}.npy", "w", force_zip64=True) as out, \
                open(self.partial / f"{key}.f64", "rb") as src:
            np.lib.format.write_array_header_1_0(
                out, {"descr": np.lib.format.dtype_to_descr(np.dtype(np.float64)),
                      "fortran_order": False, "shape": shape})
            while left:
                block = src.read(min(_BLOCK, left))
                if not block:  # pragma: no cover - the files hold `flushed` samples
                    raise OSError("a chunk file is shorter than its samples")
                out.write(block)
                left -= len(block)

    def _network_members(self, zf: zipfile.ZipFile, total: int, net: Any) -> None:
        """The ``net_*`` members (the in-memory run's order), built from the partial files
        a block of samples at a time (:func:`mrms.sim._netrecord.network_rows`)."""
        from mrms.sim._netrecord import SOURCES, network_rows

        m = self.network.m
        for key, src in SOURCES.items():
            name = "t" if src == "t" else f"network.{src}"
            row = network_rows(key, self._buffers[name][:0], net, m).shape[1:]  # no samples
            rows = max(1, _BLOCK // max(8 * int(np.prod(row, dtype=np.int64)), 1))
            with zf.open(f"{key}.npy", "w", force_zip64=True) as out:
                np.lib.format.write_array_header_1_0(
                    out, {"descr": np.lib.format.dtype_to_descr(np.dtype(np.float64)),
                          "fortran_order": False, "shape": (total, *row)})
                if total:
                    source = self._map(name, total)
                    for a in range(0, total, rows):
                        block = network_rows(key, source[a:a + rows], net, m)
                        out.write(np.ascontiguousarray(block, dtype=np.float64).data)
                    del source
