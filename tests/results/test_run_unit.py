"""A saved run is one unit, and its summary.json is strict JSON (issue 12, items 5 and 6)."""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from mrms.errors import ResultFileError
from mrms.results import Result
from mrms.results.result import EMPTY_WINDOW_REASON
from tests.adversarial.test_files_and_faults import _result


def _strict_load(path: Path) -> dict:
    def refuse(token: str) -> None:
        raise ValueError(f"non-strict JSON token {token}")

    return json.loads(path.read_text(), parse_constant=refuse)


def test_summary_records_the_npz_it_was_written_with(tmp_path: Path) -> None:
    npz = _result(0).save(tmp_path / "run")
    manifest = _strict_load(tmp_path / "run" / "summary.json")["result_npz"]
    data = npz.read_bytes()
    assert manifest["bytes"] == len(data)
    assert manifest["sha256"] == hashlib.sha256(data).hexdigest()
    with np.load(npz, allow_pickle=False) as z:
        assert str(z["save_id"]) == manifest["save_id"]
    again = _result(0).save(tmp_path / "again")  # every save is a new unit
    assert _strict_load(again.parent / "summary.json")["result_npz"]["save_id"] != \
        manifest["save_id"]


@pytest.mark.parametrize("swap", ["summary.json", "result.npz"])
def test_files_of_two_saves_are_refused(tmp_path: Path, swap: str) -> None:
    a, b = tmp_path / "a", tmp_path / "b"
    _result(0).save(a)
    _result(1).save(b)
    shutil.copy2(b / swap, a / swap)
    with pytest.raises(ResultFileError, match=rf"{a}: not a complete run: result\.npz and "
                       r"summary\.json come from different saves"):
        Result.load(a)
    assert np.array_equal(Result.load(b).q, _result(1).q)


def test_same_save_id_but_other_bytes_is_refused(tmp_path: Path) -> None:
    npz = _result(0).save(tmp_path / "run")
    summary = _strict_load(npz.parent / "summary.json")
    summary["result_npz"]["sha256"] = "0" * 64
    (npz.parent / "summary.json").write_text(json.dumps(summary))
    with pytest.raises(ResultFileError, match="SHA-256 of result.npz is not the one"):
        Result.load(npz)


def test_a_lone_result_npz_and_a_pre_manifest_pair_still_load(tmp_path: Path) -> None:
    npz = _result(0).save(tmp_path / "run")
    (npz.parent / "summary.json").unlink()
    assert np.array_equal(Result.load(npz.parent).q, _result(0).q)
    old = tmp_path / "old"  # written before saves carried save ids: no manifest anywhere
    old.mkdir()
    with np.load(npz, allow_pickle=False) as z:
        np.savez(old / "result.npz", **{k: z[k] for k in z.files if k != "save_id"})
    (old / "summary.json").write_text('{"scenario": "x", "sync_error_rms_window": NaN}\n')
    assert np.array_equal(Result.load(old).q, _result(0).q)


def test_unreadable_summary_is_refused_by_name(tmp_path: Path) -> None:
    npz = _result(0).save(tmp_path / "run")
    (npz.parent / "summary.json").write_text('{"scenario": ')
    with pytest.raises(ResultFileError, match=r"summary\.json: unreadable \(JSONDecodeError"):
        Result.load(npz)


def test_summary_json_is_strict_with_null_and_a_reason(tmp_path: Path) -> None:
    res = _result(0)
    res.e_p[-1, 0, 0] = np.inf  # a metric that is not finite
    res.metadata["wall_time_s"] = float("nan")
    res.save(tmp_path / "run")
    s = _strict_load(tmp_path / "run" / "summary.json")  # no NaN/Infinity tokens
    assert s["sync_error_max_window"] is None and s["sync_error_final"] is None
    assert s["wall_time_s"] is None
    assert s["null_reasons"]["sync_error_max_window"] == "the value was +inf"
    assert s["null_reasons"]["wall_time_s"] == "the value was NaN"
    assert s["null_reasons"]["per_follower_rms_window[0]"] == "the value was +inf"
    assert s["per_follower_rms_window"][1] is not None
    assert s == res.summary() | {"result_npz": s["result_npz"]}


def test_empty_window_metrics_are_null_with_their_reason(tmp_path: Path) -> None:
    res = _result(0)
    empty = Result(**{k: v[:0] if k not in ("H", "b") else v
                      for k, v in vars(res).items() if k not in ("metadata", "network")},
                   metadata={})
    empty.save(tmp_path / "run")
    s = _strict_load(tmp_path / "run" / "summary.json")
    assert s["sync_error_rms_window"] is None
    assert s["null_reasons"]["sync_error_rms_window"] == EMPTY_WINDOW_REASON
    assert s["null_reasons"]["per_follower_rms_window[1]"] == EMPTY_WINDOW_REASON


def test_a_finite_summary_has_no_null_reasons(tmp_path: Path) -> None:
    _result(0).save(tmp_path / "run")
    assert _strict_load(tmp_path / "run" / "summary.json")["null_reasons"] == {}
