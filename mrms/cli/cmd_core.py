"""Core commands: ``robots``, ``inspect``, ``run``, ``scenarios``."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from mrms.cli._arm_options import add_arm_options, arm_kwargs

ORDER = 0


def _json_safe(obj: Any) -> Any:
    """``obj`` with non-finite floats as the strings ``"inf"``, ``"-inf"``, ``"nan"``.

    Strict JSON has no Infinity/NaN; unbounded joint limits are common.
    """
    if isinstance(obj, float) and not math.isfinite(obj):
        return "nan" if math.isnan(obj) else ("inf" if obj > 0 else "-inf")
    if isinstance(obj, dict):
        return {k: _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_safe(v) for v in obj]
    return obj


def _print_json(obj: Any) -> None:
    print(json.dumps(_json_safe(obj), indent=2, allow_nan=False))


def _cmd_robots(args: argparse.Namespace) -> int:
    from mrms.robots.loader import load_arm
    from mrms.robots.registry import ARM_SPECS

    rows = []
    for name, spec in ARM_SPECS.items():
        arm = load_arm(name)
        rows.append({"name": name, "nq": arm.nq, "nv": arm.nv, "source": spec.source,
                     "urdf": spec.urdf, "description": spec.description})
    rows.append({"name": "chain-N", "nq": "N", "nv": "N", "source": "generated", "urdf": "",
                 "description": "spatial N-link arm, N = 1..64 (chain-N-planar: planar)"})
    if args.json:
        _print_json(rows)
        return 0
    print(f"{'name':<16} {'nq':>3} {'nv':>3}  {'source':<19} description")
    for r in rows:
        print(f"{r['name']:<16} {r['nq']!s:>3} {r['nv']!s:>3}  {r['source']:<19} "
              f"{r['description']}")
    return 0


def _arm_report(arm: Any) -> dict[str, Any]:
    import numpy as np

    model = arm.model
    links = []
    for i in range(1, model.njoints):
        links.append({"body_of_joint": model.names[i], "mass_kg": float(model.inertias[i].mass)})
    return {
        "name": arm.name,
        "source": arm.source,
        "nq": arm.nq,
        "nv": arm.nv,
        "gravity_m_s2": float(np.linalg.norm(model.gravity.linear)),
        "joints": [
            {"name": j.name, "type": j.kind, "lower": j.lower, "upper": j.upper,
             "velocity_limit": j.velocity_limit, "effort_limit": j.effort_limit}
            for j in arm.joints
        ],
        "link_masses": links,
        "total_mass_kg": arm.total_mass,
        "home": arm.s_home.tolist(),
        "home_source": arm.home_source,
        "end_effector_frame": arm.ee_frame,
        "findings": [
            {"severity": f.severity, "code": f.code, "element": f.element, "message": f.message}
            for f in arm.findings
        ],
    }


def _cmd_inspect(args: argparse.Namespace) -> int:
    from mrms.robots.loader import load_arm

    arm = load_arm(args.arm, geometry=args.meshes, **arm_kwargs(args))
    rep = _arm_report(arm)
    if args.json:
        _print_json(rep)
        return 0
    print(f"{rep['name']}  ({rep['source']})")
    print(f"nq = {rep['nq']}, nv = {rep['nv']}, gravity = {rep['gravity_m_s2']:.4g} m/s², "
          f"total mass = {rep['total_mass_kg']:.4g} kg")
    print(f"home ({rep['home_source']}): {[round(x, 4) for x in rep['home']]}")
    print(f"end-effector frame: {rep['end_effector_frame']}")
    print("joints:")
    print(f"  {'name':<28} {'type':<11} {'lower':>9} {'upper':>9} {'vel':>8} {'effort':>8}")
    for j in rep["joints"]:
        print(f"  {j['name']:<28} {j['type']:<11} {j['lower']:>9.4g} {j['upper']:>9.4g} "
              f"{j['velocity_limit']:>8.4g} {j['effort_limit']:>8.4g}")
    print("link masses (bodies moved by each joint, fixed children lumped):")
    for link in rep["link_masses"]:
        print(f"  {link['body_of_joint']:<28} {link['mass_kg']:.6g} kg")
    print(f"validation findings: {len(rep['findings']) or 'none'}")
    for f in rep["findings"]:
        print(f"  [{f['severity']}] {f['code']}: {f['message']}")
    return 0


def _load_experiment(target: str) -> Any:
    from mrms.scenarios.builtin import SCENARIOS, get_scenario
    from mrms.scenarios.from_result import experiment_from_result, is_run_path

    if target in SCENARIOS:
        return get_scenario(target)
    if is_run_path(target):  # a saved run: the experiment that made it
        return experiment_from_result(target)
    path = Path(target)
    if path.suffix == ".toml" or path.is_file():
        from mrms.scenarios.toml_io import load_experiment_file

        return load_experiment_file(path)
    return get_scenario(target)


def _check_rerun(target: str) -> None:
    """A saved run re-runs only on the files it read (descriptions, SRDFs, estimate meshes)."""
    from mrms.scenarios.from_result import is_run_path

    if not is_run_path(target):
        return
    from mrms.results.provenance import check_run_sources
    from mrms.results.result import Result

    check_run_sources(Result.load(target).metadata, hint=(
        f"; `mrms run {target}` re-runs the run on the files it read; to run it on the files "
        f"as they are now: mrms config show {target} > exp.toml && mrms run exp.toml"))


def experiment_inputs(target: str, exp: Any) -> list[Path]:
    """Files a run reads: the experiment file (or saved run) and the arm files it names."""
    from mrms.results._outputs import run_files

    paths = run_files(target) if Path(target).is_dir() else [Path(target)]
    paths += [Path(a) for a in getattr(exp, "arms", ()) if isinstance(a, str)]
    return [p for p in paths if p.is_file()]


def _save_run(result: Any, args: argparse.Namespace, inputs: list[Path]) -> Path:
    """Save ``result`` into ``--out`` as one unit (the policy of mrms.results._outputs)."""
    from mrms.results._outputs import RUN_MARKERS, write_output_dir

    with write_output_dir(args.out, overwrite=args.overwrite, markers=RUN_MARKERS,
                          inputs=inputs, what="run") as tmp:
        result.save(tmp)
    return Path(args.out)


def _run_streamed(sim: Any, args: argparse.Namespace, inputs: list[Path]
                  ) -> tuple[Any, dict[str, Any]]:
    """Run streaming into the temporary folder that becomes ``--out`` (as one unit)."""
    from mrms.errors import SimulationDiverged
    from mrms.results._outputs import RUN_MARKERS, write_output_dir

    diverged = None
    with write_output_dir(args.out, overwrite=args.overwrite, markers=RUN_MARKERS,
                          inputs=inputs, what="run") as tmp:
        sim.stream_to = tmp
        try:
            result = sim.run()
        except SimulationDiverged as exc:
            if exc.result is None:
                raise
            diverged, result = exc, exc.result
        result.save(tmp)  # summary.json beside the streamed result.npz (not written again)
        summary = json.loads((tmp / "summary.json").read_text(encoding="utf-8"))
    if diverged is not None:
        print(f"partial result (flagged diverged) written to {args.out}", file=sys.stderr)
        raise diverged
    return result, summary


def _cmd_run(args: argparse.Namespace) -> int:
    from mrms.errors import SimulationDiverged
    from mrms.results._outputs import RUN_MARKERS, check_output_dir
    from mrms.scenarios.build import build_simulator

    exp = _load_experiment(args.scenario)
    _check_rerun(args.scenario)
    inputs = experiment_inputs(args.scenario, exp)
    if args.stream and not args.out:
        from mrms.errors import ConfigError

        raise ConfigError("--stream writes the recording into the run folder: give --out DIR")
    if args.out:  # before the run: a long run is not wasted on a target it may not write
        check_output_dir(args.out, overwrite=args.overwrite, markers=RUN_MARKERS,
                         inputs=inputs, what="run")
    overrides = list(args.set or [])
    if args.duration is not None:
        overrides.append(f"sim.duration={args.duration}")
    if args.dt is not None:
        overrides.append(f"sim.dt={args.dt}")
    if overrides:
        exp = exp.with_overrides(overrides)
    sim = build_simulator(exp, progress=None if not args.quiet else False)
    view = None
    if args.view:  # live Meshcat view: sets sim.observer (see mrms/cli/cmd_replay.py)
        from mrms.cli.cmd_replay import start_live_view

        view = start_live_view(sim, args)
    out = Path(args.out) if args.out else None
    _print_header(sim, exp.name)  # before the progress bar (which counts simulated seconds)
    if args.stream:
        result, summary = _run_streamed(sim, args, inputs)
    else:
        try:
            result = sim.run()
        except SimulationDiverged as exc:
            if out is not None and exc.result is not None:
                _save_run(exc.result, args, inputs)
                print(f"partial result (flagged diverged) written to {out}", file=sys.stderr)
            raise
        summary = result.summary()
        if out is not None:
            _save_run(result, args, inputs)
    _print_summary(summary, out)
    if view is not None:
        from mrms.cli.cmd_replay import finish_live_view

        finish_live_view(view, result)
    if not summary.get("synchronized", True):
        from mrms.cli._exit import EXIT_NOT_SYNCHRONIZED

        print(f"mrms: the team did not synchronize: "
              f"{'; '.join(summary['verdict']['reasons'])}", file=sys.stderr)
        return EXIT_NOT_SYNCHRONIZED
    return 0


def _print_header(sim: Any, name: str) -> None:
    """What is about to run, printed (and flushed) before the progress bar starts."""
    team, cfg = sim.team, sim.sim
    print(f"scenario {name}: controller {sim.controller.name}, {team.n_followers} followers, "
          f"{team.nv} joints, {cfg.duration:.3g} s at dt = {cfg.dt} s ({cfg.integrator})",
          flush=True)


def _print_summary(s: dict[str, Any], out: Path | None) -> None:
    if s.get("learning_rate_reading"):
        print(f"  learning rate: {s['learning_rate_reading']}")
    print(f"  ‖𝔼‖ over the second half: RMS {_num(s['sync_error_rms_window'])}, "
          f"max {_num(s['sync_error_max_window'])}, L2 {_num(s['sync_error_l2_window'])}")
    for key, why in (s.get("null_reasons") or {}).items():
        if key.startswith("sync_error_rms_window"):
            print(f"  (no value: {why})")
    net = s.get("network")
    if isinstance(net, dict) and "messages_per_s" in net:
        print(f"  network: {_num(net['messages_per_s'])} messages/s "
              f"({_num(net['broadcasts_per_s'])} broadcasts/s), lost {_pct(net['lost_fraction'])}, "
              f"delay mean {_ms(net['delay_mean_s'])} max {_ms(net['delay_max_s'])}, "
              f"age of what the law used mean {_ms(net['age_mean_s'])} max {_ms(net['age_max_s'])}")
        for w in net.get("warnings") or []:
            print(f"  network warning: {w}")
    print(f"  wall time {s['wall_time_s']:.2f} s, diverged: {s['diverged']}")
    _print_performance(s.get("performance"))
    _print_limits(s.get("limits"))
    rel = s.get("leader_acc_rel_error_window")
    if rel and any(x is not None for x in rel):
        unb = s.get("leader_acc_rel_error_window_unbiased") or [None] * len(rel)
        print("  leader-acceleration estimate, relative error per joint (second half): "
              + ", ".join("—" if x is None else f"{x:.3g}" for x in rel)
              + "; without the offset shared with the compensators: "
              + ", ".join("—" if x is None else f"{x:.3g}" for x in unb))
    verdict = s.get("verdict")
    if verdict is not None:
        if s["synchronized"]:
            print(f"  synchronized: yes (windowed RMS ‖𝔼‖ {verdict['rms']:.3g} <= tolerance "
                  f"{verdict['tolerance']:.3g} rad, within the limits)")
        else:
            print("  synchronized: NO — " + "; ".join(verdict["reasons"]))
        for w in verdict.get("warnings", []):
            print(f"  warning: {w}")
    if out is not None:
        print(f"  wrote {out / 'result.npz'} and {out / 'summary.json'}")
    else:
        print("  nothing was saved: add --out DIR to write result.npz and summary.json "
              "(then mrms plot DIR, mrms replay DIR)")


def _print_performance(perf: dict[str, Any] | None) -> None:
    """The literature's metrics: one line for the team, one table row per follower."""
    if not perf:
        return

    def cell(x: Any, width: int) -> str:
        return f"{'never' if x is None else f'{x:.4g}':>{width}}"

    team = perf["team"]
    settled = ("the team never settled" if team["settling_time"] is None else
               f"the team from {team['settling_time']:.3g} s, RMS after "
               f"{_num(team['rms_after_settling'])}")
    print(f"  settling into ε = {perf['band']:.3g}: {settled}; torque peak "
          f"{_num(team['torque_peak'])} N·m, RMS {_num(team['torque_rms'])} N·m, "
          f"∫‖τ‖²dt {_num(team['control_energy'])} N²m²s")
    cols = (("follower", 8), ("RMS 2nd half", 12), ("max 2nd half", 12), ("settled [s]", 11),
            ("RMS after", 10), ("peak |τ|", 10), ("RMS ‖τ‖", 10), ("∫‖τ‖²dt", 10))
    print("  " + " ".join(f"{name:>{w}}" for name, w in cols))
    for f in perf["followers"]:
        values = (f["rms_window"], f["max_window"], f["settling_time"],
                  f["rms_after_settling"], f["torque_peak"], f["torque_rms"],
                  f["control_energy"])
        print("  " + f"{f['follower']:>8} " + " ".join(
            cell(v, w) for v, (_, w) in zip(values, cols[1:], strict=True)))


