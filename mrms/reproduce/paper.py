"""``mrms paper``: regenerate every figure and table of the reproduction.

Writes into ``OUT``: ``fig01_example1.png``, ``fig02_topology5.png``,
``fig03..06`` (Case 1), ``fig07_kp.png``, ``fig08_topology9.png``,
``fig09..12`` (Case 2), ``fig13..16`` (Case 3), ``fig17..24`` (Case 4),
``example1.csv``, ``table1.csv``, ``table1.md``, ``cases.csv``,
``sensitivity.csv``, ``report.md`` (rendered by :mod:`mrms.reproduce.report`
from the numbers), and the runs under ``runs/``.
"""

from __future__ import annotations

import csv
import io
import math
import shutil
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mrms.reproduce import figures
from mrms.reproduce.example1 import example1_table, plot_example1, write_example1_csv
from mrms.reproduce.paper_data import PAPER_TABLE1, PAPER_TABLE1_KP
from mrms.reproduce.report import ReportData, render_report
from mrms.reproduce.runs import LAYOUTS, RATES, layout_overrides, paper_runs, run_all, run_name
from mrms.results._atomic import atomic_write_text
from mrms.results.result import Result

__all__ = ["Reproduction", "remark7_bound", "reproduce_paper"]


@dataclass(frozen=True)
class Reproduction:
    """What :func:`reproduce_paper` wrote, and which runs failed.

    Attributes:
        report: Path of ``report.md``.
        n_runs: Runs of the reproduction (including reused ones).
        failed: Run name -> reason, for the runs with status ``error``, in
            run order (also in ``cases.csv``/``table1.csv`` and the report).
    """

    report: Path
    n_runs: int
    failed: dict[str, str] = field(default_factory=dict)

#: What marks a folder as an ``mrms paper`` output (and a ``--doc`` figure folder).
_OUT_MARKERS = ("report.md", "runs", "table1.csv", "cases.csv", "example1.csv",
                "sensitivity.csv")
_DOC_MARKERS = ("fig*.png", "table1.csv", "cases.csv", "example1.csv", "sensitivity.csv")

_CASE_FIGS = {
    "paper-case1": (3, "Case 1, 5 arms"),
    "paper-case2": (9, "Case 2, 9 arms"),
    "paper-case3": (13, "Case 3, conventional law"),
    "paper-case4-low": (17, "Case 4, leader at 0.05 Hz"),
    "paper-case4-high": (21, "Case 4, leader at 1.5 Hz"),
}


def remark7_bound(result: Result) -> dict[str, float]:
    """Remark 7's radius 2 λmax(P) χ0 / λmin(Q) with χ0 from the run: an a-posteriori number.

    χ here is the whole lumped disturbance of (41), ``𝔼̇ − 𝔸 𝔼`` (its position rows are
    zero; from finite differences of the recorded E_v), weight-error terms included,
    which the paper's χ (59) excludes; χ0 is its maximum norm over the second half of the
    run. ``radius`` is the formula as printed; ``radius_a_posteriori`` multiplies it by
    √cond(P), the factor that turns the level set of V = ½𝔼ᵀP𝔼 into a bound on ‖𝔼‖. The
    paper's χ at the ideal weights is :func:`remark7_as_stated`.
    """
    from mrms.control.lyapunov import solve_lyapunov_blocks

    ctrl = result.metadata.get("controller", {})
    kp, kv = float(np.mean(ctrl.get("kp", 2.0))), float(np.mean(ctrl.get("kv", 10.0)))
    qp, qv = float(np.mean(ctrl.get("q_p", 5.0))), float(np.mean(ctrl.get("q_v", 5.0)))
    blocks = solve_lyapunov_blocks(kp, kv, qp, qv)
    dev = np.gradient(result.e_v, result.t, axis=0)
    chi = dev + kp * result.e_p + kv * result.e_v
    mask = result.window_mask()
    chi0 = float(np.max(np.sqrt(np.sum(chi[mask] ** 2, axis=(1, 2)))))
    lam_p = float(blocks.lambda_max())
    radius = 2 * lam_p * chi0 / min(qp, qv)
    cond = lam_p / float(blocks.lambda_min())
    return {"lambda_max_P": lam_p, "lambda_min_Q": min(qp, qv), "chi0": chi0, "radius": radius,
            "cond_P": cond, "radius_a_posteriori": radius * math.sqrt(cond),
            "max_error_window": result.metrics()["sync_error_max_window"]}


