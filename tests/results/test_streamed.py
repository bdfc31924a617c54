"""Recordings streamed to disk (issue 16, item 4): `Simulator(stream_to=DIR)`, `run --stream`.

A streamed run keeps one chunk of samples in memory (``MRMS_MAX_STREAM_CHUNK``),
appends full chunks to ``DIR/result.npz.partial/`` and ends with an ordinary
``DIR/result.npz`` whose arrays its :class:`Result` maps from the file. Checked
here: bit-identical arrays and the same summary as the in-memory run, for the three
loops (simple, Python fast, compiled) and chunk sizes that do and do not divide the
samples, and with a network layer its ``net_*`` arrays and ``metadata["network"]``
too; a diverged run trimmed as in memory; an interrupted run leaves no file
that looks like a result and readers say what it is; `plot`, `replay --html`,
`compare` read the result; and, in a subprocess under a memory cap, a run whose
in-memory recording exceeds the cap is refused with the number, and completes when
streamed (with a positive control: the same run in memory, budget raised, fails).
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import mrms
from mrms.cli.main import main
from mrms.control import controller_from_dict
from mrms.errors import ResultFileError, SimulationDiverged
from mrms.plant import InertialScaling
from mrms.results import ARRAY_KEYS, Result
from mrms.results.network import NETWORK_KEYS
from mrms.robots import load_arm
from mrms.sim import SimConfig, Simulator
from mrms.sim._netrecord import SOURCES
from mrms.sim._recorder import recorded_samples, sample_bytes
from mrms.team import Team, Topology
from mrms.trajectories import Sinusoid

MiB = 1024**2
#: the child imports the mrms this test imports
ROOT = str(Path(mrms.__file__).resolve().parents[1])


@pytest.fixture(scope="module")
def team() -> Team:
    return Team.build(load_arm("paper-2link"), Topology.preset("paper5"),
                      uncertainty=[InertialScaling(0.8)])


def _sim(team, *, mode="fast", compiled=None, stream_to=None, duration=0.3, every=1,
         law="neuro", **sim):
    return Simulator(team, controller_from_dict({"name": law}), Sinusoid.paper(),
                     sim=SimConfig(duration=duration, dt=1e-3, record_every=every,
                                   progress=False, **sim),
                     mode=mode, compiled=compiled, stream_to=stream_to)


def _same(a: Result, b: Result) -> None:
    for k in ARRAY_KEYS:
        x, y = getattr(a, k), getattr(b, k)
        assert x.shape == y.shape, k
        assert np.array_equal(x, y, equal_nan=True), k  # bit-identical (NaN where no estimate)


def _summary_without_clock(s: dict) -> dict:
    s = dict(s)
    s.pop("wall_time_s")
    s.pop("result_npz", None)
    return s


LOOPS = [("simple", None, "simple"), ("fast", False, "python"), ("fast", None, "compiled")]

#: delays, Bernoulli losses and a link that fails for a while: every net_* array moves
NETWORK = {"delay": {"kind": "uniform", "min": 0.001, "max": 0.004}, "loss": 0.2, "seed": 3,
           "schedule": {"failures": [{"edge": [3, 2], "at": 0.05, "until": 0.15}]}}


def _net_sim(team, network=NETWORK, **kw):
    sim = _sim(team, **kw)
    return Simulator(sim.team, sim.controller, sim.trajectory, sim=sim.sim, mode=sim.mode,
                     compiled=sim.compiled, stream_to=sim.stream_to, network=network)


def _same_network(a: Result, b: Result) -> None:
    assert list(a.network) == list(b.network) == list(NETWORK_KEYS)
    for k in NETWORK_KEYS:
        x, y = a.network[k], b.network[k]
        assert x.shape == y.shape and np.array_equal(x, y, equal_nan=True), k


@pytest.mark.parametrize(("mode", "compiled", "engine"), LOOPS)
@pytest.mark.parametrize(("chunk_samples", "every"), [(7, 1), (1, 3), (100_000, 1)])
def test_streamed_run_equals_the_in_memory_one(tmp_path, monkeypatch, team, mode, compiled,
                                               engine, chunk_samples, every):
    """7 samples per chunk (301 samples: 43 chunks), 1 (every sample flushed) with
    ``record_every = 3`` (101 samples, the last one off the grid), and one chunk."""
    n, m, nq = team.n_followers, team.nv, team.nq
    monkeypatch.setenv("MRMS_MAX_STREAM_CHUNK", str(chunk_samples * sample_bytes(n, m, nq)))
    memory = _sim(team, mode=mode, compiled=compiled, every=every)
    ref = memory.run()
    streamed = _sim(team, mode=mode, compiled=compiled, every=every, stream_to=tmp_path / "s")
    res = streamed.run()
    assert memory.engine == streamed.engine == engine
    assert ref.t.size == recorded_samples(300, every)
    _same(ref, res)
    assert isinstance(res.q, np.memmap)                      # mapped from the file, not held
    assert res.metadata["recording"] == {"streamed": True,
                                         "chunk_samples": min(chunk_samples, ref.t.size)}
    assert sorted(os.listdir(tmp_path / "s")) == ["result.npz"]  # the chunks are gone
    loaded = Result.load(tmp_path / "s")
    assert isinstance(loaded.q, np.memmap)
    _same(ref, loaded)
    # the summary from the mapped arrays (in time blocks) is the in-memory one
    assert _summary_without_clock(res.summary()) == _summary_without_clock(ref.summary())
    res.save(tmp_path / "s")                                 # adds summary.json only
    assert sorted(os.listdir(tmp_path / "s")) == ["result.npz", "summary.json"]
    _same(ref, Result.load(tmp_path / "s"))                  # the pair is one save
    ref.save(tmp_path / "m")
    _same(Result.load(tmp_path / "m", mmap=False), Result.load(tmp_path / "s", mmap=False))


def test_summary_blocks_are_exercised(tmp_path, monkeypatch, team):
    """With blocks of one sample the mapped summary is still the in-memory one."""
    import mrms.results._blocks as blocks

    ref = _sim(team).run()
    res = _sim(team, stream_to=tmp_path / "s").run()
    monkeypatch.setattr(blocks, "BLOCK_BYTES", 1)
    assert len(list(blocks.blocks(res.q))) == res.t.size
    assert _summary_without_clock(res.summary()) == _summary_without_clock(ref.summary())


def test_a_diverged_streamed_run_is_trimmed_as_in_memory(tmp_path, monkeypatch, team):
    n, m, nq = team.n_followers, team.nv, team.nq
    monkeypatch.setenv("MRMS_MAX_STREAM_CHUNK", str(4 * sample_bytes(n, m, nq)))
    runs = []
    for stream in (None, tmp_path / "s"):
        sim = _sim(team, law="pd", duration=2.0, stream_to=stream, divergence_bound=0.5)
        sim.advise_dt = False
        with pytest.raises(SimulationDiverged) as info:
            sim.run()
        runs.append(info.value.result)
    assert 0 < runs[0].t.size < 2001 and runs[0].diverged
    _same(*runs)
    assert Result.load(tmp_path / "s").diverged


@pytest.mark.parametrize("network", [None, NETWORK])
def test_an_interrupted_run_leaves_no_result_and_readers_say_so(tmp_path, monkeypatch, team,
                                                               network):
    """Without and with a network layer (whose rows are in the partial folder too)."""
    sim = _net_sim(team, network=network, stream_to=tmp_path / "s")
    monkeypatch.setenv("MRMS_MAX_STREAM_CHUNK", str(10 * sim._sample_bytes()))

    def stop(t, q):
        if t >= 0.1:
            raise KeyboardInterrupt

    sim.observer = stop
    with pytest.raises(KeyboardInterrupt):
        sim.run()
    assert sorted(os.listdir(tmp_path / "s")) == ["result.npz.partial"]
    parts = os.listdir(tmp_path / "s" / "result.npz.partial")
    assert ("network.e.f64" in parts) == (network is not None)
    pattern = (r"holds the partial recording of a streamed run that did not finish "
               r"\(result\.npz\.partial/, 100 samples written\), not a result")
    for target in (tmp_path / "s", tmp_path / "s" / "result.npz",
                   tmp_path / "s" / "result.npz.partial"):
        with pytest.raises(ResultFileError, match=pattern):
            Result.load(target)
    assert main(["plot", str(tmp_path / "s")]) == 2
    # and the folder is refused as a new stream target (nothing is replaced)
    with pytest.raises(ResultFileError, match="already holds result.npz.partial"):
        _sim(team, stream_to=tmp_path / "s").run()


def test_a_target_holding_a_result_is_refused(tmp_path, team):
    _sim(team, duration=0.01).run().save(tmp_path)
    with pytest.raises(ResultFileError, match=r"already holds result\.npz; stream a run into "
                                              r"an empty folder"):
        _sim(team, duration=0.01, stream_to=tmp_path).run()


def test_network_arrays_are_built_a_row_at_a_time():
    """The streamed recording builds each net_* array from blocks of rows: its sources
    cover every key, in the result file's order."""
    assert tuple(SOURCES) == NETWORK_KEYS


