"""Team size and recording memory are bounded before anything is allocated (issue 16, item 4).

A topology of 10¹² followers is refused by the follower limit before any n-sized
array exists; a run whose recording would not fit in memory is refused by
``mrms config check`` and by every run before the buffers are allocated, with
the estimate and the memory there is. Through the CLI: exit status 2 and one
line on stderr in a capped address space (``RLIMIT_AS``), which the same run
with the memory budget raised exceeds.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mrms import limits
from mrms.errors import ConfigError, TopologyError
from mrms.results import ARRAY_KEYS
from mrms.scenarios.build import build_simulator
from mrms.scenarios.toml_io import load_experiment_text
from mrms.team.topology import Topology
from tests.adversarial._cli import GiB, one_line_exit_2, run_mrms

CAP = 1 * GiB  # `mrms config check paper-case1` needs about 0.6 GiB of address space


def _toml(topology: str, *, duration: float = 0.05, dt: float = 0.001,
          record_every: int = 1) -> str:
    return (f'name = "m"\narms = ["paper-2link"]\ntopology = {topology}\n'
            '[controller]\nname = "pd"\n[trajectory]\nkind = "paper"\n'
            f"[sim]\nduration = {duration}\ndt = {dt}\nrecord_every = {record_every}\n")


#: 64 followers, 4e7 steps recorded at every step: about 214 GiB of recording.
HUGE_RECORDING = _toml('{generator = "chain", n = 64}', duration=4000, dt=1e-4)


def _cli(tmp_path: Path, *args: str, env: dict | None = None, cap: int = CAP):
    return run_mrms(*args, cap=cap, cwd=tmp_path, env=env)


@pytest.mark.parametrize(("maker", "pattern"), [
    (lambda: Topology.chain(10**12), r"topology\.n \(number of followers\): 1000000000000 "
     r"followers, more than the limit of 4096 \(MRMS_MAX_FOLLOWERS\); if this is intended, "
     r"raise it: MRMS_MAX_FOLLOWERS=1000000000000"),
    (lambda: Topology.ring(5000), r"5000 followers, more than the limit of 4096"),
    (lambda: Topology.from_edges([(0, 1), (1, 10**12)]),
     r"n_followers \(inferred from the largest node index\): 1000000000000 followers"),
    (lambda: Topology.from_dict({"n_followers": 10**9, "edges": [[0, 1]]}),
     r"topology\.n_followers: 1000000000 followers"),
])
def test_team_sizes_beyond_the_limit_are_refused_before_building(maker, pattern) -> None:
    with pytest.raises(TopologyError, match=pattern):
        maker()


def test_the_follower_limit_can_be_raised() -> None:
    with limits.override(followers=8):
        with pytest.raises(TopologyError, match=r"9 followers, more than the limit of 8"):
            Topology.chain(9)
    assert Topology.chain(4097 - 1).n_followers == 4096


def test_unreachable_followers_are_listed_in_a_bounded_message() -> None:
    edges = [(0, 1)] + [(i + 1, i) for i in range(3, 4000)]
    with pytest.raises(TopologyError) as info:
        Topology.from_edges(edges, n_followers=4000)
    msg = str(info.value)
    listed = ", ".join(str(k) for k in range(2, 22))
    assert msg.startswith(f"followers [{listed}, ...] (3999 in all) cannot be reached from "
                          "the leader")
    assert len(msg) < 400


def test_recording_estimate_is_the_bytes_a_run_records() -> None:
    """Independent count: the estimate equals the bytes of the recorded arrays of a run."""
    exp = load_experiment_text(_toml('{generator = "ring", n = 3}', duration=0.05,
                                     record_every=3))
    sim = build_simulator(exp, progress=False)
    need = sim.memory_needed()
    result = sim.run()
    recorded = sum(getattr(result, k).nbytes for k in ARRAY_KEYS if k not in ("H", "b"))
    assert need["recording"] == recorded
    assert need["samples"] == result.t.size == 50 // 3 + 2


def test_a_run_beyond_the_memory_budget_is_refused_before_allocating(monkeypatch) -> None:
    monkeypatch.setenv("MRMS_MAX_MEMORY", "1GiB")
    sim = build_simulator(load_experiment_text(HUGE_RECORDING), progress=False)
    pattern = (r"run: the run's recording \(40000001 samples of 65 arms x 2 joints\) needs "
               r"about 214 GiB of memory, more than the 1 GiB there is \(the budget "
               r"MRMS_MAX_MEMORY\); record fewer samples \(a larger sim\.record_every or a "
               r"shorter sim\.duration\) or fewer followers")
    with pytest.raises(ConfigError, match=pattern):
        sim.run()


def test_a_settings_derivation_beyond_the_budget_is_refused_before_it_runs(monkeypatch) -> None:
    """2048 followers with pd gains left to the derivation: its (3n+1)^2 = 6145^2 matrix
    exponential is refused when the simulator is built, before the derivation runs (it
    is made to fail if entered); with kp and kv given nothing is derived and it builds."""
    from mrms.control import tuning
    from mrms.sim.simulator import setup_bytes

    def entered(*args, **kwargs):
        raise AssertionError("the derivation ran")

    monkeypatch.setattr(tuning, "resolve_config", entered)
    monkeypatch.setenv("MRMS_MAX_MEMORY", "1GiB")
    team = _toml('{generator = "chain", n = 2048}', duration=0.01)
    need = limits.format_bytes(setup_bytes(2048, 2))
    assert setup_bytes(2048, 2) > 12 * 8 * 6145**2
    pattern = (r"controller: the settings derivation of PDController for 2048 followers x 2 "
               r"joints \(its \(3n\+1\)\^2 = 6145\^2 matrix exponential\) needs about "
               + need.replace(".", r"\.") + r" of memory, more than the 1 GiB there is")
    with pytest.raises(ConfigError, match=pattern):
        build_simulator(load_experiment_text(team), progress=False)
    given = team.replace('name = "pd"', 'name = "pd"\nkp = 4.0\nkv = 4.0')
    sim = build_simulator(load_experiment_text(given), progress=False)
    assert not sim.controller.derives_settings()


@pytest.mark.parametrize("command", ["config-check", "run"])
def test_cli_refuses_in_one_line_within_the_cap(tmp_path: Path, command: str) -> None:
    (tmp_path / "huge.toml").write_text(HUGE_RECORDING)
    argv = ["config", "check", "huge.toml"] if command == "config-check" else \
        ["run", "huge.toml", "--out", "out", "--quiet"]
    line = one_line_exit_2(_cli(tmp_path, *argv))
    # no budget set: the headroom of the 1 GiB address space is what there is
    assert "the run's recording (40000001 samples of 65 arms x 2 joints) needs about 214 GiB" \
        in line and "(available memory; MRMS_MAX_MEMORY sets a budget)" in line
    assert not (tmp_path / "out").exists()


def test_cli_refuses_a_huge_team_within_the_cap(tmp_path: Path) -> None:
    (tmp_path / "team.toml").write_text(_toml('{generator = "chain", n = 1000000000000}'))
    line = one_line_exit_2(_cli(tmp_path, "config", "check", "team.toml"))
    assert "team.toml: topology.n (number of followers): 1000000000000 followers" in line


def test_the_cap_is_what_the_memory_check_protects(tmp_path: Path) -> None:
    """Positive control: with the budget raised past the estimate, the same run fails in the
    capped address space (its buffers do not fit), while config check reports what it needs."""
    (tmp_path / "huge.toml").write_text(HUGE_RECORDING)
    raised = {"MRMS_MAX_MEMORY": "300GiB"}
    proc = _cli(tmp_path, "run", "huge.toml", "--quiet", env=raised)
    assert proc.returncode != 0 and "needs about" not in proc.stderr
    ok = _cli(tmp_path, "config", "check", "huge.toml", env=raised)
    assert ok.returncode == 0, ok.stderr
    assert "memory: about 214 GiB (40000001 recorded samples), 300 GiB there (the budget " \
           "MRMS_MAX_MEMORY)" in ok.stdout


def _save_in_2_gib(target: Path, how: str) -> subprocess.CompletedProcess:
    script = f"""