def _load(out: Path, name: str) -> Result | None:
    path = out / "runs" / name / "result.npz"
    return Result.load(path) if path.is_file() else None


def _fmt(x: Any) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "—"
    return f"{x:.4g}"


def reproduce_paper(out: Path, *, quick: bool = False, workers: int | None = None,
                    progress: bool | None = None, doc: Path | None = None,
                    only: Sequence[str] | None = None, resume: bool = False,
                    overwrite: bool = False) -> Reproduction:
    """Run everything and write figures, tables and ``report.md`` into ``out``.

    Args:
        out: Output folder (created).
        quick: Shorter runs (4 s at dt = 2 ms) that write the same files.
        workers: Processes for the runs (default: all cores).
        progress: Progress bar (None: only on a terminal).
        doc: Also write the report to this Markdown path, with its figures
            copied to a folder beside it named after its stem.
        only: Run only the runs whose names start with one of these prefixes
            (the other entries of the report show "—"; for tests).
        resume: Reuse runs already saved under ``out/runs`` (e.g. after an
            interruption, or to rebuild the report) and run only the others.
        overwrite: Replace an existing ``out`` (everything in it goes; with
            ``resume`` it is reused instead) and an existing ``doc`` with its
            figure folder. Without it (or ``resume``) a non-empty ``out`` and
            an existing ``doc`` are refused before anything runs.

    Returns:
        The :class:`Reproduction`: the path of ``report.md`` and the runs that
        failed with an error, with their reasons (a run that diverged is a
        result, reported with its status, not a failure).

    Raises:
        OutputError: ``out`` or ``doc`` exists (see ``overwrite``), or is not
            a folder / regular file.
    """
    import sys

    from tqdm import tqdm

    from mrms.results._outputs import check_output_dir, check_output_file, remove_output_dir

    out = Path(out)
    check_output_dir(out, overwrite=overwrite or resume, markers=_OUT_MARKERS,
                     what="paper reproduction", alternative=", or --resume to reuse its runs")
    if doc is not None:
        check_output_file(doc, overwrite=overwrite, option="--doc")
        check_output_dir(doc.parent / doc.stem, overwrite=overwrite, markers=_DOC_MARKERS,
                         option="--doc", what="set of report figures")
    if overwrite and not resume:  # the old outputs go
        remove_output_dir(out, markers=_OUT_MARKERS, what="paper reproduction")
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    specs = paper_runs(quick)
    if only:
        specs = [s for s in specs if any(s.name.startswith(p) for p in only)]
    order = [s.name for s in specs]
    show = progress if progress is not None else sys.stderr.isatty()
    bar = tqdm(total=len(specs) + 3, desc="mrms paper", unit="job", disable=not show)
    summaries: dict[str, dict[str, Any]] = {}
    if resume:
        todo = []
        for spec in specs:
            res = _load(out, spec.name)
            if res is None:
                todo.append(spec)
                continue
            status = "diverged" if res.diverged else "ok"
            summaries[spec.name] = {"name": spec.name, "status": status, "error": "",
                                    "synchronized": _verdict_of(res), **res.metrics()}
            bar.update(1)
        specs = todo
    summaries.update(run_all(specs, out, workers=workers, on_done=lambda s: bar.update(1)))

    lam = write_example1_csv(out / "example1.csv")
    plot_example1(lam, out / "fig01_example1.png")
    figures.plot_topology("paper5", out / "fig02_topology5.png")
    figures.plot_topology("paper9", out / "fig08_topology9.png")
    bar.update(1)

    # Figures 3-6, 9-16, 17-24 (direct reading; the inverse one is in the tables)
    for case, (first, label) in _CASE_FIGS.items():
        name = case if case == "paper-case3" else f"{case}-direct"
        res = _load(out, name)
        if res is None:
            continue
        k = first
        for quantity in ("position", "velocity"):
            for joint in (0, 1):
                figures.plot_joint(res, joint, quantity,
                                   f"Fig. {k}: joint-{joint + 1} {quantity} ({label})",
                                   out / f"fig{k:02d}_{case}_{quantity}_j{joint + 1}.png")
                k += 1
    kp_runs = [(kp, r) for kp in PAPER_TABLE1_KP
               if (r := _load(out, f"table1-kp{kp:g}-direct")) is not None]
    figures.plot_kp_residuals(kp_runs, out / "fig07_kp.png",
                              "Fig. 7: joint-1 residual sync errors vs Kp (Kv = 10, rate Γ)")
    bar.update(1)

    _table1(out, summaries)
    _cases(out, summaries)
    _sensitivity_csv(out, summaries)
    data = _report_data(out, quick, summaries, None if resume else time.perf_counter() - t0)
    report = render_report(data)
    atomic_write_text(out / "report.md", report)
    if doc is not None:
        from mrms.results._outputs import write_output_dir

        with write_output_dir(doc.parent / doc.stem, overwrite=overwrite, markers=_DOC_MARKERS,
                              option="--doc", what="set of report figures") as fig_dir:
            for png in sorted(out.glob("fig*.png")):
                shutil.copy2(png, fig_dir / png.name)
            for name in ("example1.csv", "table1.csv", "cases.csv", "sensitivity.csv"):
                shutil.copy2(out / name, fig_dir / name)
        check_output_file(doc, overwrite=overwrite, option="--doc")
        atomic_write_text(doc, report.replace("](fig", f"]({doc.stem}/fig")
                          .replace("](table1.csv", f"]({doc.stem}/table1.csv")
                          .replace("](cases.csv", f"]({doc.stem}/cases.csv")
                          .replace("](sensitivity.csv", f"]({doc.stem}/sensitivity.csv")
                          .replace("](example1.csv", f"]({doc.stem}/example1.csv"))
    bar.update(1)
    bar.close()
    failed = {name: summaries[name].get("error") or "no reason recorded" for name in order
              if summaries.get(name, {}).get("status") == "error"}
    return Reproduction(out / "report.md", len(order), failed)


