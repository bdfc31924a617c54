"""Result: files (round trip, refusals, atomic writes), the file layout, metrics."""

from __future__ import annotations

import io
import json
import math
import os
import pickle
import zipfile
from pathlib import Path

import numpy as np
import pytest

from mrms.control.neuro import NeuroSyncController
from mrms.errors import ResultFileError
from mrms.plant import InertialScaling
from mrms.results import ARRAY_KEYS, Result, _atomic
from mrms.robots import load_arm
from mrms.sim import InitialConditions, SimConfig, simulate
from mrms.team import Team, Topology
from mrms.trajectories import Sinusoid
from tests._tolerances import METRIC_RTOL, RECOMPUTE_ATOL


@pytest.fixture(scope="module")
def result() -> Result:
    team = Team.build(load_arm("paper-2link"), Topology.preset("paper5"),
                      uncertainty=[InertialScaling(0.8)])
    return simulate(team, NeuroSyncController(), Sinusoid.paper(),
                    sim=SimConfig(duration=0.4, dt=1e-3, record_every=5, progress=False),
                    initial=InitialConditions(offset=0.2, velocity=0.1),
                    metadata={"scenario": "unit-test"})


@pytest.fixture()
def saved(tmp_path: Path, result: Result) -> Path:
    return result.save(tmp_path / "run")


def _arrays(path: Path) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def _write_npz(path: Path, arrays: dict[str, object]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, **arrays)  # type: ignore[arg-type]


# ------------------------------------------------------------ file layout
def test_sync_errors_recomputed_from_the_file_alone(saved: Path):
    """e_p = (H ⊗ I) Q_F − (B̄ ⊗ I)(1 ⊗ q_l), e_v likewise, with numpy only."""
    z = _arrays(saved)
    H = z["H"]
    n = H.shape[0]
    T, n1, nq = z["q"].shape
    m = z["dq"].shape[2]
    assert n1 == n + 1 and nq == m == 2
    # L̄ has zero row sums, so B̄ = diag(H 1): the file's b follows from H alone
    np.testing.assert_allclose(z["b"], H.sum(axis=1), atol=1e-15)
    HI = np.kron(H, np.eye(m))
    BI = np.kron(np.diag(z["b"]), np.eye(m))
    ones = np.kron(np.ones(n), np.eye(m)).T  # (nm, m): 1 ⊗ I
    for k in range(T):
        for key, x in (("e_p", z["q"][k]), ("e_v", z["dq"][k])):
            expected = HI @ x[1:].ravel() - BI @ ones @ x[0]
            np.testing.assert_allclose(z[key][k].ravel(), expected, rtol=0, atol=RECOMPUTE_ATOL)
    assert np.abs(z["e_p"]).max() > 0.05  # not trivially zero


def test_file_keys_shapes_and_metadata(saved: Path, result: Result):
    z = _arrays(saved)
    T, n, m = result.t.size, result.n_followers, result.dof
    expected = {"t": (T,), "q": (T, n + 1, 2), "dq": (T, n + 1, m), "tau": (T, n + 1, m),
                "e_p": (T, n, m), "e_v": (T, n, m), "H": (n, n), "b": (n,)}
    for key, shape in expected.items():
        assert z[key].shape == shape and z[key].dtype == np.float64, key
    assert z["metadata_json"].dtype.kind == "U"
    md = json.loads(str(z["metadata_json"]))
    assert md["scenario"] == "unit-test" and md["controller"]["name"] == "neuro"
    summary = json.loads((saved.parent / "summary.json").read_text())
    assert summary["scenario"] == "unit-test" and summary["n_followers"] == n


def test_round_trip(saved: Path, result: Result):
    for path in (saved, saved.parent):  # the file or its folder
        back = Result.load(path)
        for key in ARRAY_KEYS:
            assert np.array_equal(getattr(back, key), getattr(result, key), equal_nan=True), key
        assert back.metadata == json.loads(json.dumps(result.metadata))
        assert back.metrics() == result.metrics()


# --------------------------------------------------------------- refusals
def test_load_refuses_object_arrays(tmp_path: Path, saved: Path):
    arrays = _arrays(saved)
    arrays["t"] = np.array([{"evil": 1}, None], dtype=object)
    bad = tmp_path / "bad" / "result.npz"
    _write_npz(bad, arrays)
    with pytest.raises(ResultFileError, match=r"holds object arrays or pickled data, which mrms "
                       r"never reads"):
        Result.load(bad)


def test_load_refuses_a_pickle(tmp_path: Path):
    bad = tmp_path / "result.npz"
    bad.write_bytes(pickle.dumps({"t": [0.0]}))
    with pytest.raises(ResultFileError, match=r"result\.npz: holds object arrays or pickled data"):
        Result.load(bad)