import io, resource
import numpy as np
from mrms.results import ARRAY_KEYS, Result
resource.setrlimit(resource.RLIMIT_AS, (2 * {GiB}, 2 * {GiB}))
T, n, m = 880_000, 3, 7  # 8 * T * (1 + 3*28 + 2*21 + 3*7 + 3 + 1) bytes = 1.0 GiB
r = Result(t=np.arange(T, dtype=float), q=np.ones((T, n + 1, m)), dq=np.ones((T, n + 1, m)),
           tau=np.ones((T, n + 1, m)), e_p=np.ones((T, n, m)), e_v=np.ones((T, n, m)),
           H=np.eye(n), b=np.ones(n), q_desired=np.ones((T, m)), leader_acc=np.ones((T, m)),
           leader_acc_est=np.ones((T, m)), theta_f_norm=np.ones((T, n)),
           theta_l_norm=np.ones(T))
if {how!r} == "buffer":  # what Result.save did before it streamed
    r.summary()
    buf = io.BytesIO()
    np.savez(buf, **{{k: getattr(r, k) for k in ARRAY_KEYS}})
else:
    r.save({str(target)!r})
print("saved")
"""
    return subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=600)


def test_saving_does_not_copy_the_recording(tmp_path: Path) -> None:
    """A 1.0 GiB result saves in a 2 GiB address space: the save streams the arrays into
    the file. Positive control: saving through an in-memory buffer runs out of memory."""
    proc = _save_in_2_gib(tmp_path / "run", "save")
    assert proc.returncode == 0 and "saved" in proc.stdout, proc.stderr[-2000:]
    assert (tmp_path / "run" / "summary.json").is_file()
    assert np.load(tmp_path / "run" / "result.npz")["t"][-1] == 879_999.0
    buffered = _save_in_2_gib(tmp_path / "other", "buffer")
    assert buffered.returncode != 0 and "MemoryError" in buffered.stderr


# ------------------------------------------- the estimate against what a run takes
GROWTH = """
import gc, sys
from mrms._memory import _status_kib
from mrms.scenarios import get_scenario
from mrms.scenarios.build import build_simulator
from mrms.scenarios.experiment import Experiment