def _num(x: Any) -> str:
    """A metric for the terminal; ``n/a`` for a null one (its reason is printed apart)."""
    return "n/a" if x is None else f"{x:.4g}"


def _pct(x: Any) -> str:
    return "n/a" if x is None else f"{100 * x:.3g} %"


def _ms(x: Any) -> str:
    return "n/a" if x is None else f"{1000 * x:.4g} ms"


def _print_limits(rep: dict[str, Any] | None) -> None:
    """One line per limit kind: the worst peak ratio and where."""
    if not rep:
        return

    def worst(part: dict[str, Any], unit: str = "×") -> str:
        w = part.get("worst")
        if not w:
            return "no limits given"
        return f"{w['value']:.3g}{unit} (follower {w['follower']}, {w['joint']})"

    mode = rep["torque_limits"]
    sat = "saturated at the limits" if rep["saturated"] else f"torque_limits = {mode!r}"
    print(f"  peak |τ|/effort limit {worst(rep['effort'])} [{sat}]; peak |q̇|/velocity limit "
          f"{worst(rep['velocity'])}; beyond position limits "
          f"{worst(rep['position'], ' rad') if rep['position']['exceeded'] else 'never'}")


def _cmd_scenarios(args: argparse.Namespace) -> int:
    from mrms.scenarios.builtin import SCENARIOS

    for name, exp in SCENARIOS.items():
        print(f"{name:<18} {exp.description}")
    return 0


