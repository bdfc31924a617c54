"""Where the compiled loop's time per arm-step goes as the team grows: counted, not timed.

Run ``python benchmarks/native_profile.py [--sizes 4,64] [--integrator rk4]
[--functions K]`` (needs Valgrind: ``apt-get install valgrind``; about 5-10 min under
load, Valgrind runs the loop ~50x slower).

For each ``panda xN`` team of ``benchmarks/bench_sim.py`` it runs one short simulation
under Valgrind's ``callgrind`` with collection switched on only inside the compiled
loop (``Engine.run``, the C++ call that integrates a chunk of steps) and a simulated
cache of the machine's L2 size, and prints per arm-step (steps x (followers + leader)):

* **instr** -- instructions executed (deterministic: independent of the load);
* **D1 miss** -- first-level data cache misses (32 KiB, 8-way);
* **L2 miss** -- misses of the simulated last level (``--l2`` bytes, 8-way, 64 B lines,
  default 512 KiB: this machine's L2 per core); a team whose working set per step
  overflows it pays these as L3 accesses;
* **per step** (when ``--sizes`` holds 1 and 2) -- instructions per step ``I(n)``, the
  leader's and the step's fixed share ``C0 = 2 I(1) − I(2)`` and the per-follower
  figure with it subtracted, ``(I(n) − C0) / n`` (the measures of
  ``bench_sim.py --scaling``, here counted);
* **heap calls** -- calls to ``malloc``/``calloc``/``realloc``/``memalign``/
  ``posix_memalign``/``aligned_alloc``/``free``/``operator new``/``delete`` made inside
  the loop, over the whole run (0: the loop allocates nothing per step).
* **by function** (``--functions K``) -- instructions per arm-step by function (self
  cost, from ``callgrind_annotate``) for the smallest and the largest team, the K largest
  changes: where a follower's extra work in a large team is spent.

The ratios of the largest team to the smallest are printed last. Valgrind's cache
model is a simulation (two levels, LRU, no prefetcher): it says how much the working
set overflows, not how many nanoseconds that costs; ``bench_sim.py --scaling`` times it.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent

CHILD = """
import sys
sys.path.insert(0, {here!r})
from bench_sim import panda_team, _with_sim
from mrms.scenarios.build import build_simulator
sim = build_simulator(_with_sim(panda_team({n}), {duration}, {integ!r}), progress=False)
sim.run()
print("STEPS", sim.sim.n_steps, sim.engine)
"""

HEAP = re.compile(r"^(malloc|calloc|realloc|free|memalign|posix_memalign|aligned_alloc|"
                  r"_mid_memalign.*|_int_.*|operator new.*|operator delete.*)$")


def _base(name: str) -> str:
    return name.split(" [")[0].split("'")[0].split(":")[-1]


def parse(path: Path) -> tuple[dict[str, int], int]:
    """Totals by event name, and the heap calls made from outside the allocator itself."""
    names: dict[str, str] = {}
    events: list[str] = []
    totals: list[int] = []
    heap = 0
    current = target = ""
    for line in path.read_text(errors="replace").splitlines():
        if line.startswith("events:"):
            events = line.split()[1:]
        elif line.startswith(("summary:", "totals:")):
            totals = [int(x) for x in line.split()[1:]]
        elif line.startswith(("fn=", "cfn=")):
            m = re.match(r"c?fn=\((\d+)\)(?: (.*))?", line)
            if m:
                if m.group(2):
                    names[m.group(1)] = m.group(2)
                name = _base(names.get(m.group(1), ""))
                if line.startswith("fn="):
                    current = name
                else:
                    target = name
        elif line.startswith("calls=") and target:
            if HEAP.match(target) and not HEAP.match(current):
                heap += int(line.split()[0].split("=")[1])
            target = ""
    return dict(zip(events, totals, strict=False)), heap


def functions(path: Path, arm_steps: int) -> dict[str, float]:
    """Instructions per arm-step by function (self cost, ``callgrind_annotate``; main()
    checks that it is installed when ``--functions`` asks for it)."""
    if shutil.which("callgrind_annotate") is None:
        return {}
    text = subprocess.run(["callgrind_annotate", "--threshold=100", "--auto=no", str(path)],
                          capture_output=True, text=True, check=False).stdout
    costs: dict[str, float] = {}
    for line in text.splitlines():
        m = re.match(r"\s*([\d,]+) \([\s\d.]+%\)\s+(\S.*?):(.+?)(?: \[.*\])?$", line)
        if m and "PROGRAM TOTALS" not in line and "=>" not in line:
            name = m.group(3).replace("(anonymous namespace)::", "").split("(")[0].strip()
            costs[name] = costs.get(name, 0.0) + int(m.group(1).replace(",", "")) / arm_steps
    return costs


def profile(n: int, integ: str, duration: float, l2: int, workdir: Path) -> dict[str, float]:
    """Counts per arm-step of one ``panda x<n>`` run (see the module docstring)."""
    out = workdir / f"callgrind.{n}.out"
    code = CHILD.format(here=str(HERE), n=n, duration=duration, integ=integ)
    cmd = ["valgrind", "--tool=callgrind", "--toggle-collect=*Engine_run*", "--cache-sim=yes",
           f"--LL={l2},8,64", f"--callgrind-out-file={out}", sys.executable, "-c", code]
    env = {**os.environ, "MPLBACKEND": "Agg"}
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, check=False)
    m = re.search(r"STEPS (\d+) (\w+)", proc.stdout)
    if proc.returncode != 0 or m is None:
        raise SystemExit(f"valgrind run of n={n} failed (exit {proc.returncode}):\n"
                         f"{proc.stderr[-2000:]}")
    if m.group(2) != "compiled":
        raise SystemExit(f"n={n} ran the {m.group(2)} loop, not the compiled one "
                         "(build the extension: pip install -e .)")
    tot, heap = parse(out)
    arm_steps = int(m.group(1)) * (n + 1)
    return {"n": n, "functions": functions(out, arm_steps), "instr": tot["Ir"] / arm_steps,
            "step_instr": tot["Ir"] / int(m.group(1)),
            "d1": (tot.get("D1mr", 0) + tot.get("D1mw", 0)) / arm_steps,
            "l2": (tot.get("DLmr", 0) + tot.get("DLmw", 0) + tot.get("ILmr", 0)) / arm_steps,
            "heap": heap, "arm_steps": arm_steps}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--sizes", default="4,64", help="follower counts (panda xN teams)")
    p.add_argument("--integrator", default="rk4", choices=("rk4", "euler"))
    p.add_argument("--duration", type=float, default=0.05, help="simulated s per run")
    p.add_argument("--l2", type=int, default=512 * 1024, help="simulated last-level bytes")
    p.add_argument("--functions", type=int, default=0, metavar="K",
                   help="also print the K functions whose instructions per arm-step change "
                        "most between the smallest and the largest team")
    args = p.parse_args(argv)
    if shutil.which("valgrind") is None:
        print("valgrind not found: apt-get install valgrind", file=sys.stderr)
        return 2
    if args.functions < 0:
        p.error(f"--functions must be 0 (off) or a count >= 1, not {args.functions}")
    if args.functions and shutil.which("callgrind_annotate") is None:
        print("--functions needs callgrind_annotate (Valgrind's): apt-get install valgrind",
              file=sys.stderr)
        return 2
    sizes = sorted(int(x) for x in args.sizes.split(","))
    if len(sizes) < 2 or sizes[0] < 1 or not args.duration > 0:
        p.error("--sizes needs two or more positive sizes and --duration a positive time")
    rows = []
    with tempfile.TemporaryDirectory(prefix="mrms-profile-") as tmp:
        for n in sizes:
            rows.append(profile(n, args.integrator, args.duration, args.l2, Path(tmp)))
            r = rows[-1]
            print(f"  n={n}: {r['instr']:.0f} instr, {r['d1']:.1f} D1 misses, {r['l2']:.1f} "
                  f"L2 misses per arm-step; {r['heap']} heap calls in the loop", flush=True)
    print()
    print(f"{args.integrator}, {args.duration:g} s at dt = 1 ms, simulated L2 "
          f"{args.l2 // 1024} KiB, per arm-step:")
    print()
    print("| followers | instr | D1 miss | L2 miss | heap calls in the loop (whole run) |")
    print("|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['n']} | {r['instr']:.0f} | {r['d1']:.1f} | {r['l2']:.1f} | {r['heap']} |")
    a, b = rows[0], rows[-1]
    print()
    print(f"n={b['n']} / n={a['n']}: instructions {b['instr'] / a['instr']:.3f}, "
          f"D1 misses {b['d1'] / max(a['d1'], 1e-9):.2f}, L2 misses "
          f"{b['l2'] / max(a['l2'], 1e-9):.1f}")
    if args.functions > 0:
        fa, fb = a["functions"], b["functions"]
        names = sorted(set(fa) | set(fb), key=lambda k: -abs(fb.get(k, 0) - fa.get(k, 0)))
        if not names:
            print("--functions: no per-function costs could be read from callgrind_annotate's "
                  "output", file=sys.stderr)
            return 1
        print()
        print(f"Instructions per arm-step by function (self cost), n={a['n']} and n={b['n']}, "
              f"the {args.functions} largest changes:")
        print()
        print(f"| function | n={a['n']} | n={b['n']} | change |")
        print("|---|---|---|---|")
        for k in names[:args.functions]:
            x, y = fa.get(k, 0.0), fb.get(k, 0.0)
            print(f"| `{k}` | {x:.0f} | {y:.0f} | {y - x:+.0f} |")
    by_n = {r["n"]: r["step_instr"] for r in rows}
    if 1 in by_n and 2 in by_n:
        # the leader's share, as bench_sim.py --scaling measures it in time: C0 = 2 I(1) − I(2)
        c0 = 2 * by_n[1] - by_n[2]
        net = {k: (i - c0) / k for k, i in by_n.items()}
        print()
        print(f"Instructions per step I(n); leader and fixed per-step work C0 = 2 I(1) − I(2) "
              f"= {c0:.0f}; per follower-step (I(n) − C0) / n:")
        print()
        print("| followers | I(n) per step | per arm-step I/(n+1) | per follower-step I/n "
              "| per follower-step, leader subtracted |")
        print("|---|---|---|---|---|")
        for k in sorted(by_n):
            print(f"| {k} | {by_n[k]:.0f} | {by_n[k] / (k + 1):.0f} | {by_n[k] / k:.0f} "
                  f"| {net[k]:.0f} |")
        lo, hi = min(k for k in by_n if k > 2) if any(k > 2 for k in by_n) else 1, max(by_n)
        print()
        print(f"n={hi} / n={lo}: per follower-step, leader subtracted "
              f"{net[hi] / net[lo]:.4f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
