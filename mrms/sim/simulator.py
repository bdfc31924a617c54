"""The fixed-step simulator of a leader-follower team.

State integrated together: the leader's (q, q̇) (unless it plays its
trajectory kinematically), every follower's (q, q̇) as ``(n, nq)`` and
``(n, nv)`` arrays, and the controller's adaptive state (network weights).
Configurations are integrated on the manifold with :meth:`Arm.integrate`
(continuous joints stay on the unit circle).

One evaluation of the closed loop at (t, state):

1. the leader's torque (computed torque on its nominal model) and its true
   acceleration (ABA on its plant);
2. the synchronization errors E_p, E_v (11);
3. the controller's follower torques and weight derivatives;
4. every follower's true acceleration (ABA on its perturbed plant).

The simulator validates the run, computes the initial state and hands the
integration to a loop (:mod:`mrms.sim.loop`): ``"fast"`` (default) runs the
compiled loop (:mod:`mrms.sim._native`) when it covers the run, else the Python
fast loop (:mod:`mrms.sim._fast`: flat preallocated buffers, batched Pinocchio
calls, the law's :class:`~mrms.control.kernel.Kernel`); ``"simple"`` is the direct
transcription above, arm by arm and stage by stage, kept as the reference
(:mod:`mrms.sim._simple`). All compute the same trajectories to rounding
(``tests/perf``); :attr:`Simulator.path` says which path the last run took.
"""

from __future__ import annotations

import logging
import os
import sys
import time as _time
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from mrms import _validate as _v
from mrms._memory import check_fits
from mrms.control.base import Controller, RunContext
from mrms.errors import ConfigError, DimensionError, SimulationDiverged
from mrms.results.provenance import arm_sources, run_provenance
from mrms.results.result import Result
from mrms.sim._divergence import diverged_error
from mrms.sim._recorder import Recorder, recorded_samples, sample_bytes
from mrms.sim._simple import SimpleLoop
from mrms.sim.config import InitialConditions, LeaderConfig, SimConfig
from mrms.sim.loop import Loop, LoopSetup
from mrms.team.team import Team
from mrms.trajectories.base import Trajectory

if TYPE_CHECKING:  # pragma: no cover
    from mrms.network.config import NetworkConfig

__all__ = ["MODES", "Simulator", "simulate"]

#: Execution modes of :class:`Simulator`.
MODES: tuple[str, ...] = ("fast", "simple")

log = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]