@pytest.mark.parametrize(("mode", "compiled", "engine"), LOOPS)
@pytest.mark.parametrize(("chunk_samples", "every"), [(7, 1), (1, 3), (100_000, 1)])
def test_streamed_network_run_equals_the_in_memory_one(tmp_path, monkeypatch, team, mode,
                                                       compiled, engine, chunk_samples, every):
    """With a network layer the net_* arrays stream with the chunks: arrays, net_* arrays,
    metadata["network"] and summary as in memory, in the three loops."""
    memory = _net_sim(team, mode=mode, compiled=compiled, every=every)
    per = memory._sample_bytes()
    assert per > sample_bytes(team.n_followers, team.nv, team.nq)  # the network's row counts
    monkeypatch.setenv("MRMS_MAX_STREAM_CHUNK", str(chunk_samples * per))
    ref = memory.run()
    streamed = _net_sim(team, mode=mode, compiled=compiled, every=every,
                        stream_to=tmp_path / "s")
    res = streamed.run()
    assert memory.engine == streamed.engine == engine
    assert memory.path.get("network") == "layer" or engine != "compiled"
    _same(ref, res)
    _same_network(ref, res)
    assert ref.metadata["network"]["messages"]["lost"] > 0          # the layer did something
    assert np.any(ref.network["net_up"] == 0) and np.isnan(ref.network["net_held_time"]).any()
    assert isinstance(res.network["net_e_p"], np.memmap)           # mapped, not held
    assert res.metadata["recording"]["chunk_samples"] == min(chunk_samples, ref.t.size)
    assert res.metadata["network"] == ref.metadata["network"]
    assert sorted(os.listdir(tmp_path / "s")) == ["result.npz"]
    loaded = Result.load(tmp_path / "s")
    assert isinstance(loaded.network["net_sent"], np.memmap)
    _same(ref, loaded)
    _same_network(ref, loaded)
    assert loaded.metadata["network"] == ref.metadata["network"]
    assert _summary_without_clock(res.summary()) == _summary_without_clock(ref.summary())
    res.save(tmp_path / "s")
    ref.save(tmp_path / "m")
    a, b = Result.load(tmp_path / "m", mmap=False), Result.load(tmp_path / "s", mmap=False)
    _same(a, b)
    _same_network(a, b)