def register(sub: Any) -> None:
    """Add this module's subcommands to the ``mrms`` parser."""
    r = sub.add_parser("robots", help="list the built-in arms")
    r.add_argument("--json", action="store_true", help="machine-readable output")
    r.set_defaults(func=_cmd_robots)

    i = sub.add_parser("inspect", help="joints, masses and validation findings of an arm")
    i.add_argument("arm", help="built-in name, chain-N, or a URDF, xacro or MJCF path")
    add_arm_options(i)
    i.add_argument("--meshes", action="store_true", help="also load and check the meshes")
    i.add_argument("--json", action="store_true", help="machine-readable output")
    i.set_defaults(func=_cmd_inspect)

    run = sub.add_parser("run", help="run a scenario or experiment file")
    run.add_argument("scenario",
                     help="built-in scenario name (see `mrms scenarios`) or a .toml file")
    run.add_argument("--out", help="folder for result.npz and summary.json, written as one unit")
    run.add_argument("--overwrite", action="store_true",
                     help="replace an existing run folder --out (everything in it goes: the old "
                     "plots/, replay.html, ...)")
    run.add_argument("--stream", action="store_true",
                     help="write the recording into --out in bounded chunks as the run goes "
                     "(MRMS_MAX_STREAM_CHUNK bytes in memory), for runs whose recording does "
                     "not fit in memory")
    run.add_argument("--duration", type=float, help="simulated time [s]")
    run.add_argument("--dt", type=float, help="integration step [s]")
    run.add_argument("--set", action="append", metavar="KEY=VALUE",
                     help="override a setting, e.g. controller.kp=3 or controller=oracle")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.add_argument("--view", action="store_true",
                     help="watch the run live in the browser (Meshcat on 127.0.0.1)")
    run.add_argument("--view-host", default="127.0.0.1", help="interface for --view")
    run.add_argument("--view-port", type=int, help="web port for --view (default: free from 7000)")
    run.set_defaults(func=_cmd_run)

    s = sub.add_parser("scenarios", help="list the built-in scenarios")
    s.set_defaults(func=_cmd_scenarios)
