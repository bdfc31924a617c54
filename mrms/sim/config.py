"""Simulation settings: integrator, step, duration, recording, leader, start."""

from __future__ import annotations

import warnings
from dataclasses import asdict, dataclass
from typing import Any

from mrms import _validate as _v
from mrms.errors import ConfigError

__all__ = ["INTEGRATORS", "LEADER_MODES", "TORQUE_LIMIT_MODES", "InitialConditions",
           "LeaderConfig", "SimConfig"]

#: Fixed-step integrators.
INTEGRATORS: tuple[str, ...] = ("rk4", "euler")
#: How the leader moves.
LEADER_MODES: tuple[str, ...] = ("computed-torque", "kinematic")
#: Named values of ``sim.torque_limits`` (a list of N·m values is the third form).
TORQUE_LIMIT_MODES: tuple[str, ...] = ("report", "urdf", "none")


@dataclass(frozen=True)
class SimConfig:
    """How to integrate.

    Attributes:
        duration: Simulated time [s].
        dt: Fixed step [s].
        integrator: ``"rk4"`` (classical Runge–Kutta, default) or ``"euler"``
            (semi-implicit: velocity first, then configuration with the new
            velocity). Configurations are integrated on the manifold.
        record_every: Record one sample every this many steps.
        divergence_bound: A joint speed [rad/s] or position coordinate beyond
            this (or any non-finite value) stops the run as diverged. A numerical
            safety stop (default 1e3, 100× the paper arm's 10 rad/s), not a physical
            check: the arms' velocity, position and effort limits are checked by the
            verdict and the summary's limit report, never by this bound.
        torque_limits: What the followers' actuators can give. ``"report"`` (default):
            the torque is applied as commanded and the summary reports it against the
            description's effort limits (a run exceeding them is not synchronized, with
            the reason); ``"urdf"``: the applied torque is saturated at the
            description's effort limits (none where it gives none); a list of one value
            per joint [N·m]: saturated at those; ``"none"``: applied as commanded and
            effort is not part of the verdict (reported all the same). The leader, the
            reference, is never saturated.
        sync_tolerance: The verdict's tolerance on the windowed RMS of ‖𝔼‖ [rad];
            None: 1 % of the smallest joint range (:mod:`mrms.results.verdict`).
        progress: Show a progress bar (None: only on an interactive terminal).
        check_dt: Refuse, before the run, a ``dt`` the plants' joint friction makes
            numerically unstable (``dt`` times the friction's decay rate beyond the
            integrator's bound, :mod:`mrms.sim._stiffness`); ``False`` runs it anyway.
    """

    duration: float = 20.0
    dt: float = 1e-3
    integrator: str = "rk4"
    record_every: int = 10
    divergence_bound: float = 1e3
    torque_limits: str | tuple[float, ...] = "report"
    sync_tolerance: float | None = None
    progress: bool | None = None
    check_dt: bool = True

    def __post_init__(self) -> None:
        _v.real(self.duration, "sim.duration", 0, low_open=True)
        _v.real(self.dt, "sim.dt", 0, low_open=True)
        if self.dt > self.duration:
            raise ConfigError(f"sim.dt ({self.dt}) must not exceed sim.duration ({self.duration})")
        _v.choice(self.integrator, "sim.integrator", INTEGRATORS)
        object.__setattr__(self, "record_every",
                           _v.integer(self.record_every, "sim.record_every", 1))
        _v.real(self.divergence_bound, "sim.divergence_bound", 0, low_open=True)
        limits = self.torque_limits
        if isinstance(limits, str):
            _v.choice(limits, "sim.torque_limits", TORQUE_LIMIT_MODES)
        elif isinstance(limits, (list, tuple)) and limits:
            values = tuple(_v.real(v, _v.key("sim", "torque_limits", k), 0, low_open=True,
                                   unit="N·m", finite=False) if v == float("inf") else
                           _v.real(v, _v.key("sim", "torque_limits", k), 0, low_open=True,
                                   unit="N·m") for k, v in enumerate(limits))
            object.__setattr__(self, "torque_limits", values)
        else:
            raise ConfigError(f"sim.torque_limits must be one of {list(TORQUE_LIMIT_MODES)} "
                              f"or a non-empty list of limits [N·m] per joint, got {limits!r}")
        if self.sync_tolerance is not None:
            _v.real(self.sync_tolerance, "sim.sync_tolerance", 0, low_open=True, unit="rad")
        if not isinstance(self.check_dt, bool):
            raise ConfigError(f"sim.check_dt must be true or false, got {self.check_dt!r}")
        if self.n_steps > 50_000_000:
            raise ConfigError(f"sim.duration / sim.dt = {self.n_steps} steps is more than 5e7")

    @property
    def n_steps(self) -> int:
        """Number of integration steps."""
        return int(round(self.duration / self.dt))

    @property
    def saturates(self) -> bool:
        """True when the applied torque is saturated (``"urdf"`` or a list of limits)."""
        return self.torque_limits not in ("report", "none")

    def to_dict(self) -> dict[str, Any]:
        """Plain dictionary (TOML-friendly; ``progress``, an unset tolerance and the default
        ``check_dt`` omitted)."""
        d = asdict(self)
        d.pop("progress")
        if d["check_dt"]:
            d.pop("check_dt")
        if d["sync_tolerance"] is None:
            d.pop("sync_tolerance")
        if isinstance(d["torque_limits"], tuple):
            d["torque_limits"] = list(d["torque_limits"])
        return d


