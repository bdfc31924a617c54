"""Result files that try to exhaust memory or break readers (issue 16, items 3, 7, 8).

Declared sizes are read from the ``.npy`` headers before anything is
decompressed and checked against the memory there is; times must be finite
and increasing; metadata must have the types readers rely on; a replay's
frame count is bounded before any frame is made. Through the CLI every case
is exit status 2 and one line on stderr, with the process's address space
capped (``RLIMIT_AS``) so that reading what a file declares would fail.
"""

from __future__ import annotations

import io
import json
import pickle
import re
import zipfile
from pathlib import Path

import numpy as np
import pytest

from mrms.errors import ResultFileError
from mrms.results import ARRAY_KEYS, Result
from tests.adversarial._cli import GiB, one_line_exit_2, run_mrms

CAP = int(1.5 * GiB)  # `mrms plot` of a small run needs about 0.8 GiB of address space
T, N, M = 50, 2, 2


def _result(t: np.ndarray | None = None, metadata: dict | None = None) -> Result:
    rng = np.random.default_rng(0)
    t = np.linspace(0.0, 1.0, T) if t is None else t
    k = t.size
    return Result(
        t=t, q=rng.normal(size=(k, N + 1, M)), dq=rng.normal(size=(k, N + 1, M)),
        tau=rng.normal(size=(k, N + 1, M)), e_p=rng.normal(size=(k, N, M)),
        e_v=rng.normal(size=(k, N, M)), H=np.eye(N), b=np.ones(N), q_desired=np.zeros((k, M)),
        leader_acc=np.zeros((k, M)), leader_acc_est=np.zeros((k, M)),
        theta_f_norm=np.zeros((k, N)), theta_l_norm=np.zeros(k),
        metadata={"scenario": "x", "arms": ["chain-2-planar"] * (N + 1),
                  **(metadata or {})},
    )


def _cli(*args: str, cap: int | None = CAP, env: dict | None = None):
    return run_mrms(*args, cap=cap, env=env)


def _npy(array_or_header: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, array_or_header)
    return buf.getvalue()


def _write_npz(path: Path, arrays: dict, *, compress: bool = True) -> Path:
    """An .npz whose members are arrays, or shapes whose zero data are streamed (deflated)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    mode = zipfile.ZIP_DEFLATED if compress else zipfile.ZIP_STORED
    with zipfile.ZipFile(path, "w", compression=mode, compresslevel=9 if compress else None) as zf:
        for key, value in arrays.items():
            if isinstance(value, tuple):
                header = io.BytesIO()
                np.lib.format.write_array_header_1_0(
                    header, {"descr": "<f8", "fortran_order": False, "shape": value})
                with zf.open(f"{key}.npy", "w", force_zip64=True) as fh:
                    fh.write(header.getvalue())
                    left, zeros = int(np.prod(value)) * 8, bytes(1 << 22)
                    while left:
                        fh.write(zeros[:min(left, len(zeros))])
                        left -= min(left, len(zeros))
            else:
                zf.writestr(f"{key}.npy", _npy(value))
    return path


def _bomb_arrays(steps: int) -> dict:
    """Every array of a result with ``steps`` samples (2 followers, 2 joints), as shapes."""
    small = _result()
    shapes = {"t": (steps,), "q": (steps, N + 1, M), "dq": (steps, N + 1, M),
              "tau": (steps, N + 1, M), "e_p": (steps, N, M), "e_v": (steps, N, M),
              "q_desired": (steps, M), "leader_acc": (steps, M), "leader_acc_est": (steps, M),
              "theta_f_norm": (steps, N), "theta_l_norm": (steps,)}
    out = {k: shapes.get(k, getattr(small, k)) for k in ARRAY_KEYS}
    out["metadata_json"] = np.array(json.dumps(small.metadata))
    return out


BOMB_STEPS = 8_000_000  # 288 bytes per sample: 2.15 GiB declared (above CAP), ~2 MB on disk


@pytest.fixture(scope="module")
def bomb(tmp_path_factory) -> Path:
    path = _write_npz(tmp_path_factory.mktemp("bomb") / "run" / "result.npz",
                      _bomb_arrays(BOMB_STEPS))
    assert path.stat().st_size < 8 * 1024**2
    return path


def test_a_deflate_bomb_is_refused_from_its_headers(bomb: Path, monkeypatch) -> None:
    monkeypatch.setenv("MRMS_MAX_MEMORY", "512MiB")
    with pytest.raises(ResultFileError, match=r"result\.npz: reading this result needs about "
                       r"2\.15 GiB of memory, more than the 512 MiB there is \(the budget "
                       r"MRMS_MAX_MEMORY\); its arrays declare 8000000 samples of 3 arms"):
        Result.load(bomb.parent)


@pytest.mark.parametrize("command", ["plot", "replay", "config-show"])
def test_cli_refuses_the_bomb_in_a_capped_address_space(bomb: Path, tmp_path: Path,
                                                       command: str) -> None:
    argv = {"plot": ["plot", str(bomb.parent), "--out", str(tmp_path / "plots")],
            "replay": ["replay", str(bomb.parent), "--html", str(tmp_path / "r.html")],
            "config-show": ["config", "show", str(bomb.parent)]}[command]
    line = one_line_exit_2(_cli(*argv))
    assert "reading this result needs about 2.15 GiB of memory" in line


def test_the_cap_is_what_the_header_check_protects(bomb: Path, tmp_path: Path) -> None:
    """Positive control: with the budget raised, the same file cannot be read under the cap."""
    proc = _cli("plot", str(bomb.parent), "--out", str(tmp_path / "p"),
                env={"MRMS_MAX_MEMORY": "100GiB"})
    assert proc.returncode != 0 and "reading this result needs" not in proc.stderr


def test_a_member_whose_zip_entry_lies_about_its_size(tmp_path: Path) -> None:
    """q's header declares 100x the samples its zip entry holds: refused, nothing read."""
    res = _result()
    members = {f"{k}.npy": _npy(getattr(res, k)) for k in ARRAY_KEYS}
    members["metadata_json.npy"] = _npy(np.array(json.dumps(res.metadata)))
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(header, {"descr": "<f8", "fortran_order": False,
                                                  "shape": (T * 100, N + 1, M)})
    members["q.npy"] = header.getvalue() + res.q.tobytes()
    path = tmp_path / "run" / "result.npz"
    path.parent.mkdir()
    with zipfile.ZipFile(path, "w") as zf:
        for name, blob in members.items():
            zf.writestr(name, blob)
    with pytest.raises(ResultFileError, match=r"array 'q' declares shape \(5000, 3, 2\) "
                       r"\(240000 bytes of float64\) but its zip entry holds 2400 bytes; the "
                       r"file is truncated"):
        Result.load(path)


