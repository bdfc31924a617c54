"""The literature's metrics (mrms.results.performance) on analytic series and a real run."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from mrms.results import Result
from mrms.results.performance import default_band, performance, settling_index

T, N, M = 2001, 2, 2


def _decaying(rate: np.ndarray, tau: float = 3.0, metadata: dict | None = None) -> Result:
    """Follower i's e_p decays as e^{-rate_i t} (one joint), e_v = 0, constant torques."""
    t = np.linspace(0.0, 10.0, T)
    e_p = np.zeros((T, N, M))
    e_p[:, :, 0] = np.exp(-np.outer(t, rate))
    z = np.zeros((T, N + 1, M))
    torque = np.full((T, N + 1, M), tau)
    return Result(t=t, q=z, dq=z.copy(), tau=torque, e_p=e_p, e_v=np.zeros((T, N, M)),
                  H=np.eye(N), b=np.ones(N), q_desired=np.zeros((T, M)),
                  leader_acc=np.zeros((T, M)), leader_acc_est=np.zeros((T, M)),
                  theta_f_norm=np.zeros((T, N)), theta_l_norm=np.zeros(T),
                  metadata=metadata or {"scenario": "x"})


def test_settling_index() -> None:
    assert settling_index(np.array([3.0, 2.0, 0.5, 2.0, 0.5, 0.1]), 1.0) == 4
    assert settling_index(np.array([0.1, 0.2]), 1.0) == 0
    assert settling_index(np.array([0.1, 2.0]), 1.0) is None
    assert settling_index(np.array([0.1, np.nan]), 1.0) is None
    assert settling_index(np.array([]), 1.0) is None


def test_analytic_decay_and_torques() -> None:
    rate = np.array([1.0, 0.2])
    eps = 0.05
    perf = performance(_decaying(rate), band=eps)
    dt = 10.0 / (T - 1)
    f1, f2 = perf["followers"]
    # e^{-t} <= eps from t = ln(1/eps) on (to one sample); e^{-0.2 t} never by t = 10
    assert f1["settling_time"] == pytest.approx(math.log(1 / eps), abs=dt)
    assert f2["settling_time"] is None and f2["rms_after_settling"] is None
    assert f1["settled"] and not f2["settled"]
    # RMS of e^{-t} over [ts, 10]: sqrt((e^{-2ts} - e^{-20}) / (2 (10 - ts)))
    ts = f1["settling_time"]
    expect = math.sqrt((math.exp(-2 * ts) - math.exp(-20)) / (2 * (10 - ts)))
    assert f1["rms_after_settling"] == pytest.approx(expect, rel=1e-2)
    # the team norm sqrt(e1² + e2²) is dominated by the slow follower: never settles
    assert perf["team"]["settling_time"] is None
    # constant τ = 3 on 2 joints: peak 3, RMS ‖τ‖ = 3√2, ∫‖τ‖² dt = 18 · 10 per follower
    for f in perf["followers"]:
        assert f["torque_peak"] == pytest.approx(3.0)
        assert f["torque_rms"] == pytest.approx(3 * math.sqrt(2))
        assert f["control_energy"] == pytest.approx(180.0, rel=1e-12)
    assert perf["team"]["control_energy"] == pytest.approx(360.0, rel=1e-12)
    assert [f["follower"] for f in perf["followers"]] == [1, 2]
    # the window metrics per follower agree with Result.per_follower_rms
    res = _decaying(rate)
    rms = [f["rms_window"] for f in performance(res)["followers"]]
    assert np.allclose(rms, res.per_follower_rms(), rtol=1e-12)


def test_band_defaults() -> None:
    assert default_band(_decaying(np.ones(N))) == pytest.approx(0.02 * math.pi)
    md = {"sync_tolerance": 0.01}
    assert default_band(_decaying(np.ones(N), metadata=md)) == 0.01
    md = {"limits": {"lower": [[-1.0, -0.5], [-1.0, -0.5]], "upper": [[1.0, 0.5], [1, 0.5]]}}
    assert default_band(_decaying(np.ones(N), metadata=md)) == pytest.approx(0.01)
    md = {"limits": {"lower": [[None, -3.0]] * 2, "upper": [[None, 3.0]] * 2}}
    assert default_band(_decaying(np.ones(N), metadata=md)) == pytest.approx(0.06)
    md = {"limits": {"lower": [[None, -4.0]] * 2, "upper": [[None, 4.0]] * 2}}   # capped at 2π
    assert default_band(_decaying(np.ones(N), metadata=md)) == pytest.approx(0.02 * math.pi)


def test_summary_has_the_metrics(tmp_path: Path) -> None:
    res = _decaying(np.array([1.0, 0.2]))
    res.save(tmp_path)
    s = json.loads((tmp_path / "summary.json").read_text())
    perf = s["performance"]
    assert perf["team"]["settled"] is False and perf["team"]["settling_time"] is None
    assert [f["settled"] for f in perf["followers"]] == [True, False]
    assert perf["followers"][1]["rms_after_settling"] is None
    assert s["null_reasons"] == {}          # "never settled" is said by settled, not a NaN
    assert perf["followers"][0]["settling_time"] == pytest.approx(math.log(1 / perf["band"]),
                                                                  abs=0.01)
