"""Result files from strangers, interrupted writes, determinism across processes (issue 9)."""

from __future__ import annotations

import io
import os
import pickle
import signal
import subprocess
import sys
import textwrap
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
    # Saves _result(1) over _result(0) and SIGKILLs itself just before the k-th
    # os.replace of the save (k = 1: result.npz, k = 2: summary.json), or, for
    # --cli, just before the new run folder is put in place.
    import os, signal, sys
    sys.path.insert(0, {root!r})
    from mrms.results import _atomic, _outputs
    from tests.adversarial.test_files_and_faults import _result
    out, k, cli = sys.argv[1], int(sys.argv[2]), sys.argv[3] == "--cli"
    calls = []

    def replace(src, dst, _real=os.replace):
        calls.append(dst)
        if not cli and len(calls) == k:
            os.kill(os.getpid(), signal.SIGKILL)
        _real(src, dst)

    def install(tmp, target, _real=_outputs._install):
        os.kill(os.getpid(), signal.SIGKILL)

    _atomic.os.replace = replace
    _outputs._install = install
    if cli:
        with _outputs.write_output_dir(out, overwrite=True, markers=_outputs.RUN_MARKERS) as tmp:
            _result(1).save(tmp)
    else:
        _result(1).save(out)
""")


def _killed_save(tmp_path: Path, k: int, cli: bool = False) -> Path:
    root = str(Path(__file__).resolve().parents[2])
    script = tmp_path / "writer.py"
    script.write_text(_WRITER.format(root=root))
    out = tmp_path / "run"
    _result(0).save(out)
    proc = subprocess.run([sys.executable, str(script), str(out), str(k),
                           "--cli" if cli else "--lib"], capture_output=True, timeout=300)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    return out


def test_sigkill_before_the_first_rename_leaves_the_old_run(tmp_path: Path) -> None:
    out = _killed_save(tmp_path, 1)
    assert np.array_equal(Result.load(out).q, _result(0).q)
    leftovers = [p.name for p in out.iterdir() if p.name not in ("result.npz", "summary.json")]
    assert leftovers and all(name.endswith(".tmp") for name in leftovers)


def test_sigkill_between_the_two_renames_is_refused_by_every_reader(tmp_path: Path,
                                                                    capsys) -> None:
    """The new result.npz beside the old summary.json: not a run, and readers say so."""
    from mrms.cli.main import EXIT_ERROR, main

    out = _killed_save(tmp_path, 2)
    with pytest.raises(ResultFileError, match=r"not a complete run: result\.npz and "
                       r"summary\.json come from different saves \(summary\.json is of save "):
        Result.load(out)
    for argv in (["plot", str(out)], ["replay", str(out), "--html", str(tmp_path / "r.html")]):
        assert main(argv) == EXIT_ERROR
        assert "not a complete run" in capsys.readouterr().err
    assert not (out / "plots").exists() and not (tmp_path / "r.html").exists()


def test_sigkill_before_a_run_folder_is_installed_leaves_the_old_run(tmp_path: Path) -> None:
    out = _killed_save(tmp_path, 0, cli=True)
    assert np.array_equal(Result.load(out).q, _result(0).q)
    assert sorted(p.name for p in out.iterdir()) == ["result.npz", "summary.json"]
    hidden = [p.name for p in tmp_path.iterdir() if p.name.startswith(".run.")]
    assert len(hidden) == 1 and hidden[0].endswith(".tmp")  # the new run, complete, unused


def test_same_seed_gives_bit_identical_results_across_processes(tmp_path: Path) -> None:
    for k in (1, 2):
        proc = subprocess.run([sys.executable, "-m", "mrms.cli.main", "run", "paper-case1",
                               "--quiet", "--duration", "0.3", "--dt", "0.002", "--out",
                               str(tmp_path / f"r{k}")], capture_output=True, timeout=300)
        assert proc.returncode == 5, proc.stderr  # 0.3 s: saved, not synchronized
    a, b = Result.load(tmp_path / "r1"), Result.load(tmp_path / "r2")
    for key in ARRAY_KEYS:
        assert np.array_equal(getattr(a, key), getattr(b, key)), key