@pytest.mark.parametrize("keep", [0.5, 0.9, 0.999])
def test_load_refuses_a_truncated_file(tmp_path: Path, saved: Path, keep: float):
    data = saved.read_bytes()
    bad = tmp_path / "result.npz"
    bad.write_bytes(data[: int(len(data) * keep)])
    with pytest.raises(ResultFileError, match=r"result\.npz: not a valid result file"):
        Result.load(bad)


def test_load_refuses_a_missing_key(tmp_path: Path, saved: Path):
    arrays = _arrays(saved)
    del arrays["e_v"]
    bad = tmp_path / "result.npz"
    _write_npz(bad, arrays)
    with pytest.raises(ResultFileError, match=r"missing arrays \['e_v'\]"):
        Result.load(bad)


@pytest.mark.parametrize("dtype", [np.float32, np.int64, np.complex128])
def test_load_refuses_a_wrong_dtype(tmp_path: Path, saved: Path, dtype):
    arrays = _arrays(saved)
    arrays["tau"] = arrays["tau"].astype(dtype)
    bad = tmp_path / "result.npz"
    _write_npz(bad, arrays)
    with pytest.raises(ResultFileError, match=rf"array 'tau' must be float64, got "
                       rf"{np.dtype(dtype).name}"):
        Result.load(bad)


def test_load_refuses_a_wrong_shape(tmp_path: Path, saved: Path):
    arrays = _arrays(saved)
    arrays["e_p"] = arrays["e_p"][:, :2]
    bad = tmp_path / "result.npz"
    _write_npz(bad, arrays)
    with pytest.raises(ResultFileError, match=r"result\.npz: result array 'e_p' must have "
                       r"shape \(\d+, 4, 2\), got \(\d+, 2, 2\)"):
        Result.load(bad)


@pytest.mark.parametrize(("meta", "match"), [
    (np.array("{not json"), r"not a valid result file"),
    (np.array("[1, 2]"), r"metadata must be a JSON object"),
    (np.array([1.0, 2.0]), r"'metadata_json' must be a JSON string"),
])
def test_load_refuses_bad_metadata(tmp_path: Path, saved: Path, meta, match):
    arrays = _arrays(saved)
    arrays["metadata_json"] = meta
    bad = tmp_path / "result.npz"
    _write_npz(bad, arrays)
    with pytest.raises(ResultFileError, match=match):
        Result.load(bad)


def test_load_refuses_a_missing_file(tmp_path: Path):
    with pytest.raises(ResultFileError, match=r"nothing\.npz: no such result file"):
        Result.load(tmp_path / "nothing.npz")
    with pytest.raises(ResultFileError, match=r"result\.npz: no such result file"):
        Result.load(tmp_path)  # a folder without result.npz


def test_load_refuses_a_zip_that_is_not_npz(tmp_path: Path):
    bad = tmp_path / "result.npz"
    with zipfile.ZipFile(bad, "w") as zf:
        zf.writestr("t.npy", b"definitely not an npy header")
    with pytest.raises(ResultFileError, match=r"result\.npz"):
        Result.load(bad)