def test_a_diverged_streamed_network_run_is_trimmed_as_in_memory(tmp_path, monkeypatch, team):
    """A stiff PD (Euler, dt 2 ms) that diverges at 0.72 s, over several chunks."""
    monkeypatch.setenv("MRMS_MAX_STREAM_CHUNK", "4KiB")
    runs = []
    for stream in (None, tmp_path / "s"):
        sim = Simulator(team, controller_from_dict({"name": "pd", "kp": 2e4, "kv": 200.0}),
                        Sinusoid.paper(), network=NETWORK, stream_to=stream,
                        sim=SimConfig(duration=1.0, dt=2e-3, integrator="euler",
                                      record_every=1, progress=False))
        sim.advise_dt = False
        with pytest.raises(SimulationDiverged) as info:
            sim.run()
        runs.append(info.value.result)
    assert 100 < runs[0].t.size < 501 and runs[0].diverged
    assert runs[1].metadata["recording"]["chunk_samples"] < runs[0].t.size / 4
    _same(*runs)
    _same_network(*runs)
    # NaN rates (none here) compare equal as JSON
    assert json.dumps(runs[0].metadata["network"]) == json.dumps(runs[1].metadata["network"])
    assert runs[0].network["net_sent"].shape[0] == runs[0].t.size
    assert Result.load(tmp_path / "s").diverged


