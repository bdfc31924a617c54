"""The text of ``docs/paper-reproduction.md``, rendered from the runs' numbers.

:func:`render_report` is a pure function of a :class:`ReportData` (the runs' summaries
plus what was computed from them): every verdict ("holds" / "does not hold") and every
explanatory sentence is chosen by comparing numbers, with the criterion written next to
it, so the report cannot claim what its own tables contradict. Change one run's number
and the sentence that depends on it changes (``tests/reproduce/test_report_text.py``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from mrms.reproduce.paper_data import PAPER_TABLE1, PAPER_TABLE1_KP
from mrms.reproduce.runs import LAYOUTS, RATES, run_name

__all__ = [
    "FALL_RISE_MARGIN",
    "NINE_VS_FIVE_FACTOR",
    "ReportData",
    "TOLERANCE_FALLBACK",
    "WORSE_FACTOR",
    "fall_then_rise",
    "render_report",
    "synchronized",
]

#: Fall-then-rise holds when the minimum over Kp is interior and both ends exceed it
#: by more than this fraction (the paper's ends: 97.08 and 0.0354 against 0.0283).
FALL_RISE_MARGIN = 0.10
#: "About as well": the 9-arm RMS within this factor of the 5-arm one.
NINE_VS_FIVE_FACTOR = 2.0
#: "Clearly larger": the conventional law's RMS at least this factor above the neuro law's.
WORSE_FACTOR = 3.0
#: The verdict's default tolerance for the paper arm (1 % of 2π) when a summary carries no
#: verdict of :mod:`mrms.results.verdict` (results of an older mrms).
TOLERANCE_FALLBACK = 0.01 * 2 * math.pi

_RATE_LABEL = {"direct": "rate Γ", "inverse": "rate 1/Γ"}
_LAYOUT_LABEL = {"line": "line estimator", "grid": "grid estimator"}


@dataclass
class ReportData:
    """Everything the report states, computed from the runs.

    Attributes:
        summaries: Run name -> summary (``status``, ``error``, the metrics of
            :meth:`mrms.results.Result.metrics`, ``synchronized`` when known).
        quick: The runs were the short ``--quick`` ones.
        wall: Wall time of the command [s] (None when rebuilt with ``--resume``).
        tolerance: The verdict's tolerance on the windowed RMS [rad].
        stability: ``(layout, rate)`` -> one dict per Table 1 Kp: ``kp``,
            ``max_real`` [1/s], ``hurwitz``, ``beta_min_any_rate``
            (:func:`mrms.control.stability.linear_stability_of`).
        beta: The followers' :math:`M^{-1}M_0` in Cases 1, 2, 4.
        remark7: Run name -> Remark 7 numbers (:func:`mrms.reproduce.paper.remark7_bound`).
        lyap_diff: Largest λmax(P) difference of the two Lyapunov readings (Example 1).
        settings: Values for the "choices" table (gains, leader controller, sim).
        example1: Counts over Example 1's grid: ``n_kv`` curves, ``kp_fall_rise`` of them
            with an interior minimum over Kp, ``n_kp`` rows, ``kv_falls`` of them
            decreasing in Kv.
        limits: Case run name -> worst peak ``velocity`` and ``effort`` ratios and
            ``position_exceeded`` (:func:`mrms.results.limits.limit_report`).
        arm_limits: The paper arm's ``velocity`` limit [rad/s], ``lower``/``upper``
            [rad] and the simulator's ``divergence_bound``.
    """

    summaries: dict[str, dict[str, Any]]
    quick: bool = False
    wall: float | None = None
    tolerance: float = TOLERANCE_FALLBACK
    stability: dict[tuple[str, str], list[dict[str, Any]]] = field(default_factory=dict)
    beta: float = 1.25
    remark7: dict[str, dict[str, float]] = field(default_factory=dict)
    lyap_diff: float = float("nan")
    settings: dict[str, Any] = field(default_factory=dict)
    example1: dict[str, int] = field(default_factory=dict)
    limits: dict[str, dict[str, Any]] = field(default_factory=dict)
    arm_limits: dict[str, float] = field(default_factory=dict)


# ------------------------------------------------------------------ judgements
def _fmt(x: Any) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "—"
    return f"{x:.4g}"


def _rms(data: ReportData, name: str) -> float:
    v = data.summaries.get(name, {}).get("sync_error_rms_window")
    return float(v) if v is not None else float("nan")


def synchronized(s: dict[str, Any] | None, tolerance: float = TOLERANCE_FALLBACK) -> bool | None:
    """The run's verdict: the summary's ``synchronized`` if it has one, else ``status`` ok and
    windowed RMS <= ``tolerance``; None for a missing or failed run."""
    if not s or s.get("status") in (None, "missing", "error"):
        return None
    if s.get("synchronized") is not None:
        return bool(s["synchronized"])
    rms = s.get("sync_error_rms_window")
    return bool(s.get("status") == "ok" and rms is not None and math.isfinite(rms)
                and rms <= tolerance)


def _yes(v: bool | None) -> str:
    return "—" if v is None else ("yes" if v else "no")


def fall_then_rise(rms: Sequence[float]) -> tuple[bool | None, int]:
    """(holds, index of the minimum): the minimum is interior and both ends exceed it by
    more than :data:`FALL_RISE_MARGIN`; None when a value is missing."""
    vals = [float(v) for v in rms]
    if not vals or not all(math.isfinite(v) for v in vals):
        return None, -1
    k = min(range(len(vals)), key=vals.__getitem__)
    low = vals[k] * (1 + FALL_RISE_MARGIN)
    return (0 < k < len(vals) - 1 and vals[0] > low and vals[-1] > low), k


def _holds(v: bool | None) -> str:
    return "cannot be judged (runs missing or failed)" if v is None else (
        "holds" if v else "does not hold")


def _kp_column(data: ReportData, prefix: str, rate: str, layout: str) -> list[float]:
    return [_rms(data, run_name(f"{prefix}-kp{kp:g}", rate, layout)) for kp in PAPER_TABLE1_KP]


# ------------------------------------------------------------------ sections
def _header(data: ReportData) -> list[str]:
    cmd = "mrms paper" + (" --quick" if data.quick else "")
    how = ("(this report was rebuilt with `--resume` from the saved runs). "
           if data.wall is None else f"in {data.wall:.0f} s. ")
    return [
        "# Reproducing the paper" + (" (quick run)" if data.quick else ""), "",
        f"Generated by `{cmd} --out paper-out --doc docs/paper-reproduction.md --overwrite` "
        + how + "Every number, figure, verdict and explanatory sentence below comes from "
        "that command (sentences are chosen by comparing the numbers, with the criterion "
        "stated); the runs are saved under `runs/` of its output folder.", "",
        "**Which norm.** The paper never defines its ‖𝔼‖. We report, over the second half "
        "of each run (10–20 s for the full 20 s runs, the paper's Table 1 window), the RMS of "
        "‖𝔼(t)‖, its maximum and its L2 integral (sqrt of ∫‖𝔼‖² dt); comparisons with the "
        "paper's numbers use the RMS.", "",
        "**Learning rate.** V in (51) contains ½Γ‖θ̃‖², so (42)/(44) read literally use the "
        "rate 1/Γ (Γ = 20 → 0.05, marked 1/Γ); reading Γ as the rate itself gives the runs "
        "marked Γ. Both are run everywhere.", "",
        "**Leader-estimator layout.** The paper gives no centres. *line* (the paper-literal "
        "reading and the scenarios' default): 7 centres on the diagonal of home ± 0.5 rad × "
        "± 1 rad/s, so every output is a function of one direction of the input. *grid*: 5 "
        "centres per input (5⁴ = 625) over q = (1, 1) ± 0.25 rad, q̇ ± 2 rad/s. Both are run "
        "everywhere.", "",
        _verdict_sentence(data), "",
    ]


def _verdict_sentence(data: ReportData) -> str:
    if any(s.get("synchronized") is not None for s in data.summaries.values()):
        return (f"**Synchronized** is the verdict of `mrms.results.verdict` (windowed RMS of "
                f"‖𝔼‖ at most {data.tolerance:.3g} rad, no divergence, within the arm's limits), "
                "the same as `mrms run` prints.")
    return (f"**Synchronized** means here: finished without divergence and windowed RMS of ‖𝔼‖ "
            f"at most {data.tolerance:.3g} rad (1 % of 2π); the runs carry no verdict of their "
            "own, so the arm's limits are not part of it.")


def _failures(data: ReportData) -> list[str]:
    failed = {n: s.get("error") or "no reason recorded" for n, s in sorted(data.summaries.items())
              if s.get("status") == "error"}
    if not failed:
        return []
    lines = ["## Failed runs", "",
             f"**{len(failed)} of {len(data.summaries)} runs failed**: their entries below "
             "have status `error` and no numbers, and every statement that depends on them is "
             "unsupported.", "", "| run | reason |", "|---|---|"]
    lines += [f"| {n} | {r.replace('|', '/')} |" for n, r in failed.items()]
    return [*lines, ""]


def _case_rows(data: ReportData) -> list[tuple[str, str, str, str]]:
    """(run name, case label, rate, layout) of the cases table, in display order."""
    rows = []
    labels = {"paper-case1": "Case 1 (5 arms)", "paper-case2": "Case 2 (9 arms)",
              "paper-case4-low": "Case 4, 0.05 Hz", "paper-case4-high": "Case 4, 1.5 Hz",
              "plant1.1": "neuro law on Case 3's plant (× 1.1)",
              "onleader-case1": "Case 1, followers started on the leader"}
    for layout in LAYOUTS:
        for base in ("paper-case1", "paper-case2", "paper-case4-low", "paper-case4-high",
                     "plant1.1"):
            for rate in RATES:
                rows.append((run_name(base, rate, layout), labels[base], rate, layout))
        rows.append((run_name("onleader-case1", "direct", layout), labels["onleader-case1"],
                     "direct", layout))
    rows.append(("paper-case3", "Case 3, conventional law (plant × 1.1)", "—", "—"))
    rows.append(("oracle-case1", "Case 1, oracle law (exact model)", "—", "—"))
    rows.append(("oracle-case1-onleader", "oracle law, followers started on the leader", "—",
                 "—"))
    return rows


def _cases(data: ReportData) -> list[str]:
    lines = ["## Cases 1–4", "",
             "| run | case | rate | leader estimator | status | RMS ‖𝔼‖ | max ‖𝔼‖ | L2 "
             "| synchronized |", "|---|---|---|---|---|---|---|---|---|"]
    for name, label, rate, layout in _case_rows(data):
        s = data.summaries.get(name)
        if s is None:
            continue
        lines.append(
            f"| {name} | {label} | {_RATE_LABEL.get(rate, rate).replace('rate ', '')} | "
            f"{layout} | {s.get('status')} | {_fmt(s.get('sync_error_rms_window'))} | "
            f"{_fmt(s.get('sync_error_max_window'))} | {_fmt(s.get('sync_error_l2_window'))} "
            f"| {_yes(synchronized(s, data.tolerance))} |")
    return [*lines, "", "Values: [cases.csv](cases.csv).", ""]


def _table1(data: ReportData) -> list[str]:
    head = ["| Kp | paper ‖𝔼‖ |"]
    cols = [(layout, rate) for layout in LAYOUTS for rate in RATES]
    for layout, rate in cols:
        head.append(f" RMS ({'Γ' if rate == 'direct' else '1/Γ'}, {layout}) |")
    lines = ["## Table 1 (Kp sweep, Kv = 10)", "", "".join(head),
             "|---|---|" + "---|" * len(cols)]
    series = {c: _kp_column(data, "table1", c[1], c[0]) for c in cols}
    for k, (kp, paper) in enumerate(zip(PAPER_TABLE1_KP, PAPER_TABLE1, strict=True)):
        lines.append(f"| {kp:g} | {paper:g} | "
                     + " | ".join(_fmt(series[c][k]) for c in cols) + " |")
    lines += ["", "Full values (max, L2, status): [table1.csv](table1.csv).", "",
              "![Fig. 7](fig07_kp.png)", ""]
    return lines


def _sensitivity(data: ReportData) -> list[str]:
    cols = [("table1", "near", layout) for layout in LAYOUTS] + [
        ("kprest", "rest", layout) for layout in LAYOUTS]
    start = {"near": "offsets 0.05–0.1 rad at the leader's velocity",
             "rest": "offsets 0.3–0.6 rad at rest"}
    lines = [
        "## Which of Table 1's claims survive which open choices", "",
        "The Kp sweep (Kv = 10, rate Γ) for two start states the paper does not give and both "
        "estimator layouts. **Fall then rise** holds in a column when its minimum is at an "
        f"interior Kp and both ends exceed it by more than {FALL_RISE_MARGIN:.0%}.", "",
        "| Kp | " + " | ".join(f"{start[s]}, {lay}" for _, s, lay in cols) + " |",
        "|---|" + "---|" * len(cols)]
    series = [_kp_column(data, prefix, "direct", layout) for prefix, _, layout in cols]
    for k, kp in enumerate(PAPER_TABLE1_KP):
        lines.append(f"| {kp:g} | " + " | ".join(_fmt(s[k]) for s in series) + " |")
    verdicts = [fall_then_rise(s) for s in series]
    lines.append("| **fall then rise** | " + " | ".join(
        "—" if v is None else f"**{'yes' if v else 'no'}** (min at Kp = "
        f"{PAPER_TABLE1_KP[k]:g})" for v, k in verdicts) + " |")
    n_yes = sum(1 for v, _ in verdicts if v)
    n_known = sum(1 for v, _ in verdicts if v is not None)
    lines += ["", f"Fall then rise holds in {n_yes} of {n_known} columns."]
    # which of Kp = 2 and Kp = 6 is better, per column
    k2, k6 = PAPER_TABLE1_KP.index(2.0), PAPER_TABLE1_KP.index(6.0)
    better = []
    for (_, st, layout), s in zip(cols, series, strict=True):
        if math.isfinite(s[k2]) and math.isfinite(s[k6]):
            better.append(f"{start[st]}, {layout}: Kp = {'6' if s[k6] < s[k2] else '2'} "
                          f"({_fmt(s[k6])} vs {_fmt(s[k2])})")
    if better:
        lines.append("Kp = 6 against Kp = 2 (the better one, RMS at 6 vs 2): "
                     + "; ".join(better) + ".")
    return [*lines, ""]


def _stability(data: ReportData) -> list[str]:
    if not data.stability:
        return []
    lines = [
        "## Linearized stability: what small Kp can and cannot do", "",
        "`mrms.control.stability` linearizes the closed loop about synchronization (derivation "
        "in its docstring): with the true plant M = M0/β, frozen features and the gains equal "
        "over the followers, each eigenvalue g of r_f‖φ_f‖²HHᵀ + r_l‖φ_l‖²bbᵀ gives one mode "
        "s³ + βkv s² + β(kp + g p22)s + βg p12. Routh–Hurwitz: the mode is stable iff "
        "β > g p12 / (kv(kp + g p22)), which is below p12/(kv p22) = q_p/(q_p + kp q_v) < 1 "
        "for every rate, so a plant no heavier than the nominal one (β ≥ 1) is stable for "
        "every kp > 0. `tests/control/test_stability.py` checks the roots against the "
        "simulated nonlinear team.", "",
        f"For the paper's plant (× 0.8, β = {data.beta:.3g}) the largest real part of any "
        "root [1/s], per Kp:", "",
        "| Kp | " + " | ".join(f"{_RATE_LABEL[r]}, {lay}" for lay, r in data.stability) + " | "
        "β bound for any rate |", "|---|" + "---|" * (len(data.stability) + 1)]
    keys = list(data.stability)
    for k, kp in enumerate(PAPER_TABLE1_KP):
        rows = [data.stability[key][k] for key in keys]
        lines.append(f"| {kp:g} | " + " | ".join(f"{r['max_real']:.3g}" for r in rows)
                     + f" | {rows[0]['beta_min_any_rate']:.3g} |")
    all_stable = all(r["hurwitz"] for key in keys for r in data.stability[key])
    worst = max(r["beta_min_any_rate"] for key in keys for r in data.stability[key])
    lo = _rms(data, "table1-kp0.5-direct")
    s_lo = data.summaries.get("table1-kp0.5-direct", {})
    if all_stable:
        verdict = (f"Every mode is stable at every Kp of Table 1 in every reading (β = "
                   f"{data.beta:.3g} > {worst:.3g}, the largest bound): the linearized "
                   "method cannot blow up at small Kp, so the paper's 97.08 at Kp = 0.5 does "
                   "not follow from the method but from something the paper does not report "
                   "(start states, layout, Q, or a plant heavier than "
                   f"{1 / worst:.3g}× the nominal one).")
    else:
        verdict = ("Some modes are unstable (positive real parts above): the linearized "
                   "method predicts a blow-up for those Kp.")
    lines += ["", verdict + f" Our run at Kp = 0.5 (rate Γ, line): status "
              f"{s_lo.get('status', '—')}, RMS {_fmt(lo)}.", ""]
    return lines


def _remark7(data: ReportData) -> list[str]:
    if not data.remark7:
        return []
    lines = [
        "## Remark 7", "",
        "Remark 7's residual set is ‖𝔼‖ ≤ 2 λmax(P) χ0 / λmin(Q) with χ0 = sup‖χ‖ and χ the "
        "networks' approximation errors at their ideal weights (59), (61). The ideal "
        "weights are not known; *as stated* below uses the least-squares ideal weights of "
        "each network over the window (the compensators fitted to the true uncertainty "
        "−M0⁻¹f_i recomputed from the recorded states and torques, the estimator to the "
        "leader's recorded acceleration) and their residuals as χ. The *a-posteriori* "
        "radius instead puts the whole lumped disturbance 𝔼̇ − 𝔸𝔼 of the run (weight errors "
        "included) into χ0 and adds the factor √cond(P) that turns the level set of "
        "V = ½𝔼ᵀP𝔼 into a bound on ‖𝔼‖: a bound for this run, computed after it, not the "
        "paper's prediction.", "",
        "| run | observed max ‖𝔼‖ | χ0 as stated | radius as stated | χ0 lumped | "
        "a-posteriori radius | a-posteriori / observed |", "|---|---|---|---|---|---|---|"]
    contained = []
    for name, r in data.remark7.items():
        obs = r.get("max_error_window", float("nan"))
        post = r.get("radius_a_posteriori", float("nan"))
        stated = r.get("radius_as_stated", float("nan"))
        lines.append(f"| {name} | {_fmt(obs)} | {_fmt(r.get('chi0_as_stated'))} | "
                     f"{_fmt(stated)} | {_fmt(r.get('chi0'))} | {_fmt(post)} | "
                     f"{_fmt(post / obs if obs else float('nan'))} |")
        if math.isfinite(stated) and math.isfinite(obs):
            contained.append((name, obs <= stated))
    if contained:
        inside = [n for n, ok in contained if ok]
        outside = [n for n, ok in contained if not ok]
        lines += ["", f"The observed maximum lies inside the radius as stated in "
                  f"{len(inside)} of {len(contained)} runs"
                  + (f" (outside: {', '.join(outside)})" if outside else "") + "."]
    return [*lines, ""]


def _limits(data: ReportData) -> list[str]:
    a = data.arm_limits
    if not a:
        return []
    lines = ["## Limits and divergence", "",
             f"A run stops as diverged when a joint speed or coordinate passes "
             f"`sim.divergence_bound` = {a['divergence_bound']:g} (rad or rad/s): a numerical "
             f"safety stop, {a['divergence_bound'] / a['velocity']:.3g}× the paper arm's "
             f"velocity limit ({a['velocity']:g} rad/s) and far outside its position range "
             f"[{a['lower']:.3g}, {a['upper']:.3g}] rad, so not diverging says nothing about "
             "staying within what the arm allows."]
    if not data.limits:
        lines.append("These runs carry no limit report, so the limits are not checked here.")
        return [*lines, ""]
    vel = {k: v["velocity"] for k, v in data.limits.items() if v["velocity"] is not None}
    eff = {k: v["effort"] for k, v in data.limits.items() if v["effort"] is not None}
    out = sorted(k for k, v in data.limits.items() if v["position_exceeded"])
    parts = []
    if vel:
        k = max(vel, key=vel.__getitem__)
        parts.append(f"the largest peak |q̇|/q̇_max is {vel[k]:.3g} ({k})")
    if eff:
        k = max(eff, key=eff.__getitem__)
        parts.append(f"the largest peak |τ|/τ_max {eff[k]:.3g} ({k})")
    parts.append("no run leaves the position limits" if not out else
                 f"{len(out)} leave the position limits ({', '.join(out)})")
    lines.append(f"The verdict checks the limits (`mrms.results.limits`): over the "
                 f"{len(data.limits)} case runs, " + ", ".join(parts) + ".")
    return [*lines, ""]


def _example1(data: ReportData) -> list[str]:
    return [
        "## Example 1 and Figure 1", "",
        "[example1.csv](example1.csv) holds λmax(P) for Kp = 0.1:0.1:10 × Kv = 0.1:0.1:1 with "
        "Q = 5I, P the exact solution of P𝔸 + 𝔸ᵀP = −Q. The paper used MATLAB's `lyap(A, Q)`, "
        "which solves the transposed equation A X + X Aᵀ + Q = 0. For this 2×2 companion "
        "matrix with Q = qI both solutions have the same trace and determinant, hence the "
        f"same eigenvalues (largest difference of λmax over the grid: {data.lyap_diff:.1e}), "
        "so the paper's Figure 1 matches both readings." + _example1_shape(data), "",
        "![Fig. 1](fig01_example1.png)", ""]


def _example1_shape(data: ReportData) -> str:
    """The paper's reading of Figure 1 (λmax(P) falls then rises with Kp, falls with Kv),
    checked on the grid."""
    e = data.example1
    if not e:
        return ""
    kp_ok = e["kp_fall_rise"] == e["n_kv"]
    kv_ok = e["kv_falls"] == e["n_kp"]
    return (f" λmax(P) has an interior minimum over Kp for {e['kp_fall_rise']} of the "
            f"{e['n_kv']} values of Kv and decreases with Kv for {e['kv_falls']} of the "
            f"{e['n_kp']} values of Kp: the paper's reading (first falls then rises with Kp, "
            f"falls with Kv) {'holds' if kp_ok and kv_ok else 'does not hold everywhere'}.")


def _claims(data: ReportData) -> list[str]:
    lines = ["## The paper's claims, tested", ""]
    tol = data.tolerance
    for layout in LAYOUTS:
        lines += [f"### With the {_LAYOUT_LABEL[layout]}", ""]
        for rate in RATES:
            lab = _RATE_LABEL[rate]
            rms = _kp_column(data, "table1", rate, layout)
            ok, k = fall_then_rise(rms)
            detail = (f"minimum RMS {_fmt(rms[k])} at Kp = {PAPER_TABLE1_KP[k]:g}, Kp = 0.5: "
                      f"{_fmt(rms[0])}, Kp = 6: {_fmt(rms[-1])}" if ok is not None else
                      "some runs are missing")
            lines.append(f"* **Errors first fall then rise with Kp** ({lab}): {_holds(ok)} — "
                         f"{detail} (paper: minimum 0.0283 at Kp = 3, 97.08 at Kp = 0.5; "
                         f"criterion: interior minimum, both ends > {FALL_RISE_MARGIN:.0%} "
                         "above it).")
        for rate in RATES:
            c1 = _rms(data, run_name("paper-case1", rate, layout))
            c2 = _rms(data, run_name("paper-case2", rate, layout))
            ratio = c2 / c1 if c1 > 0 else float("nan")
            ok = (1 / NINE_VS_FIVE_FACTOR <= ratio <= NINE_VS_FIVE_FACTOR
                  if math.isfinite(ratio) else None)
            lines.append(f"* **9 arms synchronize about as well as 5** ({_RATE_LABEL[rate]}): "
                         f"{_holds(ok)} — RMS {_fmt(c2)} (9 arms) vs {_fmt(c1)} (5 arms), "
                         f"ratio {_fmt(ratio)} (criterion: within a factor "
                         f"{NINE_VS_FIVE_FACTOR:g}).")
        c3 = _rms(data, "paper-case3")
        for rate in RATES:
            for base, what in (("paper-case1", "Case 1, plant × 0.8"),
                               ("plant1.1", "the same plant × 1.1")):
                nr = _rms(data, run_name(base, rate, layout))
                ratio = c3 / nr if nr > 0 else float("nan")
                ok = ratio >= WORSE_FACTOR if math.isfinite(ratio) else None
                lines.append(
                    f"* **The conventional law leaves clearly larger residual errors** (vs the "
                    f"neuro law, {_RATE_LABEL[rate]}, {what}): {_holds(ok)} — RMS {_fmt(c3)} vs "
                    f"{_fmt(nr)}, ratio {_fmt(ratio)} (criterion: at least {WORSE_FACTOR:g}×).")
        for rate in RATES:
            parts, verdicts = [], []
            for case in ("paper-case4-low", "paper-case4-high"):
                s = data.summaries.get(run_name(case, rate, layout), {})
                v = synchronized(s, tol)
                verdicts.append(v)
                parts.append(f"{case}: RMS {_fmt(s.get('sync_error_rms_window'))}, "
                             f"synchronized {_yes(v)}")
            ok = None if None in verdicts else all(verdicts)
            lines.append(f"* **Both leader frequencies of Case 4 stay synchronized** "
                         f"({_RATE_LABEL[rate]}): {_holds(ok)} — {'; '.join(parts)}.")
        lines.append("")
    return lines


def _discussion(data: ReportData) -> list[str]:
    lines = ["## Discussion", ""]
    # magnitude: which learning-rate reading matches the paper's Table 1 at Kp = 2
    c1, c1i = _rms(data, "paper-case1-direct"), _rms(data, "paper-case1-inverse")
    paper = PAPER_TABLE1[PAPER_TABLE1_KP.index(2.0)]
    if math.isfinite(c1) and math.isfinite(c1i):
        near = [lab for lab, v in (("Γ", c1), ("1/Γ", c1i)) if paper / 3 <= v <= 3 * paper]
        which = (f"only the {' and '.join(near)} reading{'s' if len(near) > 1 else ''} "
                 "give{} errors within a factor 3 of it".format("" if len(near) > 1 else "s")
                 if near else "neither reading comes within a factor 3 of it")
        lines.append(f"* **Magnitude.** The paper's Table 1 gives {paper:g} at Kp = 2; Case 1 "
                     f"(line) gives {_fmt(c1)} with rate Γ and {_fmt(c1i)} with rate 1/Γ: "
                     f"{which}.")
    # small Kp: the paper's near-failure against our runs and the linearization
    small = {f"{st} ({lay})": _rms(data, run_name(f"{pre}-kp0.5", "direct", lay))
             for pre, st in (("table1", "start near"), ("kprest", "at rest")) for lay in LAYOUTS}
    known = {k: v for k, v in small.items() if math.isfinite(v)}
    if known:
        worst = max(known.values())
        paper_lo = PAPER_TABLE1[0]
        stable = (all(r["hurwitz"] for rows in data.stability.values() for r in rows)
                  if data.stability else None)
        lin = ("" if stable is None else " The linearization predicts every mode stable at "
               "every Kp of Table 1." if stable else " The linearization predicts unstable "
               "modes for some Kp.")
        lines.append(f"* **Small Kp.** The paper reports {paper_lo:.4g} at Kp = 0.5. Ours at Kp "
                     "= 0.5 (rate Γ): " + "; ".join(f"{k} {_fmt(v)}" for k, v in known.items())
                     + (f": the largest is {paper_lo / worst:.3g}× below the paper's, no run "
                        "comes near its blow-up." if worst < paper_lo / 10 else
                        ": a run comes within a factor 10 of the paper's blow-up.") + lin)
    # layout: the cause of the residual error
    for base, label in (("paper-case1", "Case 1"), ("paper-case4-high", "Case 4 at 1.5 Hz")):
        ln, gr = run_name(base, "direct", "line"), run_name(base, "direct", "grid")
        rl, rg = _rms(data, ln), _rms(data, gr)
        if not (math.isfinite(rl) and math.isfinite(rg)):
            continue
        sl = synchronized(data.summaries.get(ln), data.tolerance)
        sg = synchronized(data.summaries.get(gr), data.tolerance)
        rel_l = data.summaries.get(ln, {}).get("leader_acc_rel_error_window_unbiased")
        rel_g = data.summaries.get(gr, {}).get("leader_acc_rel_error_window_unbiased")
        est = ""
        if rel_l and rel_g and None not in rel_l and None not in rel_g:
            est = (" The estimator's relative error on the leader's acceleration per joint "
                   "(second half, without the constant it shares with the compensators) is "
                   f"{', '.join(f'{x:.2g}' for x in rel_l)} with the line and "
                   f"{', '.join(f'{x:.2g}' for x in rel_g)} with the grid.")
        if rg < rl / 3 and sg and not sl:
            cause = (f"the grid lowers it {rl / rg:.3g}× and synchronizes the team at the same "
                     "gains and rates, so the residual error comes from what the line of "
                     "centres can represent (every output is a function of one direction of "
                     "the input, and the leader's acceleration −ω²(q − c) on its circular "
                     "orbit is not), not from the speed of adaptation")
        elif rg < rl / 3:
            cause = (f"the grid lowers it {rl / rg:.3g}× at the same gains and rates"
                     + ("" if sg else " but does not synchronize the team: the layout is one "
                        "cause of the residual error, not the only one"))
        elif rg > rl * 3:
            cause = f"the grid raises it {rg / rl:.3g}×"
        else:
            cause = "the layout changes it by less than a factor 3"
        lines.append(f"* **{label}, line vs grid.** RMS {_fmt(rl)} (synchronized {_yes(sl)}) "
                     f"with the line, {_fmt(rg)} (synchronized {_yes(sg)}) with the grid: "
                     f"{cause}.{est}")
    # the initial transient's tail in the window
    for law, base, start in (("neuro law (rate Γ, line)", "paper-case1-direct",
                              "onleader-case1-direct"),
                             ("oracle law", "oracle-case1", "oracle-case1-onleader")):
        r0, r1 = _rms(data, base), _rms(data, start)
        if not (math.isfinite(r0) and math.isfinite(r1)) or r0 <= 0:
            continue
        drop = 1 - r1 / r0
        if drop > 0.5:
            says = "most of its windowed error is the tail of the start transient"
        elif drop > 0.1:
            says = "part of its windowed error is the tail of the start transient"
        else:
            says = ("its windowed error is not the start transient's tail (it is what the law "
                    "leaves in steady state)")
        lines.append(f"* **Start transient, {law}.** Started on the leader instead of offset, "
                     f"RMS {_fmt(r1)} instead of {_fmt(r0)} ({r1 / r0 - 1:+.0%}): {says}.")
    return [*lines, ""]


_CASE_FIGS = {
    "paper-case1": (3, "Case 1, 5 arms"),
    "paper-case2": (9, "Case 2, 9 arms"),
    "paper-case3": (13, "Case 3, conventional law"),
    "paper-case4-low": (17, "Case 4, leader at 0.05 Hz"),
    "paper-case4-high": (21, "Case 4, leader at 1.5 Hz"),
}


def _figures() -> list[str]:
    lines = ["## Figures", "", "Topologies (Figures 2 and 8):", "",
             "![Fig. 2](fig02_topology5.png) ![Fig. 8](fig08_topology9.png)", ""]
    for case, (first, label) in _CASE_FIGS.items():
        lines += [f"{label} (Figures {first}–{first + 3}, leader dashed, rate Γ, line "
                  "estimator):", ""]
        k, row = first, []
        for quantity in ("position", "velocity"):
            for joint in (1, 2):
                row.append(f"![Fig. {k}](fig{k:02d}_{case}_{quantity}_j{joint}.png)")
                k += 1
        lines += [" ".join(row), ""]
    return lines


def _choices(data: ReportData) -> list[str]:
    st = data.settings
    return [
        "## Choices the paper leaves open", "",
        "| choice | value used |", "|---|---|",
        "| arm | `robots/paper_2link.urdf` through Pinocchio (g = 9.8), matching the closed "
        "form M0, C0, G0 to 1e-10 (test) |",
        "| uncertainty | f = 0.2(M0q̈ + C0q̇ + G0): true plant = nominal with inertias × 0.8; "
        "Case 3: × 1.1 |",
        f"| gains | Kp = {st.get('kp', '—')}, Kv = {st.get('kv', '—')}, Γf = Γl = "
        f"{st.get('gamma_f', '—')} |",
        "| Q | 5 I (as in Example 1) → P blocks in closed form |",
        "| M_θ (projection radius) | 100 for both networks |",
        "| follower NN input | the paper's [e_p, e_v] |",
        "| follower RBF | 7 Gaussian nodes on the diagonal of the box ±0.5 rad (e_p) × ±1 "
        "rad/s (e_v), width 1 × half-box |",
        "| leader RBF | line: 7 nodes on the diagonal of home ± 0.5 rad × ± 1 rad/s, width 1; "
        "grid: 5⁴ nodes over (1, 1) ± 0.25 rad × ± 2 rad/s, width 1 × half-box |",
        "| initial weights | 0 |",
        "| initial states | leader on its trajectory at t = 0; follower i at the leader's "
        "q(0) plus a seeded offset of 0.05–0.1 rad per joint (random sign), at the leader's "
        "velocity; the sensitivity table also starts from 0.3–0.6 rad at rest |",
        f"| leader controller | computed torque on its nominal model, kp = "
        f"{st.get('leader_kp', '—')}, kv = {st.get('leader_kv', '—')} (no uncertainty on the "
        "leader) |",
        f"| integrator, step | {st.get('integrator', '—')}, dt = {st.get('dt', '—')} s, "
        f"{st.get('duration', '—')} s, recorded every {st.get('record_every', '—')} steps |",
        "| execution mode | centralized (H factorized once); the distributed Jacobi mode gives "
        "the same trajectories to 1e-9 with enough sweeps (test) |", ""]


def render_report(data: ReportData) -> str:
    """The whole report (Markdown; links relative to the output folder)."""
    lines = [*_header(data), *_failures(data), *_claims(data), *_cases(data), *_table1(data),
             *_sensitivity(data), *_stability(data), *_remark7(data), *_limits(data),
             *_example1(data),
             *_discussion(data), *_figures(), *_choices(data)]
    return "\n".join(lines) + "\n"