class Simulator:
    """Closed-loop simulation of one team under one controller.

    Args:
        team: Leader, followers, plants and topology.
        controller: A follower law (it is bound to ``team`` here).
        trajectory: The leader's desired trajectory in joint coordinates.
        sim: Integrator settings.
        leader: Leader tracking settings.
        initial: Follower initial conditions.
        metadata: Extra entries for the result's metadata (scenario name...).
        observer: Optional callable ``observer(t, q)`` called at every
            recorded sample with the time [s] and all configurations
            ``(n+1, nq)`` (leader first), e.g. a live viewer; it must not
            modify ``q``.
        mode: ``"fast"`` (default) or ``"simple"`` (the reference
            transcription; same trajectories to rounding).
        compiled: Fast mode only: run the closed loop in the compiled extension
            (:mod:`mrms.sim._native`) when it covers the run (None, default), never
            (False; also with the environment variable ``MRMS_COMPILED=0``) or
            always (True: :class:`ConfigError` with the reason when it cannot).
            After :meth:`run`, :attr:`engine` says which ran (``"compiled"``,
            ``"python"`` or ``"simple"``) and :attr:`engine_reason` why not compiled.
        threads: OpenMP threads of the batched Pinocchio calls in fast mode
            (default: the environment variable ``MRMS_THREADS``, else 1). Two
            threads gave 1.1-1.4x on an idle 2-core machine and were 3-8x
            *slower* while other jobs kept the second core busy
            (``benchmarks/RESULTS.md``); results are identical either way.
        network: A :class:`mrms.network.NetworkConfig` (or its ``[network]`` table):
            delays, losses, switching and failing links, event-triggered sending
            between the arms and the law (``docs/network.md``). None, or a network
            that changes nothing (:attr:`NetworkConfig.is_ideal`): the law sees the
            live states, exactly as without the argument.
        stream_to: A folder to stream the recording into while the run goes
            (:mod:`mrms.sim._stream`): only ``MRMS_MAX_STREAM_CHUNK`` bytes of samples
            are held in memory, the run ends with ``stream_to/result.npz`` and its
            :class:`Result` maps the arrays from that file (``result.save(stream_to)``
            then adds ``summary.json`` without writing the arrays again). The folder
            must not hold a result. With a network layer its ``net_*`` arrays stream
            with the chunks too (a chunk's samples count their bytes).
    """

    def __init__(
        self,
        team: Team,
        controller: Controller,
        trajectory: Trajectory,
        *,
        sim: SimConfig | None = None,
        leader: LeaderConfig | None = None,
        initial: InitialConditions | None = None,
        metadata: Mapping[str, Any] | None = None,
        observer: Any = None,
        mode: str = "fast",
        threads: int | None = None,
        compiled: bool | None = None,
        network: NetworkConfig | Mapping[str, Any] | None = None,
        stream_to: str | os.PathLike[str] | None = None,
    ) -> None:
        _v.choice(mode, "Simulator mode", MODES)
        given: object = threads
        threads_key = "Simulator threads"
        if threads is None:
            threads_key = "MRMS_THREADS"
            raw = os.environ.get("MRMS_THREADS", "1")
            try:
                given = int(raw)
            except ValueError:
                given = raw  # refused below, quoted as the user set it
        threads = _v.integer(given, threads_key, 1)
        if compiled not in (None, True, False):
            raise ConfigError(f"Simulator compiled must be None, True or False, got {compiled!r}")
        self.mode = mode
        self.threads = threads
        self.compiled = compiled
        #: which loop the last :meth:`run` used: "compiled", "python" or "simple"
        self.engine = ""
        #: why the last fast-mode run did not use the compiled loop ("" if it did)
        self.engine_reason = ""
        self.team = team
        self.observer = observer
        self.controller = controller
        self.trajectory = trajectory
        self.sim = sim or SimConfig()
        self.leader_cfg = leader or LeaderConfig()
        self.initial = initial or InitialConditions()
        self.extra_metadata = dict(metadata or {})
        if trajectory.dof != team.nv:
            raise DimensionError(
                f"the trajectory has {trajectory.dof} joints but the arms have {team.nv} "
                f"({team.leader.name}: {list(team.leader.joint_names)})"
            )
        #: the network configuration given (None: none); :attr:`network` is None also
        #: when it changes nothing (the layer then does not run)
        self.network_config: Any = None
        self.network, self._net_report = self._network_setup(network)
        #: the folder the recording streams into (None: held in memory)
        self.stream_to = stream_to
        controller.run_context = RunContext(
            trajectory=trajectory, dt=self.sim.dt, duration=self.sim.duration,
            initial_offset=self.initial.offset, initial_velocity=self.initial.velocity,
            initial_seed=self.initial.seed)
        if controller.derives_settings():
            # the derivation's transient ((3n+1)^2 matrices: 1.2 GB each at n = 4096) is
            # refused before it is allocated, not met as an out-of-memory error inside it
            n_f, m_j = team.n_followers, team.nv
            check_fits(setup_bytes(n_f, m_j), where="controller",
                       what=(f"the settings derivation of {type(controller).__name__} for "
                             f"{n_f} followers x {m_j} joints (its (3n+1)^2 = "
                             f"{3 * n_f + 1}^2 matrix exponential)"),
                       hint=("set the law's settings instead of deriving them (for the "
                             "neuro law every field of docs/tuning.md; for pd and "
                             "conventional kp and kv), or fewer followers"))
        controller.bind(team)
        #: what the last :meth:`run`'s loop did (:attr:`mrms.sim.loop.Loop.path`)
        self.path: dict[str, str] = {}
        #: on a divergence, measure whether a smaller dt helps (:func:`dt_hint`) and say so
        self.advise_dt = True
        #: (n, m) effort limits [N·m] the followers' applied torques are saturated at,
        #: or None (``sim.torque_limits`` "report" or "none"); every loop applies it
        #: (:attr:`mrms.sim.loop.LoopSetup.torque_max`)
        self.torque_max = self._torque_max()
        from mrms.sim._stiffness import check_step

        #: the stiffest joint friction of the plants (:func:`mrms.sim._stiffness.check_step`)
        self.friction = check_step(self)

    def setup(self, network: Any = None) -> LoopSetup:
        """The :class:`~mrms.sim.loop.LoopSetup` of this simulator's run (``network``: the
        run's :class:`~mrms.network.runtime.NetworkRuntime`, if any)."""
        setup = LoopSetup.of(self)
        if network is not None:
            import dataclasses

            setup = dataclasses.replace(setup, network=network)
        return setup

    # ------------------------------------------------------------ network
    def _network_setup(self, network: Any) -> tuple[Any, dict[str, Any] | None]:
        """The network configuration (None when it changes nothing) and its connectivity
        report; refuses edges the team lacks and followers the leader never reaches."""
        if network is None:
            return None, None
        from mrms.network import NetworkConfig
        from mrms.network.graphs import check_edges, connectivity, refuse_unreachable
        from mrms.network.processes import LinkTimeline

        if not isinstance(network, NetworkConfig):
            if not isinstance(network, Mapping):
                raise ConfigError(
                    f"network must be a mrms.network.NetworkConfig, its [network] table (a "
                    f"mapping, e.g. {{'delay': 0.05}}) or None, got {network!r}")
            network = NetworkConfig.from_dict(network)
        check_edges(network, self.team.topology)
        self.network_config = network
        if network.is_ideal:
            return None, None
        cfg = self.sim
        edges = [(j, i) for j, i, _ in self.team.topology.edges]
        timeline = LinkTimeline(network.schedule, edges, cfg.dt, cfg.n_steps, network.seed)
        report = connectivity(network, self.team.topology, timeline, cfg.n_steps * cfg.dt)
        refuse_unreachable(network, report)
        return network, report

    def _network_runtime(self) -> Any:
        """A fresh :class:`~mrms.network.runtime.NetworkRuntime` for one run (or None)."""
        if self.network is None:
            return None
        from mrms.network.runtime import NetworkRuntime

        solver = getattr(self.controller, "solver", None)
        distributed = solver is not None and solver.mode == "distributed"
        net = NetworkRuntime(self.network, self.team, self.sim.dt, self.sim.n_steps,
                             self.sim.integrator == "rk4", distributed)
        if solver is not None:
            solver.receive_from(net.tau3 if distributed else None)
        return net

    def _torque_max(self) -> FloatArray | None:
        limits = self.sim.torque_limits
        n, m = self.team.n_followers, self.team.nv
        if limits in ("report", "none"):
            return None
        if limits == "urdf":
            rows = [np.asarray(a.effort_limits, dtype=float) for a in self.team.followers]
            out = np.ascontiguousarray(np.stack(rows))
        else:
            values = np.asarray(limits, dtype=float)
            if values.shape != (m,):
                raise DimensionError(
                    f"sim.torque_limits has {values.size} values but the arms have {m} joints "
                    f"({list(self.team.leader.joint_names)}); give one limit [N·m] per joint")
            out = np.ascontiguousarray(np.broadcast_to(values, (n, m)))
        return np.where(np.isfinite(out) & (out > 0), out, np.inf)

    def initial_state(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """(q_leader, v_leader, Q, V) at t = 0 (see :class:`InitialConditions`)."""
        arm = self.team.leader
        s_d, v_d, _ = self.trajectory.evaluate(0.0)
        ql, vl = arm.from_coordinates(s_d), v_d
        from mrms.team.start import start_offsets

        s0, dv = start_offsets(self.team.n_followers, arm.to_coordinates(ql), arm.lower_limits,
                               arm.upper_limits, offset=self.initial.offset,
                               seed=self.initial.seed, velocity=self.initial.velocity)
        Q = arm.from_coordinates(s0)
        V = (0.0 if self.initial.at_rest else vl[None, :]) + dv
        return ql, vl, Q, V

    # ------------------------------------------------------------ memory
    def memory_needed(self, streamed: bool | None = None) -> dict[str, int]:
        """What a run will hold in memory [bytes], estimated before anything is allocated.

        ``recording``: the recorded samples (:func:`~mrms.sim._recorder.recorded_samples`
        of ``sim.n_steps`` and ``sim.record_every``, each of
        :func:`~mrms.sim._recorder.sample_bytes`), held once from the run to the saved
        ``result.npz`` (:meth:`~mrms.results.Result.save` streams it to the file);
        ``topology``: the n x n matrices the team and the laws keep (adjacency,
        Laplacian, H and its factors; six of them); ``controller``: the law's adaptive
        state (:meth:`~mrms.control.Controller.initial_state`, e.g. the network weights)
        twelve times (the loops' RK4 stages, their derivatives and workspaces);
        ``setup``: what binding the law holds at once while it derives its settings
        (:func:`setup_bytes`, if it does; it runs when the simulator is built, which checks it
        alone first, and a run's re-bind reuses it: counted here too, so that the estimate
        of build plus run does not fall below their peak); ``arms``: two
        Pinocchio ``Data`` per arm (the plant's and the nominal model's), sized from the
        arm's model (:func:`data_bytes`); ``total``: their sum. With a communication
        network, ``network``: its recorded arrays (``net_*``, E edges), which are held
        twice (buffers, then the result's copies), and the network runtime's history
        rings and incidence matrix.
        Streamed (``stream_to``): ``recording`` is the chunk held in memory
        (:func:`~mrms.sim._stream.chunk_samples`) and ``summary`` what the summary's
        per-sample reductions hold (:func:`mrms.results._blocks.summary_bytes`; the
        arrays themselves are mapped from the file), and ``network`` counts the chunk's
        network buffers instead of the recorded arrays.
        """
        team = self.team
        n, m, nq = team.n_followers, team.nv, team.nq
        samples = recorded_samples(self.sim.n_steps, self.sim.record_every)
        recording = samples * sample_bytes(n, m, nq)
        summary = 0
        if streamed is None:
            streamed = self.stream_to is not None
        chunk = 0
        if streamed:
            from mrms.results._blocks import summary_bytes
            from mrms.sim._stream import chunk_samples

            chunk = chunk_samples(self._sample_bytes(), samples)
            recording = chunk * sample_bytes(n, m, nq)
            summary = summary_bytes(samples, n, m, nq)
        topology = 6 * 8 * n * n
        network = 0
        if self.network is not None:
            from mrms.sim._netrecord import network_bytes

            E = len(team.topology.edges)
            # recorded arrays, held twice (streamed: the chunk's buffers, the arrays are
            # mapped from the file); the runtime's history rings (as many steps as the
            # longest delay, at most the run's, plus 3) and its (n, E) incidence
            ring = min(int(np.ceil(self.network.max_delay / self.sim.dt)), self.sim.n_steps) + 3
            held = (network_bytes(chunk, E, n, m) if streamed
                    else 2 * network_bytes(samples, E, n, m) + 8 * samples * E)
            network = held + ring * (n + 1) * (8 * (nq + 2 * m) + 1) + 8 * n * E
        controller = 12 * sum(int(a.nbytes) for a in self.controller.initial_state().values())
        setup = setup_bytes(n, m) if self.controller.derives_settings() else 0
        arms = 2 * sum(data_bytes(a) for a in (team.leader, *team.followers))
        parts = {"recording": recording, "topology": topology, "network": network,
                 "summary": summary, "controller": controller, "setup": setup, "arms": arms}
        return {"samples": samples, **parts, "total": sum(parts.values())}

    def _sample_bytes(self) -> int:
        """Bytes a run records per sample: :func:`~mrms.sim._recorder.sample_bytes` and,
        with a network layer, its recorder's row (what a streamed chunk holds per sample)."""
        team = self.team
        n, m, nq = team.n_followers, team.nv, team.nq
        per = sample_bytes(n, m, nq)
        if self.network is not None:
            from mrms.sim._netrecord import network_bytes

            per += network_bytes(1, len(team.topology.edges), n, m)
        return per

    def check_memory(self, where: str = "run", streamed: bool | None = None) -> dict[str, int]:
        """Refuse a run whose :meth:`memory_needed` exceeds the memory available.

        Returns:
            The estimate (:meth:`memory_needed`).

        Raises:
            ConfigError: More than the memory available now (or than the budget
                ``MRMS_MAX_MEMORY``), with both numbers and how to need less.
        """
        if streamed is None:
            streamed = self.stream_to is not None
        need = self.memory_needed(streamed)
        team = self.team
        arms = f"{need['samples']} samples of {team.n_followers + 1} arms x {team.nv} joints"
        if streamed:
            what = f"the streamed run (one chunk in memory, the summary's reductions of {arms})"
            hint = ("record fewer samples (a larger sim.record_every or a shorter "
                    "sim.duration), fewer followers or a smaller MRMS_MAX_STREAM_CHUNK")
        else:
            what = f"the run's recording ({arms})"
            hint = ("record fewer samples (a larger sim.record_every or a shorter "
                    "sim.duration) or fewer followers, or stream the recording to disk "
                    "(mrms run --stream, Simulator(stream_to=...))")
        check_fits(need["total"], where=where, what=what, hint=hint)
        return need

    # --------------------------------------------------------------- run
    def run(self) -> Result:
        """Integrate and return the :class:`Result`.

        Raises:
            SimulationDiverged: Non-finite or out-of-bound state; the partial
                result (flagged ``diverged``) is attached as ``exc.result``.
        """
        cfg = self.sim
        n_steps, every = cfg.n_steps, cfg.record_every
        self.check_memory()  # before any buffer is allocated
        # re-bind: a run starts from fresh controller workspaces (the distributed mode's
        # warm-started Jacobi values would otherwise leak from a previous run)
        self.controller.bind(self.team)
        ql, vl, Q, V = self.initial_state()
        ad = self.controller.initial_state()
        # one sample every `every` steps, plus the final state when `every` does not
        # divide the number of steps (so the record always ends at t = n_steps * dt)
        n_rec = recorded_samples(n_steps, every)
        team = self.team
        rec: Recorder
        if self.stream_to is not None:
            from mrms.sim._stream import StreamRecorder, check_target, chunk_samples

            chunk = chunk_samples(self._sample_bytes(), n_rec)
            rec = StreamRecorder(check_target(self.stream_to), n_rec, team.n_followers,
                                 team.nv, team.nq, chunk)
        else:
            rec = Recorder(n_rec, team.n_followers, team.nv, team.nq)
        net = self._network_runtime()
        if net is not None:
            from mrms.sim._netrecord import NetworkRecorder

            rec.attach_network(NetworkRecorder(len(rec.t), net.E, team.n_followers, team.nv))
        wall0 = _time.perf_counter()
        bar = _progress(cfg, n_steps)
        diverged: SimulationDiverged | None = None
        loop: Loop | None = self._fast_loop(net) if self.mode == "fast" else None
        if loop is None:
            if self.mode != "fast":
                self.engine, self.engine_reason = "simple", ""
            loop = SimpleLoop(self.setup(net))
        try:
            _, diverged = loop.run(ql, vl, Q, V, ad, rec, bar)
        except FloatingPointError as exc:  # pragma: no cover - numpy errstate not raised by default
            diverged = diverged_error(getattr(loop, "t", 0.0), (0, "?", str(exc)))
        finally:
            if bar is not None:
                bar.close()
        self.path = dict(loop.path)
        wall = _time.perf_counter() - wall0
        metadata = self._metadata(wall, diverged)
        if net is None and self.network_config is not None:
            metadata["network"] = {"config": self.network_config.to_dict(), "model": "ideal"}
        # a run with a network layer: the recorder adds its net_* arrays and
        # metadata["network"] (a streamed one writes them into its result.npz)
        result = rec.result(self.team, metadata,
                            None if net is None else (net, self._net_report or {}))
        if diverged is not None:
            if self.advise_dt:
                from mrms.sim._divergence import dt_hint

                diverged = SimulationDiverged(
                    f"{diverged} {dt_hint(self, diverged.time)}", time=diverged.time,
                    arm=diverged.arm, joint=diverged.joint)
            diverged.result = result
            raise diverged
        return result

    def _fast_loop(self, network: Any = None) -> Loop:
        """The compiled loop when it covers this run (and is wanted), else the Python one
        (both run the network layer; the reason the compiled one did not run is in
        :attr:`engine_reason`)."""
        from mrms.sim import _native

        setup = self.setup(network)
        reason = "compiled=False" if self.compiled is False else ""
        if not reason:
            chosen = _native.plan(setup, self.threads)
            reason = chosen.reason
            if not reason:
                try:
                    loop: Loop = _native.NativeLoop(setup, self.threads, spec=chosen.spec)
                except _native.Unsupported as exc:  # pragma: no cover - plan() checked it
                    reason = str(exc)
                else:
                    self.engine, self.engine_reason = "compiled", ""
                    log.info("fast mode: compiled closed loop")
                    return loop
        if self.compiled is True:
            raise ConfigError(f"Simulator(compiled=True) cannot run this compiled: {reason}")
        from mrms.sim._fast import FastLoop

        self.engine, self.engine_reason = "python", reason
        log.info("fast mode: Python closed loop (%s)", reason)
        return FastLoop(setup)

    def _limits_metadata(self) -> dict[str, Any]:
        """The followers' limits the summary reports against (None: no limit)."""
        team = self.team
        mode = self.sim.torque_limits
        if self.torque_max is not None:
            effort = [_finite_or_none(row) for row in self.torque_max]
        else:
            effort = [_finite_or_none(a.effort_limits) for a in team.followers]
        return {
            "torque_limits": list(mode) if isinstance(mode, tuple) else mode,
            "saturated": self.torque_max is not None,
            "effort": effort,
            "velocity": [_finite_or_none(a.velocity_limits) for a in team.followers],
            "lower": [_finite_or_none(a.lower_limits) for a in team.followers],
            "upper": [_finite_or_none(a.upper_limits) for a in team.followers],
            # q index of each joint's coordinate (None: continuous, no position limit)
            "position_index": [None if j.kind == "continuous" else int(j.idx_q)
                               for j in team.leader.joints],
        }

    def _metadata(self, wall: float, diverged: SimulationDiverged | None) -> dict[str, Any]:
        team = self.team
        md: dict[str, Any] = {
            "scenario": "",
            "controller": self.controller.describe(),
            "controller_config": self.controller.to_config(),
            "n_followers": team.n_followers,
            "dof": team.nv,
            "nq": team.nq,
            "arms": [team.leader.name] + [a.name for a in team.followers],
            "joint_names": list(team.leader.joint_names),
            "joint_kinds": [j.kind for j in team.leader.joints],
            "topology": team.topology.to_dict(),
            "uncertainty": [p.describe() for p in team.plants],
            "trajectory": self.trajectory.to_dict(),
            "leader": self.leader_cfg.to_dict(),
            "initial": self.initial.to_dict(),
            "integrator": self.sim.integrator,
            "dt_s": self.sim.dt,
            "record_every": self.sim.record_every,
            "duration_s": self.sim.duration,
            "wall_time_s": wall,
            # which loop ran ("compiled", "python", "simple") and why not compiled
            "engine": {"name": self.engine, "reason": self.engine_reason, "path": self.path},
            "diverged": diverged is not None,
            # Where the arms came from and what ran them (mrms.results.provenance):
            "arm_sources": arm_sources([team.leader, *team.followers]),
            "sim": {k: v for k, v in self.sim.to_dict().items() if k != "progress"},
            "leader_uncertainty": team.leader_plant.describe(),
            **run_provenance(),
            "limits": self._limits_metadata(),
            "sync_tolerance": self.sim.sync_tolerance,
        }
        if team.seed is not None:
            md["team_seed"] = team.seed
        if diverged is not None:
            md["divergence"] = {"time_s": diverged.time, "arm": diverged.arm,
                                "joint": diverged.joint, "message": str(diverged)}
        md.update(self.extra_metadata)
        return md


def setup_bytes(n: int, m: int) -> int:
    """Memory [bytes] a law's settings derivation (:func:`mrms.control.tuning.resolve_config`,
    run when the law is bound) holds at once for ``n`` followers of ``m`` joints: three
    ``(n, m, T)`` arrays of the start transient on its time grid (``T`` at most ``600 m``
    samples), its ``(m, n, 600)`` unit responses (four), the ``(3n + 1)²`` matrix
    exponential (counted twelve times: scipy's ``expm`` holds about eight such matrices,
    the system matrix, its step and the identity the output map is sliced from the
    rest) and, whatever ``n``, the
    features of its 2001 trajectory samples (about ``24 m`` floats each; measured: 2.7 MiB
    for the Panda)."""
    grid = 600 * m
    return 8 * (3 * n * m * grid + 4 * m * n * 600 + 12 * (3 * n + 1) ** 2 + 2001 * 24 * m)


_DATA_BYTES: dict[tuple[Any, ...], int] = {}


def data_bytes(arm: Any) -> int:
    """Bytes of one Pinocchio ``Data`` of ``arm``'s model: half its pickled size (measured
    RSS per ``createData()``: paper-2link 34 kB, pickle 65 kB; Panda 108 kB, 231 kB;
    Kinova 63 kB, 190 kB), computed once per kind of model."""
    model = arm.model
    key = (model.name, model.njoints, model.nframes, model.nq, model.nv)
    if key not in _DATA_BYTES:
        import pickle

        try:
            size = len(pickle.dumps(model.createData())) // 2
        except Exception:  # pragma: no cover - a Pinocchio without Data pickling
            size = 16_000 * int(model.njoints)
        _DATA_BYTES[key] = size
    return _DATA_BYTES[key]


def _finite_or_none(values: Any) -> list[float | None]:
    return [float(v) if np.isfinite(v) else None for v in np.asarray(values, dtype=float)]


def simulate(
    team: Team,
    controller: Controller,
    trajectory: Trajectory,
    *,
    sim: SimConfig | None = None,
    leader: LeaderConfig | None = None,
    initial: InitialConditions | None = None,
    observer: Callable[[float, FloatArray], None] | None = None,
    mode: str = "fast",
    threads: int | None = None,
    compiled: bool | None = None,
    metadata: Mapping[str, Any] | None = None,
    stream_to: str | os.PathLike[str] | None = None,
    network: NetworkConfig | Mapping[str, Any] | None = None,
) -> Result:
    """Simulate ``team`` under ``controller`` following ``trajectory``; returns the :class:`Result`.

    The same as ``Simulator(team, controller, trajectory, ...).run()``.

    Args:
        team: Leader, followers, plants and topology (:class:`~mrms.team.Team`).
        controller: The follower law (e.g. :class:`~mrms.control.NeuroSyncController`);
            it is bound to ``team``.
        trajectory: The leader's desired trajectory in joint coordinates
            (``trajectory.dof`` must be the arms' number of joints).
        sim: Step, duration, integrator, recording (default :class:`SimConfig`:
            20 s at dt = 1 ms with RK4, one sample every 10 steps).
        leader: How the leader tracks the trajectory (default :class:`LeaderConfig`:
            computed torque with kp = 400 1/s², kv = 40 1/s).
        initial: Where the followers start (default :class:`InitialConditions`).
        observer: ``observer(t, q)`` at every recorded sample: time [s] and all
            configurations ``(n + 1, nq)`` (leader first), e.g. a live viewer.
        mode: ``"fast"`` (default) or ``"simple"`` (the reference loop; the same
            trajectories to rounding).
        threads: OpenMP threads of the batched calls (default ``MRMS_THREADS`` or 1;
            results do not depend on it).
        compiled: Fast mode: the compiled loop when it covers the run (None), never
            (False) or always (True).
        metadata: Extra entries for the result's metadata.
        stream_to: Stream the recording into this folder while the run goes (see
            :class:`Simulator`); the result maps its arrays from ``stream_to/result.npz``.
        network: A communication network between the arms and the law: a
            :class:`mrms.network.NetworkConfig` or its ``[network]`` table as a mapping
            (delays, losses, switching and failing links, event-triggered sending;
            ``docs/network.md``). None (default): the law sees the live states. What
            the network did is in ``result.network`` and ``result.metadata["network"]``.

    Returns:
        The :class:`Result` (arrays of shape ``(T, n + 1, nq)`` etc., metadata).

    Raises:
        SimulationDiverged: The state became non-finite or left ``sim.divergence_bound``;
            the partial result is ``exc.result``.
        DimensionError: The trajectory does not fit the arms.
        ConfigError: A bad option (a network table with an unknown key or a bad
            value, or an edge the team's topology lacks, is named by its key path).

    Example:
        >>> import mrms
        >>> from mrms.trajectories import Sinusoid
        >>> team = mrms.Team.build(mrms.load_arm("paper-2link"), mrms.Topology.preset("paper5"),
        ...                        uncertainty=[mrms.InertialScaling(0.8)])
        >>> result = mrms.simulate(team, mrms.NeuroSyncController(), Sinusoid.paper(),
        ...                        sim=mrms.SimConfig(duration=0.1, progress=False))
        >>> result.q.shape                  # 11 samples, leader + 4 followers, 2 joints
        (11, 5, 2)
        >>> bool(result.diverged)
        False
    """
    return Simulator(team, controller, trajectory, sim=sim, leader=leader, initial=initial,
                     observer=observer, mode=mode, threads=threads, compiled=compiled,
                     metadata=metadata, stream_to=stream_to, network=network).run()


def _progress(cfg: SimConfig, total: int) -> Any:
    show = cfg.progress if cfg.progress is not None else sys.stderr.isatty()
    if not show:
        return None
    return _SimTimeBar(total, cfg.dt)


class _SimTimeBar:
    """A progress bar in simulated seconds; the loops report integration steps."""

    def __init__(self, n_steps: int, dt: float) -> None:
        from tqdm import tqdm

        self.dt = dt
        self.steps = 0
        self.n_steps = n_steps
        self.bar = tqdm(total=round(n_steps * dt, 6), unit="s", desc="simulated", leave=False,
                        bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.2f}/{total:.2f} s "
                                   "[{elapsed}<{remaining}]")

    def update(self, steps: int) -> None:
        """Advance by ``steps`` integration steps."""
        new = min(self.steps + int(steps), self.n_steps)
        self.bar.update(round(new * self.dt, 6) - round(self.steps * self.dt, 6))
        self.steps = new

    def close(self) -> None:
        """Close the bar (idempotent)."""
        self.bar.close()