def test_an_ideal_network_is_in_the_streamed_file(tmp_path, team):
    """A network that changes nothing runs without the layer; its metadata entry is in
    the streamed result.npz as in the in-memory run's (it was missing before)."""
    ideal = {"delay": 0.0}
    ref = _net_sim(team, network=ideal, duration=0.05).run()
    res = _net_sim(team, network=ideal, duration=0.05, stream_to=tmp_path / "s").run()
    assert ref.metadata["network"]["model"] == "ideal" and not ref.network
    assert Result.load(tmp_path / "s").metadata["network"] == ref.metadata["network"]
    assert res.metadata["network"] == ref.metadata["network"]


def test_streamed_network_estimate_counts_the_chunk(monkeypatch, team):
    """The memory estimate of a streamed network run counts the chunk's network buffers,
    not the recorded net_* arrays (held twice in memory); the chunk counts both rows."""
    monkeypatch.setenv("MRMS_MAX_STREAM_CHUNK", "64KiB")
    sim = _net_sim(team, duration=20.0, every=1)
    whole, streamed = sim.memory_needed(streamed=False), sim.memory_needed(streamed=True)
    E = len(team.topology.edges)
    n, m = team.n_followers, team.nv
    row = 8 * (6 * E + n + 1 + 2 * n * m)
    chunk = (64 * 1024) // sim._sample_bytes()
    assert streamed["recording"] == chunk * sample_bytes(n, m, team.nq)
    fixed = whole["network"] - whole["samples"] * (2 * row + 8 * E)  # rings and incidence
    assert streamed["network"] - chunk * row == fixed
    assert streamed["network"] < whole["network"] / 100