@dataclass(frozen=True, init=False)
class LeaderConfig:
    """How the leader follows its desired trajectory.

    Attributes:
        mode: ``"computed-torque"``: the leader is a simulated arm under
            computed-torque tracking on its nominal model,
            ``τ = RNEA0(q, q̇, q̈_d + kp (q_d ⊖ q) + kv (q̇_d − q̇))``;
            ``"kinematic"``: exact playback of the trajectory.
        kp: Leader position gain [1/s²].
        kv: Leader velocity gain [1/s] (``kd`` before issue 17: still accepted, with a
            :class:`DeprecationWarning`).
    """

    mode: str = "computed-torque"
    kp: float = 400.0
    kv: float = 40.0

    def __init__(self, mode: str = "computed-torque", kp: float = 400.0,
                 kv: float | None = None, *, kd: float | None = None) -> None:
        if kd is not None:
            if kv is not None:
                raise ConfigError("leader: give kv only (kd is its old name)")
            _warn_kd()
            kv = kd
        object.__setattr__(self, "mode", mode)
        object.__setattr__(self, "kp", kp)
        object.__setattr__(self, "kv", 40.0 if kv is None else kv)
        _v.choice(self.mode, "leader.mode", LEADER_MODES)
        _v.real(self.kp, "leader.kp", 0, low_open=True)
        _v.real(self.kv, "leader.kv", 0, low_open=True)

    @property
    def kd(self) -> float:
        """Deprecated name of :attr:`kv`."""
        _warn_kd()
        return self.kv

    def to_dict(self) -> dict[str, Any]:
        """Plain dictionary."""
        return asdict(self)


def _warn_kd() -> None:
    warnings.warn("leader.kd is deprecated: the leader's velocity gain is kv, as for the "
                  "followers (leader.kv)", DeprecationWarning, stacklevel=3)


def leader_table(table: dict[str, Any]) -> dict[str, Any]:
    """A ``leader`` table with the deprecated key ``kd`` renamed ``kv`` (with a warning)."""
    if "kd" not in table:
        return table
    table = dict(table)
    if "kv" in table:
        raise ConfigError("leader: give kv only (kd is its old name)")
    _warn_kd()
    table["kv"] = table.pop("kd")
    return table


@dataclass(frozen=True)
class InitialConditions:
    """Where the followers start (the paper does not say).

    Follower i starts at the leader's initial configuration displaced by
    ``offset`` [rad] per joint, with a seeded random sign and magnitude in
    ``[0.5, 1] · offset`` so followers differ, clipped inside the joint
    limits, moving at the **leader's initial velocity** plus ``velocity``
    [rad/s] times the same signs and magnitudes (``velocity = 0``, the
    default: exactly the leader's velocity; followers are not at rest unless
    the leader is). With ``at_rest`` the followers start from zero velocity
    instead (plus the same ``velocity`` offsets), as arms switched on at
    standstill would; the paper says neither.

    Attributes:
        offset: Size of the initial displacement [rad].
        seed: Seed of the displacements.
        velocity: Initial velocity offset from the leader's [rad/s] (same pattern).
        at_rest: Offsets from zero velocity instead of the leader's.
    """

    offset: float = 0.1
    seed: int = 1
    velocity: float = 0.0
    at_rest: bool = False

    def __post_init__(self) -> None:
        _v.real(self.offset, "initial.offset", 0)
        _v.real(self.velocity, "initial.velocity", 0)
        object.__setattr__(self, "seed", _v.integer(self.seed, "initial.seed", 0))
        if not isinstance(self.at_rest, bool):
            raise ConfigError(f"initial.at_rest must be true or false, got {self.at_rest!r}")

    def to_dict(self) -> dict[str, Any]:
        """Plain dictionary."""
        return asdict(self)