# ---------------------------------------------------------- atomic writes
class _HalfWriter(io.RawIOBase):
    """Writes half of what it is given to the real file, then fails."""

    def __init__(self, real):
        self.real = real

    def write(self, data):
        self.real.write(bytes(data)[: len(data) // 2])
        self.real.flush()
        raise OSError("disk full (simulated)")

    def fileno(self):
        return self.real.fileno()

    def flush(self):
        self.real.flush()

    def close(self):
        self.real.close()

    def __exit__(self, *exc):
        self.real.close()
        return False


def test_save_is_atomic(tmp_path: Path, result: Result, monkeypatch):
    out = tmp_path / "run"
    result.save(out)
    before_npz = (out / "result.npz").read_bytes()
    before_summary = (out / "summary.json").read_bytes()
    real_fdopen = os.fdopen
    monkeypatch.setattr(_atomic.os, "fdopen", lambda fd, mode: _HalfWriter(real_fdopen(fd, mode)))
    changed = Result(**{k: getattr(result, k) * 2 for k in ARRAY_KEYS},
                     metadata=dict(result.metadata))
    with pytest.raises(ResultFileError, match=r"cannot write the result into .*run: disk full"):
        changed.save(out)
    monkeypatch.undo()
    assert (out / "result.npz").read_bytes() == before_npz
    assert (out / "summary.json").read_bytes() == before_summary
    assert sorted(p.name for p in out.iterdir()) == ["result.npz", "summary.json"]  # no .tmp
    assert np.array_equal(Result.load(out).q, result.q)


def test_save_into_a_file_path_is_a_result_file_error(tmp_path: Path, result: Result):
    target = tmp_path / "taken"
    target.write_text("not a folder")
    with pytest.raises(ResultFileError, match=r"cannot write the result into .*taken: File "
                       r"exists"):
        result.save(target)
    assert target.read_text() == "not a folder"


def test_save_replaces_completely(tmp_path: Path, result: Result):
    out = tmp_path / "run"
    result.save(out)
    short = Result(**{k: getattr(result, k)[:3] if getattr(result, k).shape[:1] == result.t.shape
                      else getattr(result, k) for k in ARRAY_KEYS}, metadata={})
    short.save(out)
    assert Result.load(out).t.size == 3


# ---------------------------------------------------------------- metrics
def _direct_norm(r: Result) -> list[float]:
    out = []
    for k in range(r.t.size):
        s = 0.0
        for i in range(r.n_followers):
            for j in range(r.dof):
                s += r.e_p[k, i, j] ** 2 + r.e_v[k, i, j] ** 2
        out.append(math.sqrt(s))
    return out


@pytest.mark.parametrize("window", [None, (0.1, 0.3), (0.0, 0.4)])
def test_metrics_against_a_direct_computation(result: Result, window):
    norm = _direct_norm(result)
    t = list(result.t)
    t0, t1 = window if window is not None else (t[-1] / 2, t[-1])
    idx = [k for k, tk in enumerate(t) if t0 - 1e-12 <= tk <= t1 + 1e-12]
    assert len(idx) >= 10
    rms = math.sqrt(sum(norm[k] ** 2 for k in idx) / len(idx))
    mx = max(norm[k] for k in idx)
    l2 = math.sqrt(sum(0.5 * (norm[a] ** 2 + norm[b] ** 2) * (t[b] - t[a])
                       for a, b in zip(idx[:-1], idx[1:], strict=True)))
    effort = math.sqrt(sum(float(np.dot(result.tau[k, i], result.tau[k, i]))
                           for k in idx for i in range(1, result.n_followers + 1))
                       / (len(idx) * result.n_followers))
    ep = math.sqrt(sum(float(np.sum(result.e_p[k] ** 2)) for k in idx) / len(idx))
    got = result.metrics(window)
    assert got["sync_error_rms_window"] == pytest.approx(rms, rel=METRIC_RTOL)
    assert got["sync_error_max_window"] == pytest.approx(mx, rel=METRIC_RTOL)
    assert got["sync_error_l2_window"] == pytest.approx(l2, rel=METRIC_RTOL)
    assert got["sync_error_final"] == pytest.approx(norm[-1], rel=METRIC_RTOL)
    assert got["control_effort_rms"] == pytest.approx(effort, rel=METRIC_RTOL)
    assert got["position_error_rms_window"] == pytest.approx(ep, rel=METRIC_RTOL)
    per = result.per_follower_rms(window)
    for i in range(result.n_followers):
        e2 = [float(np.sum(result.e_p[k, i] ** 2 + result.e_v[k, i] ** 2)) for k in idx]
        assert per[i] == pytest.approx(math.sqrt(sum(e2) / len(e2)), rel=METRIC_RTOL)
    # consistency: the per-follower RMS combine into the total
    assert math.sqrt(float(np.sum(per**2))) == pytest.approx(rms, rel=1e-12)


def test_metrics_on_an_empty_window_are_nan(result: Result):
    m = result.metrics((5.0, 6.0))
    assert all(math.isnan(v) for v in m.values())


def test_summary_fields(result: Result):
    s = result.summary()
    for key in ("scenario", "controller", "n_followers", "dof", "duration_s", "dt_s",
                "sync_error_rms_window", "sync_error_max_window", "wall_time_s", "diverged",
                "learning_rate_reading"):
        assert key in s, key
    assert s["controller"] == "neuro" and s["diverged"] is False
    assert s["duration_s"] == pytest.approx(0.4) and s["dt_s"] == 1e-3
    assert s["learning_rate_reading"] == result.metadata["controller"]["rate_reading"]
    json.dumps(s, allow_nan=False)  # plain JSON


def test_constructor_checks_shapes(result: Result):
    arrays = {k: getattr(result, k) for k in ARRAY_KEYS}
    arrays["q"] = arrays["q"][:, :3]
    with pytest.raises(ResultFileError, match=r"result array 'q' must have shape \(T=\d+, "
                       r"n\+1=5, nq\)"):
        Result(**arrays)


def test_saved_files_get_the_usual_permissions(tmp_path: Path, result: Result):
    import os
    import stat

    umask = os.umask(0)
    os.umask(umask)
    result.save(tmp_path / "perm")
    for name in ("result.npz", "summary.json"):
        mode = stat.S_IMODE((tmp_path / "perm" / name).stat().st_mode)
        assert mode == 0o666 & ~umask, oct(mode)