def test_cli_stream_then_plot_replay_compare(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MRMS_MAX_STREAM_CHUNK", "64KiB")
    args = ["run", "paper-case1", "--duration", "0.2", "--dt", "0.005", "--quiet"]
    assert main([*args, "--out", "mem"]) == 5            # a 0.2 s run: not synchronized yet
    assert main([*args, "--out", "str", "--stream"]) == 5
    out = capsys.readouterr().out
    assert "wrote str/result.npz and str/summary.json" in out
    assert sorted(os.listdir("str")) == ["result.npz", "summary.json"]
    _same(Result.load("mem"), Result.load("str"))
    a, b = (json.loads(Path(d, "summary.json").read_text()) for d in ("mem", "str"))
    assert _summary_without_clock(a) == _summary_without_clock(b)
    assert main(["plot", "str"]) == 0
    assert main(["replay", "str", "--html", "r.html", "--fps", "10"]) == 0
    assert Path("r.html").stat().st_size > 0
    assert main(["compare", "mem", "str"]) == 0
    assert main([*args, "--stream"]) == 2                # --stream needs --out
    assert "--stream writes the recording into the run folder" in capsys.readouterr().err


def test_config_check_counts_the_chunk_not_the_recording(capsys, monkeypatch):
    monkeypatch.setenv("MRMS_MAX_STREAM_CHUNK", "1MiB")
    args = ["config", "check", "panda9", "--set", "sim.duration=2000"]
    assert main(args) == 0
    whole = capsys.readouterr().out
    assert main([*args, "--stream"]) == 0
    streamed = capsys.readouterr().out
    samples = re.search(r"\((\d+) recorded samples\)", whole).group(1)
    assert int(samples) > 100_000
    # 1 MiB of samples in memory, plus the summary's reductions of all samples
    assert re.search(rf"\({samples} recorded samples streamed to disk, 10[12]\d kiB of them in "
                     r"memory at a time\)", streamed), streamed
    mib = [float(text.split("memory: about ")[1].split(" MiB")[0]) for text in (whole, streamed)]
    assert mib[1] < mib[0] / 3


# --------------------------------------------------------- memory, in a capped child
CHILD = textwrap.dedent("""
    import resource, sys
    from mrms._memory import _status_kib
    from mrms.control import controller_from_dict
    from mrms.robots import load_arm
    from mrms.sim import SimConfig, Simulator
    from mrms.team import Team, Topology
    from mrms.trajectories import trajectory_from_dict

    stream, cap = sys.argv[1] or None, int(sys.argv[2])
    arm = load_arm("panda")
    team = Team.build(arm, Topology.chain(16))
    sim = Simulator(team, controller_from_dict({"name": "pd"}),
                    trajectory_from_dict({"kind": "around-home"}, arm=arm),
                    sim=SimConfig(duration=float(sys.argv[3]), dt=1e-3, record_every=1,
                                  progress=False), stream_to=stream)
    used = _status_kib("VmData")
    resource.setrlimit(resource.RLIMIT_DATA, (used + cap, used + cap))
    need = sim.memory_needed()
    print("need", need["recording"], need["total"], flush=True)
    r = sim.run()
    print("done", r.t.size, float(r.summary()["sync_error_final"]), flush=True)
""")


def _child(tmp_path, stream: str, cap: int, duration: float, env: dict | None = None):
    return subprocess.run([sys.executable, "-c", CHILD, stream, str(cap), str(duration)],
                          capture_output=True, text=True, timeout=900, cwd=tmp_path,
                          env={**os.environ, "MRMS_THREADS": "1", "PYTHONPATH": ROOT,
                               **(env or {})})


def test_a_run_beyond_the_cap_completes_streamed_and_is_refused_in_memory(tmp_path):
    """16 Pandas, 45 001 samples: 213 MiB of recording (232 MiB in all) under a 128 MiB cap
    (RLIMIT_DATA,
    the memory the process allocates; RLIMIT_AS would also count the mapping of the
    finished file, which is page cache, not memory the run holds). Streamed with 16 MiB
    chunks it needs about 95 MiB (the chunk, the summary's reductions, the law's settings
    derivation and the arms' data)."""
    cap, duration = 128 * MiB, 45.0
    refused = _child(tmp_path, "", cap, duration)
    assert refused.returncode != 0
    assert re.search(r"the run's recording \(45001 samples of 17 arms x 7 joints\) needs about "
                     r"2\d\d MiB of memory, more than the 12\d MiB there is", refused.stderr), \
        refused.stderr
    assert "MRMS_MAX_STREAM_CHUNK" not in refused.stderr and "--stream" in refused.stderr
    streamed = _child(tmp_path, str(tmp_path / "s"), cap, duration,
                      env={"MRMS_MAX_STREAM_CHUNK": "16MiB"})
    assert streamed.returncode == 0, streamed.stderr
    need = [int(x) for x in streamed.stdout.split()[1:3]]
    assert need[0] <= 16 * MiB and need[1] < cap
    assert "done 45001" in streamed.stdout
    assert Result.load(tmp_path / "s").t.size == 45001
    # positive control: the cap is what the estimate protects; in memory it cannot run
    forced = _child(tmp_path, "", cap, duration, env={"MRMS_MAX_MEMORY": "100GiB"})
    assert forced.returncode != 0 and "MemoryError" in forced.stderr, forced.stderr
