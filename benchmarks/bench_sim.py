"""Closed-loop simulation cost: mrms against the bare Pinocchio calls it needs.

Run ``python benchmarks/bench_sim.py [--quick]`` (see ``benchmarks/README.md``).

For each case (``paper-case1``, ``panda9``, a 32-follower Panda team, a team of
``chain-32`` arms, and Panda teams of 4..64 followers for the scaling) and each
integrator it measures, interleaved in one process and repeated:

* ``fast``: :class:`mrms.Simulator` in its default mode (also with 2 threads): the
  compiled loop where the extension covers the case (column ``engine``);
* ``python``: the default mode with ``compiled=False`` (the Python fast mode);
* ``simple``: the simulator's reference mode (the library's previous hot path);
* ``per-arm``: the straightforward loop of ``benchmarks/_per_arm_loop.py``;
* ``bare``: the Pinocchio calls the simulation needs and nothing else: one
  ``pinocchio.rnea`` (nominal model) and one ``pinocchio.aba`` (the arm's true
  plant) per arm and per RK4 stage / Euler step, on states recorded from the
  run, timed on a sample of calls and scaled to the run's count;
* ``native``: the same number of RNEA and ABA evaluations as single-thread
  batched calls (``rneaInParallel``/``abaInParallel``, one per stage, on the
  nominal model): Pinocchio's C++ cost without Python's per-call overhead.

Reported: µs per arm-step (wall time / (steps × (n + 1) arms), leader
included), the real-time factor at dt = 1 ms, the overhead ratio
``fast / bare`` (and ``fast / native``), the speedup over the per-arm loop and
the simple mode, and the peak memory of a fast run (tracemalloc) and of the
process (ru_maxrss). Times are CPU times of this process (``process_time``) unless
marked wall: on a shared machine they are less disturbed by other jobs; the
two-thread rows are wall time. Medians over the repetitions; ratios are taken
within each repetition, then the median.
"""

from __future__ import annotations

import argparse
import dataclasses
import gc
import json
import platform
import resource
import statistics
import sys
import time
import tracemalloc
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _per_arm_loop import PerArmLoop  # noqa: E402

from mrms.scenarios import Experiment  # noqa: E402
from mrms.scenarios.build import build_simulator  # noqa: E402
from mrms.scenarios.builtin import get_scenario  # noqa: E402
from mrms.scenarios.high_dof import (  # noqa: E402
    HIGH_DOF_CONTROLLER,
    HIGH_DOF_INITIAL,
    HIGH_DOF_SIM,
    HIGH_DOF_TRAJECTORY,
    high_dof_uncertainty,
)

#: Calls timed per repetition for the bare / native floors (then scaled).
FLOOR_SAMPLE = 20000


# --------------------------------------------------------------------- cases
def panda_team(n: int) -> Experiment:
    """``n`` Panda followers on a seeded random spanning tree, the high-DOF recipe."""
    return Experiment(
        name=f"panda{n}-tree", arms=("panda",),
        topology={"generator": "random-tree", "n": n, "seed": 0},
        controller=dict(HIGH_DOF_CONTROLLER), trajectory=dict(HIGH_DOF_TRAJECTORY),
        uncertainty=high_dof_uncertainty(0.35), sim=dict(HIGH_DOF_SIM),
        initial=dict(HIGH_DOF_INITIAL), seed=0)


def chain_team(dof: int = 32, n: int = 4) -> Experiment:
    """``n`` followers of the generated ``chain-<dof>`` arm (paper5 topology), same recipe."""
    return Experiment(
        name=f"chain{dof}x{n}", arms=(f"chain-{dof}",),
        topology={"preset": "paper5"} if n == 4 else {"generator": "chain", "n": n},
        controller=dict(HIGH_DOF_CONTROLLER), trajectory=dict(HIGH_DOF_TRAJECTORY),
        uncertainty=high_dof_uncertainty(0.2), sim=dict(HIGH_DOF_SIM),
        initial=dict(HIGH_DOF_INITIAL), seed=0)