BAD_TIMES = {
    "t-huge": (np.linspace(0, 1, T) * 1e300, r"'t' must hold times within ±1e\+12 s, got "
               r"t\[1\] = 2\.04\d*e\+298"),
    "t-nan": (np.where(np.arange(T) == 3, np.nan, np.linspace(0, 1, T)),
              r"'t' must hold finite times, got t\[3\] = nan"),
    "t-inf": (np.where(np.arange(T) == 7, np.inf, np.linspace(0, 1, T)),
              r"'t' must hold finite times, got t\[7\] = inf"),
    "t-decreasing": (np.linspace(1, 0, T), r"'t' must be strictly increasing, got t\[0\] = 1\.0 "
                     r"then t\[1\] = 0\.97"),
    "t-repeated": (np.repeat(np.linspace(0, 1, T // 2), 2), r"'t' must be strictly increasing"),
}


@pytest.mark.parametrize("case", sorted(BAD_TIMES))
def test_bad_times_are_refused_by_every_reader(tmp_path: Path, case: str) -> None:
    t, pattern = BAD_TIMES[case]
    run = tmp_path / "run"
    _result(t).save(run)
    with pytest.raises(ResultFileError, match=pattern):
        Result.load(run)
    for argv in (["plot", str(run), "--out", str(tmp_path / "plots")],
                 ["replay", str(run), "--html", str(tmp_path / "r.html")]):
        assert re.search(pattern, one_line_exit_2(_cli(*argv)))
    assert not (tmp_path / "r.html").exists()
    assert not (tmp_path / "plots").exists()


def test_a_small_file_spanning_ten_million_seconds_is_not_replayed_blindly(
        tmp_path: Path) -> None:
    """35 kB whose t spans 1e7 s: 3e8 frames at 30 fps; refused before any frame is made."""
    run = tmp_path / "run"
    _result(np.linspace(0, 1e7, T)).save(run)
    line = one_line_exit_2(_cli("replay", str(run), "--html", str(tmp_path / "r.html")))
    assert ("replay: the replay would have 300000001 animation frames (simulated duration "
            "1e+07 s x fps 30 / speed 1), more than the limit of 20000 (MRMS_MAX_REPLAY_FRAMES)"
            ) in line
    assert line.endswith("or play it faster (--speed) or with fewer frames per second (--fps)")


def _save_raw(run: Path, metadata: dict) -> None:
    """A result.npz holding ``metadata`` as written by a stranger (no summary.json: mrms's
    own save would compute a summary from it)."""
    res = _result(metadata=metadata)
    arrays = {k: getattr(res, k) for k in ARRAY_KEYS}
    arrays["metadata_json"] = np.array(json.dumps(res.metadata))
    _write_npz(run / "result.npz", arrays)


BAD_METADATA = [
    ("arms", [1, {"x": 2}, 3], r"metadata 'arms' must be a list of 3 arm names"),
    ("arms", "chain-2-planar", r"metadata 'arms' must be a list of 3 arm names"),
    ("arms", ["a"], r"metadata 'arms' must be a list of 3 arm names"),
    ("n_followers", 7, r"metadata 'n_followers' must be 2 \(from the arrays' shapes\)"),
    ("dof", "2", r"metadata 'dof' must be 2"),
    ("dt_s", -1, r"metadata 'dt_s' must be a finite number > 0"),
    ("dt_s", "fast", r"metadata 'dt_s' must be a number"),
    ("record_every", 0.5, r"metadata 'record_every' must be an integer >= 1"),
    ("scenario", ["x"], r"metadata 'scenario' must be a string"),
    ("controller", 3, r"metadata 'controller' must be an object or a string"),
    ("diverged", "yes", r"metadata 'diverged' must be true or false"),
    ("divergence", [1], r"metadata 'divergence' must be an object or null"),
    ("arm_sources", {"a": 1}, r"metadata 'arm_sources' must be a list or null"),
    ("arm_sources", [1, 2, 3], r"metadata 'arm_sources' must be a list of objects"),
    ("joint_names", [1, 2], r"metadata 'joint_names' must be a list of joint names"),
    ("versions", "1.0", r"metadata 'versions' must be an object or null"),
    ("experiment", [], r"metadata 'experiment' must be an object or null"),
    ("sim", 5, r"metadata 'sim' must be an object or null"),
]


@pytest.mark.parametrize(("key", "value", "pattern"), BAD_METADATA,
                         ids=[f"{k}={v!r}"[:40] for k, v, _ in BAD_METADATA])
def test_metadata_of_the_wrong_type_is_refused(tmp_path: Path, key, value, pattern) -> None:
    run = tmp_path / "run"
    _save_raw(run, {key: value})
    with pytest.raises(ResultFileError, match=r"result\.npz: " + pattern):
        Result.load(run)


@pytest.mark.parametrize(("key", "value"), [("arms", [1, {"x": 2}, 3]), ("dt_s", "fast"),
                                            ("arm_sources", [1, 2, 3])])
def test_cli_on_bad_metadata_is_one_line(tmp_path: Path, key, value) -> None:
    run = tmp_path / "run"
    _save_raw(run, {key: value})
    for argv in (["plot", str(run), "--out", str(tmp_path / "plots")],
                 ["replay", str(run), "--html", str(tmp_path / "r.html")],
                 ["config", "show", str(run)], ["run", str(run), "--quiet"]):
        assert "must be" in one_line_exit_2(_cli(*argv, cap=None))


def test_deeply_nested_metadata_json_is_refused(tmp_path: Path) -> None:
    arrays = {k: getattr(_result(), k) for k in ARRAY_KEYS}
    arrays["metadata_json"] = np.array('{"x": ' + "[" * 100_000 + "]" * 100_000 + "}")
    path = _write_npz(tmp_path / "run" / "result.npz", arrays)
    with pytest.raises(ResultFileError, match=r"result\.npz: not a valid result file: "
                       r"'metadata_json' is JSON nested too deep"):
        Result.load(path)


@pytest.mark.parametrize(("content", "what"), [
    (lambda: Path("/etc/passwd").read_bytes(), "it is a text file"),
    (lambda: b"", "it is an empty file"),
    (lambda: _npy(np.zeros(3)), "it is a single NumPy .npy array"),
    (lambda: bytes(range(256)), "it is binary data of another kind"),
])
def test_files_that_are_not_npz_are_named_for_what_they_are(tmp_path: Path, content,
                                                            what: str) -> None:
    run = tmp_path / "run"
    run.mkdir()
    (run / "result.npz").write_bytes(content())
    with pytest.raises(ResultFileError, match=rf"not a result file: {what}, not a NumPy \.npz"):
        Result.load(run)
    line = one_line_exit_2(_cli("plot", str(run), "--out", str(tmp_path / "p"), cap=None))
    assert "pickled" not in line and what in line


def test_a_pickle_is_named_a_pickle_and_never_unpickled(tmp_path: Path) -> None:
    run = tmp_path / "run"
    run.mkdir()
    marker = tmp_path / "unpickled"
    (run / "result.npz").write_bytes(pickle.dumps(_Touch(str(marker)), protocol=4))
    with pytest.raises(ResultFileError, match=r"result\.npz: holds object arrays or pickled data, "
                       r"which mrms never reads \(it is a Python pickle, not a NumPy \.npz"):
        Result.load(run)
    assert not marker.exists()


class _Touch:
    """Unpickling it would create the file ``path``."""

    def __init__(self, path: str) -> None:
        self.path = path

    def __reduce__(self):
        return (Path.touch, (Path(self.path),))
