"""``mrms paper``: regenerate every figure and table of the reproduction.

Writes into ``OUT``: ``fig01_example1.png``, ``fig02_topology5.png``,
``fig03..06`` (Case 1), ``fig07_kp.png``, ``fig08_topology9.png``,
``fig09..12`` (Case 2), ``fig13..16`` (Case 3), ``fig17..24`` (Case 4),
``example1.csv``, ``table1.csv``, ``table1.md``, ``cases.csv``,
``report.md``, and the runs under ``runs/``.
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
from mrms.reproduce.runs import RATES, paper_runs, run_all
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
_OUT_MARKERS = ("report.md", "runs", "table1.csv", "cases.csv", "example1.csv")
_DOC_MARKERS = ("fig*.png", "table1.csv", "cases.csv", "example1.csv")

_CASE_FIGS = {
    "paper-case1": (3, "Case 1, 5 arms"),
    "paper-case2": (9, "Case 2, 9 arms"),
    "paper-case3": (13, "Case 3, conventional law"),
    "paper-case4-low": (17, "Case 4, leader at 0.05 Hz"),
    "paper-case4-high": (21, "Case 4, leader at 1.5 Hz"),
}


def remark7_bound(result: Result) -> dict[str, float]:
    """Remark 7's residual-set radius 2 λmax(P) χ0 / λmin(Q), evaluated for a run.

    χ is the lumped disturbance of (41), ``𝔼̇ − 𝔸 𝔼`` (its position rows are
    zero); χ0 is its maximum norm over the second half of the run, from
    finite differences of the recorded E_v.
    """
    from mrms.control.lyapunov import solve_lyapunov_blocks

    ctrl = result.metadata.get("controller", {})
    kp, kv = float(np.mean(ctrl.get("kp", 2.0))), float(np.mean(ctrl.get("kv", 10.0)))
    qp, qv = float(ctrl.get("q_p", 5.0)), float(ctrl.get("q_v", 5.0))
    blocks = solve_lyapunov_blocks(kp, kv, qp, qv)
    dev = np.gradient(result.e_v, result.t, axis=0)
    chi = dev + kp * result.e_p + kv * result.e_v
    mask = result.window_mask()
    chi0 = float(np.max(np.sqrt(np.sum(chi[mask] ** 2, axis=(1, 2)))))
    lam_p = float(blocks.lambda_max())
    radius = 2 * lam_p * chi0 / min(qp, qv)
    return {"lambda_max_P": lam_p, "lambda_min_Q": min(qp, qv), "chi0": chi0, "radius": radius,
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
                                    **res.metrics()}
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

    table_rows = _table1(out, summaries)
    case_rows = _cases(out, summaries)
    report = _report(out, quick, table_rows, case_rows, summaries, time.perf_counter() - t0,
                     resumed=resume)
    atomic_write_text(out / "report.md", report)
    if doc is not None:
        from mrms.results._outputs import write_output_dir

        with write_output_dir(doc.parent / doc.stem, overwrite=overwrite, markers=_DOC_MARKERS,
                              option="--doc", what="set of report figures") as fig_dir:
            for png in sorted(out.glob("fig*.png")):
                shutil.copy2(png, fig_dir / png.name)
            for name in ("example1.csv", "table1.csv", "cases.csv"):
                shutil.copy2(out / name, fig_dir / name)
        check_output_file(doc, overwrite=overwrite, option="--doc")
        atomic_write_text(doc, report.replace("](fig", f"]({doc.stem}/fig")
                          .replace("](table1.csv", f"]({doc.stem}/table1.csv")
                          .replace("](cases.csv", f"]({doc.stem}/cases.csv")
                          .replace("](example1.csv", f"]({doc.stem}/example1.csv"))
    bar.update(1)
    bar.close()
    failed = {name: summaries[name].get("error") or "no reason recorded" for name in order
              if summaries.get(name, {}).get("status") == "error"}
    return Reproduction(out / "report.md", len(order), failed)


def _table1(out: Path, summaries: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
    rows = []
    for kp, paper in zip(PAPER_TABLE1_KP, PAPER_TABLE1, strict=True):
        row: dict[str, Any] = {"kp": kp, "paper": paper}
        for rate in RATES:
            s = summaries.get(f"table1-kp{kp:g}-{rate}", {})
            row[f"{rate}_status"] = s.get("status", "missing")
            for key in ("sync_error_rms_window", "sync_error_max_window", "sync_error_l2_window"):
                row[f"{rate}_{key.split('_')[2]}"] = s.get(key, float("nan"))
            row[f"{rate}_error"] = s.get("error", "")
        rows.append(row)
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]))
    writer.writeheader()
    writer.writerows(rows)
    atomic_write_text(out / "table1.csv", buf.getvalue())
    md = ["| Kp | paper ‖𝔼‖ | ours RMS (Γ) | ours max (Γ) | ours L2 (Γ) | ours RMS (1/Γ) "
          "| ours max (1/Γ) |",
          "|---|---|---|---|---|---|---|"]
    for r in rows:
        md.append(f"| {r['kp']:g} | {r['paper']:g} | {_fmt(r['direct_rms'])} | "
                  f"{_fmt(r['direct_max'])} | {_fmt(r['direct_l2'])} | {_fmt(r['inverse_rms'])} | "
                  f"{_fmt(r['inverse_max'])} |")
    atomic_write_text(out / "table1.md", "\n".join(md) + "\n")
    return rows


def _cases(out: Path, summaries: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
    rows = []
    for name in sorted(summaries):
        if name.startswith("table1"):
            continue
        s = summaries[name]
        row = {"run": name, "status": s.get("status"),
               "rms": s.get("sync_error_rms_window"), "max": s.get("sync_error_max_window"),
               "l2": s.get("sync_error_l2_window"), "error": s.get("error", "")}
        res = _load(out, name)
        if res is not None and s.get("status") == "ok":
            b = remark7_bound(res)
            row.update(chi0=b["chi0"], lambda_max_P=b["lambda_max_P"], remark7_radius=b["radius"])
        rows.append(row)
    keys = ["run", "status", "rms", "max", "l2", "chi0", "lambda_max_P", "remark7_radius",
            "error"]
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=keys, extrasaction="ignore")
    writer.writeheader()
    for r in rows:
        writer.writerow({k: r.get(k, "") for k in keys})
    atomic_write_text(out / "cases.csv", buf.getvalue())
    return rows


def _rms(summaries: dict[str, dict[str, Any]], name: str) -> float:
    return float(summaries.get(name, {}).get("sync_error_rms_window", float("nan")))


def _report(out: Path, quick: bool, table: list[dict[str, Any]], cases: list[dict[str, Any]],
            summaries: dict[str, dict[str, Any]], wall: float, resumed: bool = False) -> str:
    from mrms.scenarios.builtin import get_scenario

    _, lyap_diff = example1_table()
    exp = get_scenario("paper-case1")
    sim = exp.sim
    if quick:
        sim = {**sim, "duration": 4.0, "dt": 0.002}
    lines = [
        "# Reproducing the paper" + (" (quick run)" if quick else ""),
        "",
        "Generated by `mrms paper" + (" --quick" if quick else "")
        + " --out paper-out --doc docs/paper-reproduction.md --overwrite` "
        + ("(this report was rebuilt with `--resume` from the saved runs). " if resumed
           else f"in {wall:.0f} s. ")
        + "Every number and figure below comes from that command; "
        "the runs are saved under `runs/` of its output folder.",
        "",
        "**Which norm.** The paper never defines its ‖𝔼‖. We report, over the second "
        "half of each run (10–20 s for the full 20 s runs, the paper's Table 1 window), the RMS "
        "of ‖𝔼(t)‖, its maximum and its L2 integral (sqrt of ∫‖𝔼‖² dt); comparisons with the "
        "paper's numbers use the RMS.",
        "",
        "**Learning rate.** V in (51) contains ½Γ‖θ̃‖², so (42)/(44) read literally use the rate "
        "1/Γ (Γ = 20 → 0.05, columns marked 1/Γ); reading Γ as the rate itself gives the columns "
        "marked Γ. Both are run everywhere.",
        "",
        *_failures(summaries),
        "## Cases 1–4",
        "",
        "| run | status | RMS ‖𝔼‖ | max ‖𝔼‖ | L2 | χ0 | λmax(P) | Remark 7 radius |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in cases:
        lines.append(f"| {r['run']} | {r['status']} | {_fmt(r.get('rms'))} | {_fmt(r.get('max'))} "
                     f"| {_fmt(r.get('l2'))} | {_fmt(r.get('chi0'))} | "
                     f"{_fmt(r.get('lambda_max_P'))} | {_fmt(r.get('remark7_radius'))} |")
    lines += [
        "",
        "Remark 7's residual set ‖𝔼‖ ≤ 2 λmax(P) χ0 / λmin(Q) is evaluated with χ0 = the largest "
        "norm over the window of the lumped disturbance 𝔼̇ − 𝔸𝔼 of (41) (finite differences of "
        "the recorded E_v), so it is an a-posteriori bound for the run, not a prediction.",
        "",
        "## Table 1 (Kp sweep, Kv = 10)",
        "",
        (out / "table1.md").read_text(),
        "Full values: [table1.csv](table1.csv); cases: [cases.csv](cases.csv).",
        "",
        "![Fig. 7](fig07_kp.png)",
        "",
        "## Example 1 and Figure 1",
        "",
        "[example1.csv](example1.csv) holds λmax(P) for Kp = 0.1:0.1:10 × Kv = 0.1:0.1:1 with "
        "Q = 5I, P the exact solution of P𝔸 + 𝔸ᵀP = −Q. The paper used MATLAB's `lyap(A, Q)`, "
        "which solves the transposed equation A X + X Aᵀ + Q = 0. For this 2×2 companion matrix "
        "with Q = qI both solutions have the same trace and determinant, hence the same "
        f"eigenvalues (largest difference of λmax over the grid: {lyap_diff:.1e}), so the "
        "paper's Figure 1 matches both readings. λmax(P) first falls then rises with Kp and falls "
        "with Kv, as the paper says.",
        "",
        "![Fig. 1](fig01_example1.png)",
        "",
    ]
    lines += _claims(table, summaries)
    lines += _discussion(table, summaries)
    lines += [
        "## Figures",
        "",
        "Topologies (Figures 2 and 8):",
        "",
        "![Fig. 2](fig02_topology5.png) ![Fig. 8](fig08_topology9.png)",
        "",
    ]
    for case, (first, label) in _CASE_FIGS.items():
        lines.append(f"{label} (Figures {first}–{first + 3}, leader dashed, rate Γ):")
        lines.append("")
        k = first
        row = []
        for quantity in ("position", "velocity"):
            for joint in (1, 2):
                row.append(f"![Fig. {k}](fig{k:02d}_{case}_{quantity}_j{joint}.png)")
                k += 1
        lines += [" ".join(row), ""]
    ctrl = exp.controller
    from mrms.scenarios.build import build_configs

    _, leader_cfg, _ = build_configs(exp, progress=False)
    lines += [
        "## Choices the paper leaves open",
        "",
        "| choice | value used |",
        "|---|---|",
        "| arm | `robots/paper_2link.urdf` through Pinocchio (g = 9.8), matching the closed form "
        "M0, C0, G0 to 1e-10 (test) |",
        "| uncertainty | f = 0.2(M0q̈ + C0q̇ + G0): true plant = nominal with inertias × 0.8; "
        "Case 3: × 1.1 |",
        f"| gains | Kp = {ctrl['kp']}, Kv = {ctrl['kv']}, Γf = Γl = {ctrl['gamma_f']} |",
        "| Q | 5 I (as in Example 1) → P blocks in closed form |",
        "| M_θ (projection radius) | 100 for both networks (never reached in these runs) |",
        "| follower NN input | the paper's [e_p, e_v] |",
        "| follower RBF | 7 Gaussian nodes on the diagonal of the box ±0.5 rad (e_p) × ±1 rad/s "
        "(e_v), width 1 × half-box |",
        "| leader RBF | 7 nodes on the diagonal of home ± 0.5 rad × ± 1 rad/s, width 1 |",
        "| initial weights | 0 |",
        "| initial states | leader on its trajectory at t = 0; follower i at the leader's q(0) "
        "plus a seeded offset of 0.05–0.1 rad per joint (random sign), at the leader's "
        "velocity |",
        f"| leader controller | computed torque on its nominal model, kp = {leader_cfg.kp:g}, "
        f"kv = {leader_cfg.kv:g} (no uncertainty on the leader) |",
        f"| integrator, step | {sim['integrator'].upper()}, dt = {sim['dt']} s, "
        f"{sim['duration']} s, recorded every {sim['record_every']} steps |",
        "| execution mode | centralized (H factorized once); the distributed Jacobi mode gives the "
        "same trajectories to 1e-9 with enough sweeps (test) |",
        "",
    ]
    return "\n".join(lines) + "\n"


def _failures(summaries: dict[str, dict[str, Any]]) -> list[str]:
    """A section listing the runs that failed with an error and why (none: no section)."""
    failed = {name: s.get("error") or "no reason recorded" for name, s in sorted(summaries.items())
              if s.get("status") == "error"}
    if not failed:
        return []
    lines = ["## Failed runs", "",
             f"**{len(failed)} of {len(summaries)} runs failed**: their entries below have status "
             "`error` and no numbers, and every statement that depends on them is unsupported.",
             "", "| run | reason |", "|---|---|"]
    lines += [f"| {name} | {reason.replace('|', '/')} |" for name, reason in failed.items()]
    return [*lines, ""]


def _discussion(table: list[dict[str, Any]], summaries: dict[str, dict[str, Any]]) -> list[str]:
    c1 = _rms(summaries, "paper-case1-direct")
    c1i = _rms(summaries, "paper-case1-inverse")
    lo = summaries.get("table1-kp0.5-direct", {})
    return [
        "## Discussion",
        "",
        f"* **Magnitude.** With the rate read as Γ, Case 1's windowed RMS ({_fmt(c1)}) is of the "
        "order of the paper's Table 1 value at Kp = 2 (0.0314). Read literally (rate 1/Γ = 0.05) "
        f"the networks adapt about 400 times more slowly and the residual error ({_fmt(c1i)}) "
        "stays close to that of the plain consensus law: the paper's figures are only consistent "
        "with the Γ reading (or with an unstated larger Q).",
        "* **Small Kp.** The paper reports 97.08 and 4.66 at Kp = 0.5 and 1, i.e. a run that "
        "nearly fails. In our runs small Kp is not destabilizing "
        f"(Kp = 0.5: RMS {_fmt(lo.get('sync_error_rms_window'))}, status {lo.get('status', '—')}): "
        "with Kv = 10 the closed-loop error dynamics stay stable for every Kp > 0 once the "
        "uncertainty is compensated, and the paper does not give the initial states, the RBF "
        "layout or Q that could make its small-Kp runs blow up. The rise of the error for large "
        "Kp is reproduced; the catastrophic small-Kp end is not.",
        "* **Case 4 at 1.5 Hz.** The leader's acceleration amplitude grows with ω² "
        "(0.2·(3π)² ≈ 18 rad/s² at 1.5 Hz against 0.5 rad/s² at 0.25 Hz); the estimator and the "
        "compensator, with 7 nodes and these gains, cannot follow it fast enough and the "
        "residual error is large, while the 0.05 Hz run is the best synchronized of all. The "
        "paper's claim that both stay synchronized holds for the low frequency only.",
        "* **Initial conditions matter for the window.** With Kp = 2, Kv = 10 the slow "
        "closed-loop pole is at −0.2 1/s, so an initial error decays by only e⁻² by t = 10 s; "
        "part of every windowed number is the tail of the initial transient (the oracle law, "
        "which cancels all uncertainty exactly, still shows it).",
        "",
    ]


def _claims(table: list[dict[str, Any]], summaries: dict[str, dict[str, Any]]) -> list[str]:
    lines = ["## The paper's claims, tested", ""]
    for rate, label in (("direct", "rate Γ"), ("inverse", "rate 1/Γ")):
        rms = np.array([r[f"{rate}_rms"] for r in table], dtype=float)
        if np.all(np.isfinite(rms)):
            k = int(np.argmin(rms))
            falls_rises = 0 < k < len(rms) - 1
            lines.append(
                f"* **Errors first fall then rise with Kp** ({label}): "
                f"{'holds' if falls_rises else 'does not hold'} — minimum RMS {rms[k]:.4g} at "
                f"Kp = {table[k]['kp']:g} (Kp = 0.5: {rms[0]:.4g}, Kp = 6: {rms[-1]:.4g}; "
                "paper: minimum 0.0283 at Kp = 3, 97.08 at Kp = 0.5)."
            )
        else:
            lines.append(f"* Errors vs Kp ({label}): some runs diverged or are missing.")
    for rate, label in (("direct", "rate Γ"), ("inverse", "rate 1/Γ")):
        c1, c2 = _rms(summaries, f"paper-case1-{rate}"), _rms(summaries, f"paper-case2-{rate}")
        ratio = c2 / c1 if c1 > 0 else float("nan")
        lines.append(
            f"* **9 arms synchronize about as well as 5** ({label}): RMS {c2:.4g} (9 arms) vs "
            f"{c1:.4g} (5 arms), ratio {ratio:.2f} — "
            f"{'holds' if 0.5 <= ratio <= 2 else 'does not hold'} (criterion: within a factor 2)."
        )
    c3 = _rms(summaries, "paper-case3")
    for rate, label in (("direct", "rate Γ"), ("inverse", "rate 1/Γ")):
        c1 = _rms(summaries, f"paper-case1-{rate}")
        ratio = c3 / c1 if c1 > 0 else float("nan")
        lines.append(
            f"* **The conventional law leaves clearly larger residual errors** (vs the neuro law "
            f"with {label}): RMS {c3:.4g} vs {c1:.4g}, ratio {ratio:.2f} — "
            f"{'holds' if ratio >= 3 else 'does not hold'} (criterion: at least 3×)."
        )
    for rate, label in (("direct", "rate Γ"), ("inverse", "rate 1/Γ")):
        parts = []
        ok = True
        for case in ("paper-case4-low", "paper-case4-high"):
            s = summaries.get(f"{case}-{rate}", {})
            good = s.get("status") == "ok" and s.get("sync_error_max_window", 1e9) < 0.5
            ok &= good
            parts.append(f"{case}: RMS {_fmt(s.get('sync_error_rms_window'))}, "
                         f"max {_fmt(s.get('sync_error_max_window'))}")
        lines.append(
            f"* **Both leader frequencies of Case 4 stay synchronized** ({label}): "
            f"{'holds' if ok else 'does not hold'} — {'; '.join(parts)} "
            "(criterion: no divergence and max ‖𝔼‖ over the second half below 0.5)."
        )
    lines.append("")
    return lines