def cases(quick: bool) -> list[tuple[str, Experiment, bool]]:
    """(label, experiment, run the slow references) in benchmark order."""
    main = [("paper-case1", get_scenario("paper-case1"), True),
            ("panda9", get_scenario("panda9"), True),
            ("panda32", panda_team(32), True),
            ("chain-32 x4", chain_team(32, 4), True)]
    sizes = (4, 16, 64) if quick else (4, 8, 16, 32, 64)
    scaling = [(f"panda x{n}", panda_team(n), False) for n in sizes]
    return main + scaling


# ------------------------------------------------------------------- timing
def _with_sim(exp: Experiment, duration: float, integrator: str) -> Experiment:
    return dataclasses.replace(exp, sim={**exp.sim, "duration": duration, "dt": 1e-3,
                                         "integrator": integrator, "record_every": 10})


def _timed(fn: Any) -> tuple[float, float, Any]:
    w0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return time.perf_counter() - w0, time.process_time() - c0, out


def _floor_calls(sim: Any, result: Any, n_calls: int) -> tuple[float, float]:
    """CPU seconds of ``n_calls`` (rnea + aba) pairs per arm-stage, per-arm and batched."""
    team = sim.team
    arms = [team.leader, *team.followers]
    plants = [team.leader_plant, *team.plants]
    nominal = [(a.model, a.model.createData()) for a in arms]
    true = [(p.model, p.model.createData()) for p in plants]
    q = result.q.reshape(-1, team.nq)
    v = result.dq.reshape(-1, team.nv)
    tau = result.tau.reshape(-1, team.nv)
    a = np.clip(np.nan_to_num(result.leader_acc), -50, 50)
    a = np.repeat(a, len(arms), axis=0)
    rows = q.shape[0]
    n_arms = len(arms)
    sample = min(n_calls, FLOOR_SAMPLE)
    rnea, aba = pin.rnea, pin.aba
    c0 = time.process_time()
    k = 0
    for s in range(sample):
        i = s % n_arms
        r = k % rows
        rnea(nominal[i][0], nominal[i][1], q[r], v[r], a[r])
        aba(true[i][0], true[i][1], q[r], v[r], tau[r])
        k += 1
    per_arm = (time.process_time() - c0) / sample * n_calls
    # batched: one call of n_arms columns per stage and algorithm
    model = team.leader.model
    pool = pin.ModelPool(model, 1)
    qb = np.asfortranarray(q[:n_arms].T)
    vb = np.asfortranarray(v[:n_arms].T)
    ab = np.asfortranarray(a[:n_arms].T)
    tb = np.asfortranarray(tau[:n_arms].T)
    out = np.zeros((team.nv, n_arms), order="F")
    batches = max(1, sample // n_arms)
    c0 = time.process_time()
    for _ in range(batches):
        pin.rneaInParallel(1, pool, qb, vb, ab, out)
        pin.abaInParallel(1, pool, qb, vb, tb, out)
    native = (time.process_time() - c0) / (batches * n_arms) * n_calls
    return per_arm, native


def _stages(integrator: str) -> int:
    return 4 if integrator == "rk4" else 1


def bench_case(label: str, exp: Experiment, integrator: str, refs: bool, reps: int,
               quick: bool) -> dict[str, Any]:
    """All measurements of one case and integrator (medians over ``reps``)."""
    n = len(build_simulator(exp, progress=False).team.followers)
    big = n >= 16
    d_fast = (0.1 if big else 0.3) if quick else (0.5 if big else 2.0)
    d_ref = 0.05 if quick else (0.1 if big else 0.25)
    e_fast, e_ref = _with_sim(exp, d_fast, integrator), _with_sim(exp, d_ref, integrator)
    rows: dict[str, list[float]] = {k: [] for k in (
        "fast", "fast_wall", "fast2_wall", "simple", "per_arm", "bare", "native",
        "ratio_bare", "ratio_native", "speedup_loop", "speedup_simple", "speedup_threads",
        "setup_ms", "python", "speedup_python", "loop")}
    engines: set[str] = set()
    agree = None
    one_step = dataclasses.replace(e_fast, sim={**e_fast.sim, "duration": 1e-3})
    build_simulator(one_step, progress=False).run()  # warm-up: imports, first-call costs
    for _ in range(reps):
        # set-up cost (binding, batched calls, kernels): a one-step run
        _, c1, _ = _timed(build_simulator(one_step, progress=False).run)
        rows["setup_ms"].append(c1 * 1e3)
        sim = build_simulator(e_fast, progress=False)
        arms_steps = sim.sim.n_steps * (n + 1)
        w, c, res = _timed(sim.run)
        engines.add(sim.engine)
        fast = c / arms_steps
        rows["fast"].append(fast * 1e6)
        # the loop alone: the run minus this repetition's one-step run (the set-up)
        rows["loop"].append((c - c1) / arms_steps * 1e6)
        # the Python fast mode (the fallback without the compiled extension)
        py = build_simulator(e_fast, progress=False)
        py.compiled = False
        _, cp, _ = _timed(py.run)
        rows["python"].append(cp / arms_steps * 1e6)
        rows["speedup_python"].append(cp / c)
        rows["fast_wall"].append(w / arms_steps * 1e6)
        n_calls = sim.sim.n_steps * _stages(integrator) * (n + 1)
        bare, native = _floor_calls(sim, res, n_calls)
        rows["bare"].append(bare / arms_steps * 1e6)
        rows["native"].append(native / arms_steps * 1e6)
        rows["ratio_bare"].append(c / bare)
        rows["ratio_native"].append(c / native)
        # two OpenMP threads (wall time)
        sim2 = build_simulator(e_fast, progress=False)
        sim2.threads = 2
        w2, _, _ = _timed(sim2.run)
        rows["fast2_wall"].append(w2 / arms_steps * 1e6)
        rows["speedup_threads"].append(w / w2)
        if refs:
            ref_steps = build_simulator(e_ref, progress=False).sim.n_steps * (n + 1)
            simple = build_simulator(e_ref, progress=False)
            simple.mode = "simple"
            _, cs, _ = _timed(simple.run)
            rows["simple"].append(cs / ref_steps * 1e6)
            rows["speedup_simple"].append(cs / ref_steps / fast)
            loop_sim = build_simulator(e_ref, progress=False)
            _, cl, final = _timed(PerArmLoop(loop_sim).run)
            rows["per_arm"].append(cl / ref_steps * 1e6)
            rows["speedup_loop"].append(cl / ref_steps / fast)
            if agree is None:  # same law: the loop's final state against the simulator's
                check = build_simulator(e_ref, progress=False).run()
                agree = max(float(np.abs(check.q[-1, 1:] - final[2]).max()),
                            float(np.abs(check.dq[-1, 1:] - final[3]).max()))
    med = {k: (statistics.median(v) if v else None) for k, v in rows.items()}
    # peak memory of one fast run (allocations traced; not timed)
    sim = build_simulator(e_fast, progress=False)
    tracemalloc.start()
    sim.run()
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    med.update(label=label, integrator=integrator, n=n, dof=sim.team.nv,
               rtf=1e3 / ((n + 1) * med["fast_wall"]) if med["fast_wall"] else None,
               rtf_cpu=1e3 / ((n + 1) * med["fast"]),
               peak_mb=peak / 2**20,
               maxrss_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
               loop_agrees=agree, reps=reps, fast_duration_s=d_fast, ref_duration_s=d_ref,
               engine="/".join(sorted(engines)))
    return med


# ---------------------------------------------------- interleaved team scaling
#: Team sizes every --scaling repetition also runs: the leader's share is measured from them.
LEADER_SIZES = (1, 2)
#: Their runs are this many times longer than the others' (their loops are short: the
#: set-up subtracted from them would otherwise be a large part of what is left).
LEADER_STRETCH = 4


def _loop_step_us(exp: Experiment, one_step: Experiment) -> tuple[float, int]:
    """µs per step of ``exp``'s loop (its run minus a one-step run: the set-up), steps.

    Both runs are timed with the garbage collector off (collected before), as
    ``timeit`` does: a collection inside the short one-step run would otherwise be
    subtracted from the loop.
    """
    gc.collect()
    gc.disable()
    try:
        _, c1, _ = _timed(build_simulator(one_step, progress=False).run)
        sim = build_simulator(exp, progress=False)
        gc.collect()
        _, c, _ = _timed(sim.run)
    finally:
        gc.enable()
    return (c - c1) / sim.sim.n_steps * 1e6, sim.sim.n_steps


def scaling_measures(step_us: dict[int, float], c0: float) -> dict[str, Any]:
    """The per-arm and per-follower figures of one repetition's µs per step ``T(n)``.

    * ``arm``: ``T(n) / (n + 1)``, µs per arm-step (the leader counts as an arm);
    * ``follower``: ``T(n) / n``, µs per follower-step (the leader's cost charged to
      the followers);
    * ``net``: ``(T(n) − C0) / n``, µs per follower-step with the leader's share
      subtracted: what one more follower costs on average in a team of n; ``c0`` is
      the cost per step of a team of no followers (the leader's RNEA/ABA and
      estimator, the step's fixed work), ``2 T(1) − T(2)`` (see :func:`scaling`).
    """
    return {"leader": c0,
            "arm": {n: t / (n + 1) for n, t in step_us.items()},
            "follower": {n: t / n for n, t in step_us.items()},
            "net": {n: (t - c0) / n for n, t in step_us.items()}}


def scaling(sizes: tuple[int, ...], integrators: list[str], reps: int, duration: float
            ) -> list[dict[str, Any]]:
    """Team-size scaling with every team size *interleaved* in each repetition.

    Every repetition runs each ``panda xN`` team once, and the 1- and 2-follower
    teams that measure the leader's share (``duration`` for the sizes asked for,
    :data:`LEADER_STRETCH` times that for the other two; loop only: run minus a
    one-step run, CPU time), in an order that alternates between repetitions, and
    takes the ratios of the largest team to the smallest within the repetition for
    each measure of :func:`scaling_measures` (the leader's share ``C0`` is one
    number, from the medians of T(1) and T(2)); the medians and the spread are over
    the repetitions.
    """
    out = []
    every = tuple(sorted(set(sizes) | set(LEADER_SIZES)))
    big, small = sizes[-1], sizes[0]
    for integ in integrators:
        exps = {n: _with_sim(panda_team(n), duration * (LEADER_STRETCH if n in LEADER_SIZES
                                                        and n not in sizes else 1), integ)
                for n in every}
        ones = {n: dataclasses.replace(e, sim={**e.sim, "duration": 1e-3}) for n, e in exps.items()}
        engines = set()
        for n in every:  # warm-up, and the engine that runs
            sim = build_simulator(ones[n], progress=False)
            sim.run()
            engines.add(sim.engine)
        steps: dict[int, list[float]] = {n: [] for n in every}
        rows: list[dict[int, float]] = []
        for r in range(reps):
            order = every if r % 2 == 0 else tuple(reversed(every))
            row = {n: _loop_step_us(exps[n], ones[n])[0] for n in order}
            rows.append(row)
            for n in every:
                steps[n].append(row[n])
            print(f"  scaling {integ:5s} rep {r + 1}: µs/step "
                  + ", ".join(f"n={n} {row[n]:.1f}" for n in every)
                  + f"; 2 T(1) − T(2) = {2 * row[1] - row[2]:.1f}", flush=True)
        # C0 from the medians of T(1) and T(2) over the repetitions: within one
        # repetition 2 T(1) − T(2) triples the noise of two short runs
        c0s = [2.0 * row[1] - row[2] for row in rows]
        c0 = 2.0 * statistics.median(steps[1]) - statistics.median(steps[2])
        meas = [scaling_measures(row, c0) for row in rows]
        res: dict[str, Any] = {"integrator": integ, "sizes": list(sizes), "reps": reps,
                               "duration_s": duration, "engine": "/".join(sorted(engines)),
                               "leader_stretch": LEADER_STRETCH,
                               "step_us": {n: statistics.median(v) for n, v in steps.items()},
                               "leader_us": c0, "leader_us_min": min(c0s),
                               "leader_us_max": max(c0s)}
        for key in ("arm", "follower", "net"):
            ratios = [m[key][big] / m[key][small] for m in meas]
            res[key] = {"median": {n: statistics.median(m[key][n] for m in meas) for n in sizes},
                        "ratio": statistics.median(ratios), "ratio_min": min(ratios),
                        "ratio_max": max(ratios), "ratios": ratios}
        # the first round's keys (per arm-step)
        res.update(median=res["arm"]["median"], ratio=res["arm"]["ratio"],
                   ratio_min=res["arm"]["ratio_min"], ratio_max=res["arm"]["ratio_max"],
                   ratios=res["arm"]["ratios"])
        out.append(res)
    return out


SCALING_MEASURES = (
    ("arm", "per arm-step", "T(n) / (n + 1): the leader counts as an arm"),
    ("follower", "per follower-step", "T(n) / n: the leader's cost charged to the followers"),
    ("net", "per follower-step, leader subtracted",
     "(T(n) − C0) / n, C0 = 2 T(1) − T(2) from the medians of T(1) and T(2)"),
)


def scaling_report(rows: list[dict[str, Any]]) -> str:
    """Markdown table of :func:`scaling`: one row per integrator and measure."""
    sizes = rows[0]["sizes"]
    big, small = sizes[-1], sizes[0]
    lines = [f"Team-size scaling, interleaved ({rows[0]['reps']} repetitions of "
             f"{rows[0]['duration_s']:g} s, loop only, CPU time); T(n) = µs per step of "
             f"an n-follower team, medians:", "",
             "| integrator | engine | measure | " + " | ".join(f"n={n}" for n in sizes)
             + f" | ratio n={big} / n={small} (median) | min–max |",
             "|" + "---|" * (5 + len(sizes))]
    for r in rows:
        for key, name, _ in SCALING_MEASURES:
            m = r[key]
            lines.append(f"| {r['integrator']} | {r['engine']} | {name} | "
                         + " | ".join(f"{m['median'][n]:.2f}" for n in sizes)
                         + f" | {m['ratio']:.3f} | {m['ratio_min']:.3f}–{m['ratio_max']:.3f} |")
    lines += ["", "Measures: " + "; ".join(f"{name}: {d}" for _, name, d in SCALING_MEASURES)
              + f". The 1- and 2-follower runs are {rows[0]['leader_stretch']}× longer. "
              "T(1), T(2), C0 (µs per step; in brackets 2 T(1) − T(2) within single "
              "repetitions, min–max): "
              + "; ".join(f"{r['integrator']} {r['step_us'][1]:.1f}, {r['step_us'][2]:.1f}, "
                          f"{r['leader_us']:.1f} ({r['leader_us_min']:.1f}–"
                          f"{r['leader_us_max']:.1f})" for r in rows) + "."]
    return "\n".join(lines)


# ------------------------------------------------------------------- report
def _f(x: Any, fmt: str = ".1f") -> str:
    return "–" if x is None else format(x, fmt)


def machine() -> dict[str, str]:
    """Python, NumPy, Pinocchio versions and the CPU."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:  # pragma: no cover - not Linux
        pass
    import os

    return {"python": platform.python_version(), "numpy": np.__version__,
            "pinocchio": pin.__version__, "cpu": cpu, "cores": str(os.cpu_count()),
            "load_average": " ".join(f"{x:.2f}" for x in os.getloadavg())}


def report(results: list[dict[str, Any]]) -> str:
    """Markdown tables of the medians."""
    lines = ["| case | int. | n | dof | engine | fast µs/arm-step | loop | wall | RTF "
             "| bare | native | fast/bare | fast/native | Python fast | ×py | per-arm loop "
             "| ×loop | simple | ×simple | 2 thr wall | ×thr | setup ms | peak MB |",
             "|" + "---|" * 23]
    for r in results:
        lines.append(
            f"| {r['label']} | {r['integrator']} | {r['n']} | {r['dof']} | {r['engine']} "
            f"| {_f(r['fast'], '.2f')} | {_f(r['loop'], '.2f')} "
            f"| {_f(r['fast_wall'], '.2f')} | {_f(r['rtf'], '.1f')} | {_f(r['bare'], '.2f')} "
            f"| {_f(r['native'], '.2f')} | {_f(r['ratio_bare'], '.2f')} "
            f"| {_f(r['ratio_native'], '.2f')} | {_f(r['python'], '.2f')} "
            f"| {_f(r['speedup_python'], '.1f')} | {_f(r['per_arm'], '.1f')} "
            f"| {_f(r['speedup_loop'], '.1f')} | {_f(r['simple'], '.1f')} "
            f"| {_f(r['speedup_simple'], '.1f')} | {_f(r['fast2_wall'], '.2f')} "
            f"| {_f(r['speedup_threads'], '.2f')} | {_f(r['setup_ms'], '.1f')} "
            f"| {_f(r['peak_mb'], '.1f')} |")
    for key, what in (("fast", "whole run() (set-up included)"),
                      ("loop", "loop only (run minus the one-step set-up run)")):
        scale: dict[str, dict[int, float]] = {}
        for r in results:
            if r["label"].startswith("panda x"):
                scale.setdefault(r["integrator"], {})[r["n"]] = r[key]
        if not scale:
            continue
        sizes = sorted(next(iter(scale.values())))
        lines += ["", f"Team-size scaling, µs per arm-step, {what}:", "",
                  "| integrator | " + " | ".join(f"n={k}" for k in sizes)
                  + " | ratio max-n / 4 |", "|" + "---|" * (2 + len(sizes))]
        for integ, row in scale.items():
            ks = sorted(row)
            lines.append(f"| {integ} | " + " | ".join(f"{row[k]:.2f}" for k in ks)
                         + f" | {row[ks[-1]] / row[ks[0]]:.2f} |")
    agree = [r["loop_agrees"] for r in results if r["loop_agrees"] is not None]
    if agree:
        lines += ["", f"Per-arm loop vs simulator, final state: max |Δ| = {max(agree):.1e}"]
    lines += ["", f"Process peak RSS: {max(r['maxrss_mb'] for r in results):.0f} MB"]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true", help="short runs, fewer cases and repetitions")
    p.add_argument("--reps", type=int, default=None, help="repetitions (default 5, quick 2)")
    p.add_argument("--only", default="", help="comma-separated case labels to run")
    p.add_argument("--integrators", default="euler,rk4")
    p.add_argument("--json", type=Path, default=None, help="also write the medians here")
    p.add_argument("--scaling", action="store_true",
                   help="only the team-size scaling, every size interleaved in each repetition "
                        "(default 9 repetitions)")
    p.add_argument("--sizes", default="4,16,64",
                   help="team sizes of --scaling (the ratios: largest / smallest); the 1- and "
                        "2-follower teams that measure the leader's share always run too")
    p.add_argument("--duration", type=float, default=0.5, help="simulated s per --scaling run")
    args = p.parse_args(argv)
    info = machine()
    print("machine: " + ", ".join(f"{k} {v}" for k, v in info.items()), flush=True)
    import os

    if args.scaling:
        sizes = tuple(sorted(int(x) for x in args.sizes.split(",")))
        if len(sizes) < 2 or sizes[0] < 1:
            p.error(f"--sizes needs two or more positive team sizes, got {args.sizes!r}")
        if not args.duration > 0:
            p.error(f"--duration must be positive, got {args.duration}")
        rows = scaling(sizes, args.integrators.split(","), args.reps or 9, args.duration)
        print(f"load average at the end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
        print()
        print(scaling_report(rows))
        if args.json:
            args.json.write_text(json.dumps({"machine": info, "scaling": rows}, indent=1))
        return 0
    reps = args.reps or (2 if args.quick else 5)
    wanted = {s.strip() for s in args.only.split(",") if s.strip()}
    results = []
    for label, exp, refs in cases(args.quick):
        if wanted and label not in wanted:
            continue
        for integ in args.integrators.split(","):
            r = bench_case(label, exp, integ, refs, reps, args.quick)
            results.append(r)
            print(f"  {label:12s} {integ:5s} {r['engine']} {r['fast']:.2f} µs/arm-step "
                  f"(loop {r['loop']:.2f}), "
                  f"Python fast {r['python']:.2f}, "
                  f"fast/bare {r['ratio_bare']:.2f}, fast/native {r['ratio_native']:.2f}, "
                  f"×loop {_f(r['speedup_loop'])}", flush=True)
    print(f"load average at the end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print()
    print(report(results))
    if args.json:
        args.json.write_text(json.dumps({"machine": info, "results": results}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