def _verdict_of(res: Result) -> bool | None:
    """The run's verdict (:mod:`mrms.results.verdict`) when this mrms has one."""
    verdict = getattr(res, "verdict", None)
    return bool(verdict().synchronized) if callable(verdict) else None


def _write_csv(path: Path, rows: list[dict[str, Any]], keys: list[str] | None = None) -> None:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=keys or list(rows[0]), extrasaction="ignore")
    writer.writeheader()
    for r in rows:
        writer.writerow({k: r.get(k, "") for k in (keys or list(rows[0]))})
    atomic_write_text(path, buf.getvalue())


def _table1(out: Path, summaries: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
    """``table1.csv`` (line columns ``RATE_rms`` etc. as in the first round, the grid's
    ``RATE_grid_rms``) and ``table1.md``."""
    rows = []
    for kp, paper in zip(PAPER_TABLE1_KP, PAPER_TABLE1, strict=True):
        row: dict[str, Any] = {"kp": kp, "paper": paper}
        for layout in LAYOUTS:
            for rate in RATES:
                s = summaries.get(run_name(f"table1-kp{kp:g}", rate, layout), {})
                col = rate if layout == "line" else f"{rate}_{layout}"
                row[f"{col}_status"] = s.get("status", "missing")
                for key in ("sync_error_rms_window", "sync_error_max_window",
                            "sync_error_l2_window"):
                    row[f"{col}_{key.split('_')[2]}"] = s.get(key, float("nan"))
                row[f"{col}_error"] = s.get("error", "")
        rows.append(row)
    _write_csv(out / "table1.csv", rows)
    md = ["| Kp | paper ‖𝔼‖ | ours RMS (Γ) | ours max (Γ) | ours L2 (Γ) | ours RMS (1/Γ) "
          "| ours max (1/Γ) |",
          "|---|---|---|---|---|---|---|"]
    for r in rows:
        md.append(f"| {r['kp']:g} | {r['paper']:g} | {_fmt(r['direct_rms'])} | "
                  f"{_fmt(r['direct_max'])} | {_fmt(r['direct_l2'])} | {_fmt(r['inverse_rms'])} | "
                  f"{_fmt(r['inverse_max'])} |")
    atomic_write_text(out / "table1.md", "\n".join(md) + "\n")
    return rows


def _sensitivity_csv(out: Path, summaries: dict[str, dict[str, Any]]) -> None:
    """``sensitivity.csv``: windowed RMS per Kp for {start near, at rest} × {line, grid}."""
    rows = []
    for kp in PAPER_TABLE1_KP:
        row: dict[str, Any] = {"kp": kp}
        for prefix, start in (("table1", "near"), ("kprest", "rest")):
            for layout in LAYOUTS:
                s = summaries.get(run_name(f"{prefix}-kp{kp:g}", "direct", layout), {})
                row[f"{start}_{layout}_rms"] = s.get("sync_error_rms_window", float("nan"))
                row[f"{start}_{layout}_status"] = s.get("status", "missing")
        rows.append(row)
    _write_csv(out / "sensitivity.csv", rows)


def _cases(out: Path, summaries: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
    rows = []
    for name in sorted(summaries):
        if name.startswith(("table1", "kprest")):
            continue
        s = summaries[name]
        row = {"run": name, "status": s.get("status"), "synchronized": s.get("synchronized"),
               "rms": s.get("sync_error_rms_window"), "max": s.get("sync_error_max_window"),
               "l2": s.get("sync_error_l2_window"), "error": s.get("error", "")}
        res = _load(out, name)
        if res is not None and s.get("status") == "ok":
            b = remark7_bound(res)
            row.update(chi0=b["chi0"], lambda_max_P=b["lambda_max_P"], remark7_radius=b["radius"],
                       radius_a_posteriori=b["radius_a_posteriori"])
        rows.append(row)
    keys = ["run", "status", "synchronized", "rms", "max", "l2", "chi0", "lambda_max_P",
            "remark7_radius", "radius_a_posteriori", "error"]
    if rows:
        _write_csv(out / "cases.csv", rows, keys)
    else:
        atomic_write_text(out / "cases.csv", ",".join(keys) + "\n")
    return rows


#: Runs whose Remark 7 numbers the report shows.
_REMARK7_RUNS = tuple(run_name(c, "direct", lay) for lay in LAYOUTS
                      for c in ("paper-case1", "paper-case2", "paper-case4-low",
                                "paper-case4-high"))
#: Runs whose leader-estimate error the discussion quotes.
_ESTIMATE_RUNS = tuple(run_name(c, "direct", lay) for lay in LAYOUTS
                       for c in ("paper-case1", "paper-case4-high"))


def _stability(quick: bool) -> tuple[dict[tuple[str, str], list[dict[str, Any]]], float,
                                     dict[str, Any]]:
    """Linearized stability of Case 1 at every Table 1 Kp, per layout and rate; β; the
    arm's limits and the divergence bound."""
    from mrms.control.stability import linear_stability_of
    from mrms.scenarios.build import build_simulator
    from mrms.scenarios.builtin import get_scenario

    base = get_scenario("paper-case1")
    beta = 1.0 / float(base.uncertainty[0]["factor"])
    out: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for layout in LAYOUTS:
        for rate in RATES:
            exp = base.with_overrides([*layout_overrides(layout), f"controller.rate={rate}",
                                       "sim.duration=0.01"])
            sim = build_simulator(exp, progress=False)
            traj = sim.trajectory
            period = 2 * math.pi / float(np.min(np.asarray(exp.trajectory.get("omega", 1.0))))
            xl = np.array([np.r_[traj.evaluate(t)[0], traj.evaluate(t)[1]]
                           for t in np.linspace(0.0, period, 200, endpoint=False)])
            rows = []
            for kp in PAPER_TABLE1_KP:
                ls = linear_stability_of(sim.controller, beta=beta, leader_states=xl, kp=kp)
                rows.append({"kp": kp, "max_real": ls.max_real, "hurwitz": ls.hurwitz,
                             "beta_min_any_rate": float(np.max(ls.beta_min_any_rate))})
            out[(layout, rate)] = rows
    arm = sim.team.leader
    limits = {"velocity": float(np.min(arm.velocity_limits)),
              "lower": float(np.min(arm.lower_limits)), "upper": float(np.max(arm.upper_limits)),
              "divergence_bound": float(sim.sim.divergence_bound)}
    return out, beta, limits


def _report_data(out: Path, quick: bool, summaries: dict[str, dict[str, Any]],
                 wall: float | None) -> ReportData:
    """Everything :func:`~mrms.reproduce.report.render_report` states, from the runs."""
    from mrms.scenarios.build import build_configs
    from mrms.scenarios.builtin import get_scenario

    summaries = {k: dict(v) for k, v in summaries.items()}
    remark7 = {}
    for name in _REMARK7_RUNS:
        res = _load(out, name)
        if res is not None and summaries.get(name, {}).get("status") == "ok":
            remark7[name] = remark7_bound(res)
            remark7[name].update(remark7_as_stated(res))
    for name in _ESTIMATE_RUNS:
        res = _load(out, name)
        if res is not None and hasattr(res, "leader_estimate_error"):
            summaries[name]["leader_acc_rel_error_window_unbiased"] = \
                res.leader_estimate_error(unbiased=True)
    lam, lyap_diff = example1_table()
    interior = [0 < int(np.argmin(lam[:, j])) < lam.shape[0] - 1 for j in range(lam.shape[1])]
    example1 = {"n_kv": lam.shape[1], "kp_fall_rise": sum(interior), "n_kp": lam.shape[0],
                "kv_falls": int(np.sum(np.all(np.diff(lam, axis=1) < 0, axis=1)))}
    exp = get_scenario("paper-case1")
    sim = dict(exp.sim)
    if quick:
        sim.update(duration=4.0, dt=0.002)
    _, leader_cfg, _ = build_configs(exp, progress=False)
    ctrl = exp.controller
    settings = {"kp": ctrl["kp"], "kv": ctrl["kv"], "gamma_f": ctrl["gamma_f"],
                "leader_kp": f"{leader_cfg.kp:g}", "leader_kv": f"{leader_cfg.kv:g}",
                "integrator": str(sim["integrator"]).upper(), "dt": sim["dt"],
                "duration": sim["duration"], "record_every": sim["record_every"]}
    stability, beta, arm_limits = _stability(quick)
    limits: dict[str, Any] = {}
    for name, s_run in summaries.items():
        if name.startswith(("table1", "kprest")) or s_run.get("status") != "ok":
            continue
        res = _load(out, name)
        rep = res.limit_report() if res is not None and hasattr(res, "limit_report") else None
        if rep is not None:
            limits[name] = {"velocity": (rep["velocity"].get("worst") or {}).get("value"),
                            "effort": (rep["effort"].get("worst") or {}).get("value"),
                            "position_exceeded": bool(rep["position"]["exceeded"])}
    tolerance = _tolerance(out)
    return ReportData(summaries=summaries, quick=quick, wall=wall, tolerance=tolerance,
                      stability=stability, beta=beta, remark7=remark7, lyap_diff=lyap_diff,
                      settings=settings, example1=example1, limits=limits,
                      arm_limits=arm_limits)


def _tolerance(out: Path) -> float:
    """The verdict's tolerance for the paper arm (:func:`mrms.results.verdict.sync_tolerance`
    of Case 1's run; its default rule when that run is missing)."""
    from mrms.reproduce.report import TOLERANCE_FALLBACK
    from mrms.results.verdict import sync_tolerance

    res = _load(out, "paper-case1-direct")
    return sync_tolerance(res) if res is not None else TOLERANCE_FALLBACK


def remark7_as_stated(result: Result) -> dict[str, float]:
    """Remark 7 with χ as the paper defines it (59): approximation errors at ideal weights.

    The ideal weights θ* are not known; here they are the least-squares weights over the
    metrics window (the second half of the run): each follower's compensator fitted to the
    true uncertainty ``y_i = M0⁻¹(q_i)(RNEA0(q_i, q̇_i, q̈_i) − τ_i)`` (what θ̂_iφ_i must
    equal for q̈_i = τ3_i, recomputed with the nominal model from the recorded states,
    finite-difference accelerations and applied torques), the estimator fitted to the
    leader's recorded acceleration. With the residuals η_i, η_l, the closed loop is
    ``Ë = −Kp E − Kv Ė − H(Θ̃Φ) + b θ̃_lφ_l + Hη − bη_l``, so χ = Hη − bη_l (per joint)
    and χ0 its largest norm over the window.

    Returns:
        ``chi0_as_stated``, ``radius_as_stated`` = 2 λmax(P) χ0 / λmin(Q); empty for a
        law without networks, or a run that cannot be rebuilt from its metadata.
    """
    import pinocchio as pin

    from mrms.scenarios.build import build_simulator
    from mrms.scenarios.experiment import Experiment

    exp_dict = result.metadata.get("experiment")
    if not exp_dict or (result.metadata.get("controller") or {}).get("name") != "neuro":
        return {}
    exp = Experiment.from_dict(exp_dict).with_overrides(["sim.duration=0.01", "sim.dt=0.001"])
    ctrl = build_simulator(exp, progress=False).controller
    team = ctrl.team
    mask = result.window_mask()
    t = result.t
    q, dq, tau = result.q[mask], result.dq[mask], result.tau[mask]
    ddq = np.gradient(result.dq, t, axis=0)[mask]
    n, m = result.n_followers, result.dof
    model, data = team.leader.model, team.leader.model.createData()
    y = np.empty((q.shape[0], n, m))
    for k in range(q.shape[0]):
        for i in range(n):
            qi, vi, ai = q[k, i + 1], dq[k, i + 1], ddq[k, i + 1]
            h = pin.rnea(model, data, qi, vi, ai) - tau[k, i + 1]
            M = pin.crba(model, data, qi)
            M = np.triu(M) + np.triu(M, 1).T
            y[k, i] = np.linalg.solve(M, h)
    mode = ctrl.config.nn_input
    ep, ev = result.e_p[mask], result.e_v[mask]
    s_f = np.stack([ctrl.network_coordinates(q[:, i + 1]) for i in range(n)], axis=1)
    if mode == "error":
        x_f = np.concatenate([ep, ev], axis=2)
    elif mode == "state":
        x_f = np.concatenate([s_f, dq[:, 1:]], axis=2)
    else:
        x_f = np.concatenate([ep, ev, s_f, dq[:, 1:]], axis=2)
    x_l = np.concatenate([ctrl.network_coordinates(q[:, 0]), dq[:, 0]], axis=1)

    def residual(net: Any, x: np.ndarray, target: np.ndarray) -> np.ndarray:
        phi = np.array(net.features(x), copy=True)                    # (T, N)
        out = np.empty_like(target)
        for j in range(target.shape[1]):
            cols = phi if net.mask is None else phi[:, net.mask[j]]
            w, *_ = np.linalg.lstsq(cols, target[:, j], rcond=None)
            out[:, j] = target[:, j] - cols @ w
        return out

    eta = np.stack([residual(ctrl.net_f, x_f[:, i], y[:, i]) for i in range(n)], axis=1)
    eta_l = residual(ctrl.net_l, x_l, result.leader_acc[mask])
    chi = np.einsum("ij,tjm->tim", result.H, eta) - result.b[None, :, None] * eta_l[:, None, :]
    chi0 = float(np.max(np.sqrt(np.sum(chi**2, axis=(1, 2)))))
    blocks = ctrl.blocks
    return {"chi0_as_stated": chi0,
            "radius_as_stated": 2 * blocks.lambda_max() * chi0 / blocks.lambda_min_q()}