def reset_peak():
    with open("/proc/self/clear_refs", "w") as fh:
        fh.write("5")

exp = get_scenario(sys.argv[1]).with_overrides(["sim.duration=0.2"])
if int(sys.argv[2]):
    d = exp.to_dict()
    d["topology"] = {"generator": "chain", "n": int(sys.argv[2])}
    exp = Experiment.from_dict(d)
# imports, first-use caches and the arm models' loading out of the way
build_simulator(get_scenario(sys.argv[1]).with_overrides(["sim.duration=0.01"]),
                progress=False).run()
gc.collect()
reset_peak()
before = _status_kib("VmRSS")
sim = build_simulator(exp, progress=False)   # the team, the law's settings derivation
result = sim.run()
peak = _status_kib("VmHWM") - before
need = sim.memory_needed()
print(peak, " ".join(f"{k}={v}" for k, v in need.items()))
"""


@pytest.mark.parametrize(("scenario", "n"), [("panda9", 0), ("panda9", 64), ("kinova5", 0)])
def test_the_estimate_follows_the_memory_a_run_takes(scenario: str, n: int) -> None:
    """The estimate is within a factor 3 (either way) of the peak RSS growth from before
    the simulator is built (team, the law's settings derivation) through its run, and the
    controller, the derivation and the arms' Pinocchio data carry it.

    Measured (MALLOC_MMAP_THRESHOLD_ fixed, so freed arrays leave RSS; without it the
    same 64-Panda run grew 28 or 52 MiB): see docs/reliability.md for the numbers.
    """
    proc = subprocess.run([sys.executable, "-c", GROWTH, scenario, str(n)], capture_output=True,
                          text=True, timeout=600,
                          env={**os.environ, "MALLOC_MMAP_THRESHOLD_": "131072",
                               "MRMS_THREADS": "1", "MPLBACKEND": "Agg"})
    assert proc.returncode == 0, proc.stderr[-2000:]
    growth, *parts = proc.stdout.split()
    need = {k: int(v) for k, v in (p.split("=") for p in parts)}
    assert 1 / 3 <= need["total"] / int(growth) <= 3, (growth, need)
    # what the estimate counted before (recording, topology) is a small part of it
    assert need["recording"] + need["topology"] < 0.1 * int(growth)
    assert need["controller"] > 0 and need["setup"] > 0 and need["arms"] > 0


def test_network_estimate_counts_buffers_results_and_rings() -> None:
    """The network part of the estimate is the bytes of the recorder's buffers, the
    result's ``net_*`` copies, the runtime's history rings and its incidence matrix."""
    from mrms.sim._netrecord import NetworkRecorder

    exp = load_experiment_text(_toml("{preset = \"paper5\"}", duration=0.1, record_every=3)
                               + "[network]\nloss = 0.1\n[network.delay]\nkind = \"constant\"\n"
                               "value = 0.01\n")
    sim = build_simulator(exp, progress=False)
    need = sim.memory_needed()
    result = sim.run()
    team = sim.team
    net = sim._network_runtime()
    rec = NetworkRecorder(result.t.size, net.E, team.n_followers, team.nv)
    measured = (sum(a.nbytes for a in (rec.held_time, rec.counters, rec.broadcasts, rec.e))
                + sum(a.nbytes for a in result.network.values())
                + sum(a.nbytes for a in (net.ring, net.ring_t3, net.ring_sent, net._inc)))
    assert net.R == 10 + 3                       # 0.01 s of delay at dt = 1 ms, plus 3
    assert need["network"] == measured
    # the rings are capped at the run's steps (issue-18, d1edf2a): a 1 s delay in 0.1 s
    long = load_experiment_text(_toml("{preset = \"paper5\"}", duration=0.1, record_every=3)
                                + "[network.delay]\nkind = \"constant\"\nvalue = 1.0\n")
    sim = build_simulator(long, progress=False)
    assert sim._network_runtime().R == 100 + 3
    ring = 103 * 5 * (8 * (2 + 4) + 1)
    assert sim.memory_needed()["network"] - ring == need["network"] - 13 * 5 * (8 * 6 + 1)
