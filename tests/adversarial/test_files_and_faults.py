"""Result files from strangers, interrupted writes, determinism across processes (issue 9)."""

from __future__ import annotations

import io
import os
import pickle
import signal
import subprocess
import sys
import textwrap
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from mrms.errors import ResultFileError
from mrms.results import ARRAY_KEYS, Result

T, N, M = 5, 2, 2


def _result(seed: int = 0) -> Result:
    rng = np.random.default_rng(seed)
    return Result(
        t=np.linspace(0, 1, T), q=rng.normal(size=(T, N + 1, M)), dq=rng.normal(size=(T, N + 1, M)),
        tau=rng.normal(size=(T, N + 1, M)), e_p=rng.normal(size=(T, N, M)),
        e_v=rng.normal(size=(T, N, M)), H=np.eye(N), b=np.ones(N), q_desired=np.zeros((T, M)),
        leader_acc=np.zeros((T, M)), leader_acc_est=np.zeros((T, M)),
        theta_f_norm=np.zeros((T, N)), theta_l_norm=np.zeros(T), metadata={"scenario": "x"},
    )


def _arrays(res: Result) -> dict[str, np.ndarray]:
    return {k: getattr(res, k) for k in ARRAY_KEYS}


def test_object_array_is_refused(tmp_path: Path) -> None:
    arrays = _arrays(_result())
    arrays["q"] = np.array([object()] * 3, dtype=object)
    np.savez(tmp_path / "result.npz", **arrays, metadata_json=np.array("{}"))
    with pytest.raises(ResultFileError, match="object arrays or pickled data"):
        Result.load(tmp_path)


def test_pickle_file_is_refused_and_never_unpickled(tmp_path: Path) -> None:
    class Boom:
        def __reduce__(self):  # pragma: no cover - must never run
            return (os.system, ("touch " + str(tmp_path / "PWNED"),))

    (tmp_path / "result.npz").write_bytes(pickle.dumps(Boom()))
    with pytest.raises(ResultFileError, match="result.npz"):
        Result.load(tmp_path)
    assert not (tmp_path / "PWNED").exists()


def test_npy_member_with_pickle_is_refused(tmp_path: Path) -> None:
    arrays = _arrays(_result())
    buf = io.BytesIO()
    np.save(buf, np.array([{"a": 1}], dtype=object), allow_pickle=True)
    with zipfile.ZipFile(tmp_path / "result.npz", "w") as zf:
        for k, v in arrays.items():
            b = io.BytesIO()
            np.save(b, v)
            zf.writestr(f"{k}.npy", b.getvalue())
        zf.writestr("metadata_json.npy", buf.getvalue())
    with pytest.raises(ResultFileError, match="object arrays or pickled data|metadata_json"):
        Result.load(tmp_path)


@pytest.mark.parametrize("cut", [0, 10, 200, -100])
def test_truncated_result_is_refused(tmp_path: Path, cut: int) -> None:
    _result().save(tmp_path / "ok")
    data = (tmp_path / "ok" / "result.npz").read_bytes()
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "result.npz").write_bytes(data[:cut] if cut >= 0 else data[:cut])
    with pytest.raises(ResultFileError, match="result.npz"):
        Result.load(bad)


def test_wrong_shape_and_dtype_are_refused(tmp_path: Path) -> None:
    arrays = _arrays(_result())
    arrays["e_p"] = np.zeros((T, N + 1, M))
    np.savez(tmp_path / "result.npz", **arrays, metadata_json=np.array("{}"))
    with pytest.raises(ResultFileError, match="'e_p' must have shape"):
        Result.load(tmp_path)
    arrays = _arrays(_result())
    arrays["t"] = arrays["t"].astype(np.int64)
    np.savez(tmp_path / "result.npz", **arrays, metadata_json=np.array("{}"))
    with pytest.raises(ResultFileError, match="'t' must be float64"):
        Result.load(tmp_path)


_WRITER = textwrap.dedent("""
    import sys, numpy as np
    sys.path.insert(0, {root!r})
    from tests.adversarial.test_files_and_faults import _result
    out = sys.argv[1]
    k = 0
    while True:
        _result(k % 7).save(out)
        k += 1
""")


def test_sigkill_during_writes_never_corrupts_the_final_file(tmp_path: Path) -> None:
    """Kill a process that rewrites a result in a loop; the file always loads."""
    root = str(Path(__file__).resolve().parents[2])
    script = tmp_path / "writer.py"
    script.write_text(_WRITER.format(root=root))
    out = tmp_path / "run"
    _result(0).save(out)
    valid = {k: _result(k) for k in range(7)}
    for delay in (0.3, 0.45, 0.6, 0.75, 0.9):
        proc = subprocess.Popen([sys.executable, str(script), str(out)])
        time.sleep(delay)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        res = Result.load(out)  # never raises: the final file is complete
        assert any(np.array_equal(res.q, v.q) for v in valid.values())
    leftovers = [p.name for p in out.iterdir() if p.name not in ("result.npz", "summary.json")]
    assert all(name.endswith(".tmp") for name in leftovers)


def test_same_seed_gives_bit_identical_results_across_processes(tmp_path: Path) -> None:
    for k in (1, 2):
        subprocess.run([sys.executable, "-m", "mrms.cli.main", "run", "paper-case1", "--quiet",
                        "--duration", "0.3", "--dt", "0.002", "--out", str(tmp_path / f"r{k}")],
                       check=True, capture_output=True, timeout=300)
    a, b = Result.load(tmp_path / "r1"), Result.load(tmp_path / "r2")
    for key in ARRAY_KEYS:
        assert np.array_equal(getattr(a, key), getattr(b, key)), key
