"""Uncertainty models: how the true plant differs from the nominal arm.

Two kinds compose freely in a :class:`mrms.Plant`:

* *inertial* models change the link inertias of the plant's private copy
  of the model (:meth:`Uncertainty.perturb_model`); because M, C and G are
  linear in the inertial parameters, the paper's
  ``f = 0.2 (M0 q̈ + C0 q̇ + G0)`` is exactly :class:`InertialScaling` (0.8)
  and its Case 3 (ΔM = 0.1 M0, …) is :class:`InertialScaling` (1.1);
* *torque* models add a generalized force (:meth:`Uncertainty.torque`):
  joint friction and external disturbances.

All randomness comes from the generator the plant passes in, so a plant is
a deterministic function of (arm, models, seed). Every model round-trips
through :meth:`to_dict` / :func:`uncertainty_from_dict`.
"""

from __future__ import annotations

import dataclasses
import math
from abc import ABC
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from mrms import _validate as _v
from mrms.errors import ConfigError

__all__ = [
    "Disturbance",
    "InertialScaling",
    "JointFriction",
    "RandomInertial",
    "TipPayload",
    "Uncertainty",
    "uncertainty_from_dict",
    "uncertainty_kinds",
]

FloatArray = NDArray[np.float64]


def _key(kind: str, name: str) -> str:
    """Key path of parameter ``name`` of a model of ``kind`` (``uncertainty[k].name`` in
    an experiment, ``kind.name`` otherwise)."""
    return _v.key(kind, name)


# kind -> model class; filled by Uncertainty.__init_subclass__
_KINDS: dict[str, type[Uncertainty]] = {}


class Uncertainty(ABC):  # noqa: B024 - every hook is optional
    """Base class: a model changes inertias, adds a torque, or both.

    A concrete model sets ``kind``; :func:`uncertainty_from_dict` then knows it
    (``class M(Uncertainty, register=False)`` keeps a model out of the registry).
    """

    kind: ClassVar[str] = ""
    is_inertial: ClassVar[bool] = False
    has_torque: ClassVar[bool] = False

    def __init_subclass__(cls, register: bool = True, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        kind = cls.__dict__.get("kind")
        if kind and register:
            _v.register(_KINDS, kind, cls, "uncertainty kind",
                        lambda a, b: a.__qualname__ == b.__qualname__)

    def for_arm(self, arm: Any) -> Uncertainty:
        """This model with its arm-dependent defaults filled in (e.g. the tip frame)."""
        return self

    def perturb_model(self, model: Any, rng: np.random.Generator) -> None:  # noqa: B027
        """Modify the plant's private model in place (inertial models)."""

    def prepare(self, nv: int, rng: np.random.Generator) -> dict[str, FloatArray]:
        """Draw one plant's random quantities for a torque model (called once).

        The returned state belongs to the plant, so one model instance can be
        shared by many plants.
        """
        return {}

    def torque(  # noqa: B027
        self, state: dict[str, FloatArray], t: float, q: FloatArray, v: FloatArray,
        out: FloatArray,
    ) -> None:
        """Add this model's generalized force [N·m] at (t, q, v) to ``out``."""

    def to_dict(self) -> dict[str, Any]:
        """TOML/JSON-friendly description with a ``kind`` key."""
        d: dict[str, Any] = {"kind": self.kind}
        for f in fields(self):  # type: ignore[arg-type]
            if f.name.startswith("_"):
                continue
            value = getattr(self, f.name)
            d[f.name] = list(value) if isinstance(value, tuple) else value
        return d


@dataclass(frozen=True)
class InertialScaling(Uncertainty):
    """Scale every link's mass and rotational inertia by ``factor`` (COM kept).

    The true dynamics become ``factor · (M0 q̈ + C0 q̇ + G0)``. The paper's
    Cases 1, 2, 4 use ``factor = 0.8``; Case 3 uses ``1.1``. Rotor inertias
    (``model.armature``, zero for URDF arms) are scaled too, so the identity
    holds for any model.
    """

    factor: float = 0.8
    kind: ClassVar[str] = "inertial-scaling"
    is_inertial: ClassVar[bool] = True

    def __post_init__(self) -> None:
        _v.real(self.factor, _key(self.kind, "factor"), 0.0, low_open=True)

    def perturb_model(self, model: Any, rng: np.random.Generator) -> None:
        import pinocchio as pin

        for i in range(1, model.njoints):
            old = model.inertias[i]
            model.inertias[i] = pin.Inertia(
                old.mass * self.factor, old.lever.copy(), old.inertia * self.factor
            )
        model.armature = np.asarray(model.armature) * self.factor


def _pseudo_inertia(mass: float, com: FloatArray, inertia_c: FloatArray) -> FloatArray:
    sigma = 0.5 * np.trace(inertia_c) * np.eye(3) - inertia_c
    J = np.zeros((4, 4))
    J[:3, :3] = sigma + mass * np.outer(com, com)
    J[:3, 3] = J[3, :3] = mass * com
    J[3, 3] = mass
    return J


def _from_pseudo_inertia(J: FloatArray) -> tuple[float, FloatArray, FloatArray]:
    mass = float(J[3, 3])
    com = J[:3, 3] / mass
    sigma = J[:3, :3] - mass * np.outer(com, com)
    inertia_c = np.trace(sigma) * np.eye(3) - sigma
    inertia_c = 0.5 * (inertia_c + inertia_c.T)
    moments, axes = np.linalg.eigh(inertia_c)
    if moments[0] < 0.0:
        # A point mass (zero tensor, e.g. rtb-data's al5d) has a rank-1 J; the congruence keeps
        # it rank 1 and rounding leaves moments of about -1e-19: clip them to the point mass.
        inertia_c = axes @ np.diag(np.maximum(moments, 0.0)) @ axes.T
    return mass, com, inertia_c


#: Smallest link size [m] used by ``RandomInertial(link_relative=True)`` (point masses).
_MIN_LINK_SIZE = 1e-3


@dataclass(frozen=True)
class RandomInertial(Uncertainty):
    """Random per-link perturbation of mass, COM and inertia that stays physical.

    Each body's 4×4 pseudo-inertia ``J`` (positive definite exactly when the
    mass, COM and inertia are physically realizable) is replaced by
    ``A J Aᵀ`` with ``A = I + G``, ``G`` Gaussian with standard deviation
    ``scale``: a congruence keeps ``J`` positive definite, so the perturbed
    link always satisfies the triangle inequality. Mass changes by about
    ``±2·scale`` relative.

    ``J``'s last row and column carry lengths in metres, so with the default
    ``link_relative=False`` the COM moves by about ``scale`` *metres* on every
    link (0.1 m on a 5 cm wrist link). ``link_relative=True`` applies the
    congruence in each link's own length unit ``ℓ`` (its radius of gyration
    about the COM, ``sqrt(tr I_c / 2m)``): ``J ← S⁻¹ A (S J S) Aᵀ S⁻¹`` with
    ``S = diag(1/ℓ, 1/ℓ, 1/ℓ, 1)``, so the COM moves by about
    ``scale · sqrt(ℓ² + |c|²)`` (the link's extent seen from its joint) and
    every inertial parameter changes by about the same *relative* amount on
    small and large links (``docs/high-dof.md``).

    Attributes:
        scale: Standard deviation of the entries of ``G`` (e.g. 0.1).
        link_relative: Perturb in each link's own length unit (see above).
    """

    scale: float = 0.1
    link_relative: bool = False
    kind: ClassVar[str] = "random-inertial"
    is_inertial: ClassVar[bool] = True

    def __post_init__(self) -> None:
        _v.real(self.scale, _key(self.kind, "scale"), 0.0, 0.5, high_open=True)
        _v.boolean(self.link_relative, _key(self.kind, "link_relative"))

    def perturb_model(self, model: Any, rng: np.random.Generator) -> None:
        import pinocchio as pin

        for i in range(1, model.njoints):
            old = model.inertias[i]
            G = rng.normal(0.0, self.scale, size=(4, 4))
            if old.mass <= 0:
                continue
            J = _pseudo_inertia(old.mass, np.array(old.lever), np.array(old.inertia))
            A = np.eye(4) + G
            if self.link_relative:
                size = math.sqrt(max(float(np.trace(old.inertia)), 0.0) / (2.0 * old.mass))
                S = np.diag([1.0 / max(size, _MIN_LINK_SIZE)] * 3 + [1.0])
                Sinv = np.diag(1.0 / np.diag(S))
                J = Sinv @ (A @ (S @ J @ S) @ A.T) @ Sinv
            else:
                J = A @ J @ A.T
            mass, com, inertia_c = _from_pseudo_inertia(J)
            model.inertias[i] = pin.Inertia(mass, com, inertia_c)


@dataclass(frozen=True)
class TipPayload(Uncertainty):
    """A payload rigidly attached at the arm's end-effector frame.

    Modelled as a solid sphere of ``mass`` [kg] and ``radius`` [m] whose
    centre is ``offset`` [m] from the frame (in the frame's axes). ``frame``
    defaults to the arm's :attr:`~mrms.robots.Arm.ee_frame` (in a
    :class:`~mrms.Plant`; on a bare model, the last frame of the last joint).
    """

    mass: float = 1.0
    offset: tuple[float, float, float] = (0.0, 0.0, 0.05)
    radius: float = 0.05
    frame: str = ""
    kind: ClassVar[str] = "tip-payload"
    is_inertial: ClassVar[bool] = True

    def __post_init__(self) -> None:
        _v.real(self.mass, _key(self.kind, "mass"), 0.0, low_open=True)
        _v.real(self.radius, _key(self.kind, "radius"), 0.0)
        off = self.offset
        try:
            arr = _v.reals(off, _key(self.kind, "offset"), ndim=1)
        except ConfigError:
            arr = np.zeros(0)
        if not _is_vector(off) or arr.shape != (3,):
            raise ConfigError(f"{_key(self.kind, 'offset')} must be 3 finite numbers [m], "
                              f"got {off!r}")
        object.__setattr__(self, "offset", tuple(arr.tolist()))
        _v.string(self.frame, _key(self.kind, "frame"))

    def for_arm(self, arm: Any) -> TipPayload:
        """Without a ``frame``, attach the payload at the arm's end-effector frame."""
        if self.frame or not getattr(arm, "ee_frame", ""):
            return self
        return dataclasses.replace(self, frame=arm.ee_frame)

    def perturb_model(self, model: Any, rng: np.random.Generator) -> None:
        import pinocchio as pin

        if self.frame:
            if not model.existFrame(self.frame):
                names = [f.name for f in model.frames]
                raise ConfigError(
                    f"tip-payload.frame {self.frame!r} does not exist"
                    f"{_v.suggest(self.frame, names)}; frames: {names}"
                )
            frame = model.frames[model.getFrameId(self.frame)]
        else:
            last = model.njoints - 1
            frame = [f for f in model.frames if f.parentJoint == last][-1]
        inertia = 0.4 * self.mass * self.radius**2 * np.eye(3)
        payload = pin.Inertia(self.mass, np.array(self.offset), inertia)
        jid = frame.parentJoint
        model.inertias[jid] = model.inertias[jid] + frame.placement.act(payload)


def _is_vector(value: Any) -> bool:
    """A list, tuple or 1-D array (not a string)."""
    if isinstance(value, np.ndarray):
        return value.ndim == 1
    return isinstance(value, Sequence) and not isinstance(value, (str, bytes))


def _per_joint(name: str, value: float | Sequence[float], nv: int | None) -> FloatArray:
    """``value`` as ``nv`` finite numbers >= 0 (``nv=None``: any length)."""
    arr = _v.reals(value, name, 0.0, ndim=1)
    if arr.ndim == 0:
        arr = np.full(1 if nv is None else nv, float(arr))
    if nv is not None and arr.shape != (nv,):
        raise ConfigError(f"{name} must be a number or {nv} numbers (one per joint), "
                          f"got {value!r}")
    return arr


@dataclass(frozen=True)
class JointFriction(Uncertainty):
    """Smooth viscous + Coulomb joint friction.

    ``τ_f = −viscous · v − coulomb · tanh(v / smoothing)``; the tanh keeps
    the dynamics smooth for fixed-step integration. Values are per joint or
    one number for all; ``spread`` draws each plant's coefficients from
    ``value · (1 + spread · U(−1, 1))`` so followers differ.

    ``relative_to`` says what the coefficients are relative to (resolved per
    arm in a :class:`~mrms.Plant`, which calls :meth:`for_arm`):

    * ``"absolute"`` (default): SI values, ``viscous`` [N·m·s/rad],
      ``coulomb`` [N·m];
    * ``"inertia"``: acceleration-level values, ``viscous`` [1/s] and
      ``coulomb`` [rad/s²], multiplied per joint by the nominal *effective*
      joint inertia ``1 / (M0⁻¹)_kk`` at the arm's home pose (the inertia
      joint k's motor feels while the other joints move freely).
      ``coulomb = 1`` then decelerates joint k of any arm by 1 rad/s² on its
      own, which is what an M0-normalized law sees (URDFs have no motor
      armature, so wrist inertias are tiny and the same N·m would be a huge
      acceleration there). The diagonal ``M0_kk`` would not do: on long,
      ill-conditioned chains ``M0⁻¹ diag(M0)`` has eigenvalues in the
      thousands (stiff friction); with ``1/(M0⁻¹)_kk`` they are at most
      ``nv`` (the scaled matrix has a unit diagonal);
    * ``"effort"``: fractions of each joint's effort limit (``coulomb = 0.02``
      is 2 % of the rated torque; ``viscous`` is per rad/s).

    Attributes:
        viscous: Viscous coefficient (units above).
        coulomb: Coulomb level (units above).
        smoothing: Velocity scale of the tanh [rad/s].
        spread: Relative per-plant variation in [0, 1).
        relative_to: ``"absolute"``, ``"inertia"`` or ``"effort"``.
    """

    viscous: float | tuple[float, ...] = 0.5
    coulomb: float | tuple[float, ...] = 0.2
    smoothing: float = 0.05
    spread: float = 0.0
    relative_to: str = "absolute"
    kind: ClassVar[str] = "joint-friction"
    has_torque: ClassVar[bool] = True
    RELATIVE_TO: ClassVar[tuple[str, ...]] = ("absolute", "inertia", "effort")

    def __post_init__(self) -> None:
        _v.real(self.smoothing, _key(self.kind, "smoothing"), 0.0, low_open=True)
        _v.real(self.spread, _key(self.kind, "spread"), 0.0, 1.0, high_open=True)
        _v.choice(self.relative_to, _key(self.kind, "relative_to"), self.RELATIVE_TO)
        for name in ("viscous", "coulomb"):
            value = getattr(self, name)
            # Store a float or a tuple of floats: hashable and JSON/TOML-friendly.
            arr = _per_joint(_key(self.kind, name), value, None)
            object.__setattr__(self, name, tuple(arr.tolist()) if _is_vector(value)
                               else float(arr[0]))

    def for_arm(self, arm: Any) -> JointFriction:
        """The same friction in SI units for ``arm`` (``relative_to="absolute"``)."""
        if self.relative_to == "absolute":
            return self
        if self.relative_to == "inertia":
            import pinocchio as pin

            data = arm.model.createData()
            pin.computeMinverse(arm.model, data, arm.from_coordinates(arm.s_home))
            unit = 1.0 / np.diag(data.Minv).copy()   # upper triangle filled; diagonal exact
        else:
            unit = np.asarray(arm.effort_limits, dtype=float)
            if not np.all(np.isfinite(unit)) or np.any(unit <= 0):
                raise ConfigError(f"joint-friction.relative_to='effort' needs finite effort "
                                  f"limits > 0; {arm.name} has {unit.tolist()}")
        b = _per_joint(_key(self.kind, "viscous"), self.viscous, arm.nv) * unit
        c = _per_joint(_key(self.kind, "coulomb"), self.coulomb, arm.nv) * unit
        return dataclasses.replace(self, viscous=tuple(b.tolist()), coulomb=tuple(c.tolist()),
                                   relative_to="absolute")

    def prepare(self, nv: int, rng: np.random.Generator) -> dict[str, FloatArray]:
        b = _per_joint(_key(self.kind, "viscous"), self.viscous, nv)
        c = _per_joint(_key(self.kind, "coulomb"), self.coulomb, nv)
        if self.spread:
            b = b * (1 + self.spread * rng.uniform(-1, 1, nv))
            c = c * (1 + self.spread * rng.uniform(-1, 1, nv))
        return {"b": b, "c": c}

    def torque(
        self, state: dict[str, FloatArray], t: float, q: FloatArray, v: FloatArray,
        out: FloatArray,
    ) -> None:
        out -= state["b"] * v + state["c"] * np.tanh(v / self.smoothing)


@dataclass(frozen=True)
class Disturbance(Uncertainty):
    """An external joint torque: a sinusoid or seeded band-limited noise.

    ``sinusoid``: ``amplitude · sin(2π frequency t + phase_k)`` with the
    phases spread over joints. ``noise``: a random-phase multisine of
    ``n_terms`` frequencies uniform in (0, ``frequency``] scaled to RMS
    ``amplitude`` per joint; it is a smooth, deterministic function of time
    (so RK4's intermediate stages see a consistent signal) with its band
    limited to ``frequency`` [Hz].
    """

    signal: str = "sinusoid"
    amplitude: float = 0.5
    frequency: float = 1.0
    n_terms: int = 16
    kind: ClassVar[str] = "disturbance"
    has_torque: ClassVar[bool] = True
    SIGNALS: ClassVar[tuple[str, ...]] = ("sinusoid", "noise")

    def __post_init__(self) -> None:
        _v.choice(self.signal, _key(self.kind, "signal"), self.SIGNALS)
        _v.real(self.amplitude, _key(self.kind, "amplitude"), 0.0)
        _v.real(self.frequency, _key(self.kind, "frequency"), 0.0, low_open=True)
        object.__setattr__(self, "n_terms", _v.integer(self.n_terms, _key(self.kind, "n_terms"),
                                                       1))

    def prepare(self, nv: int, rng: np.random.Generator) -> dict[str, FloatArray]:
        if self.signal == "sinusoid":
            return {
                "w": np.full((nv, 1), 2 * math.pi * self.frequency),
                "phase": (2 * math.pi * np.arange(nv) / max(nv, 1))[:, None],
                "amp": np.full((nv, 1), self.amplitude),
            }
        k = self.n_terms
        # The RMS of a sum of k unit sinusoids is sqrt(k/2).
        return {
            "w": 2 * math.pi * self.frequency * rng.uniform(1e-3, 1.0, (nv, k)),
            "phase": rng.uniform(0, 2 * math.pi, (nv, k)),
            "amp": np.full((nv, k), self.amplitude / math.sqrt(k / 2)),
        }

    def torque(
        self, state: dict[str, FloatArray], t: float, q: FloatArray, v: FloatArray,
        out: FloatArray,
    ) -> None:
        s = state
        out += np.sum(s["amp"] * np.sin(s["w"] * t + s["phase"]), axis=1)


def uncertainty_kinds() -> tuple[str, ...]:
    """Every registered ``kind`` of uncertainty model, sorted."""
    return tuple(sorted(_KINDS))


def uncertainty_from_dict(d: Mapping[str, Any], *, key: str = "uncertainty") -> Uncertainty:
    """Rebuild an uncertainty model from :meth:`Uncertainty.to_dict` output.

    Raises:
        ConfigError: Unknown kind (lists the kinds, suggests the closest), unknown
            parameter or bad value, named by its key path (``uncertainty[1].mass``).
    """
    if not isinstance(d, Mapping) or "kind" not in d:
        raise ConfigError(f"{key} must be a table with a 'kind' key; kinds: "
                          f"{list(uncertainty_kinds())}")
    cls = _KINDS[_v.choice(d["kind"], _v.join(key, "kind"), uncertainty_kinds())]
    return _v.from_table(cls, d, key, extra=("kind",), where=f"for kind {cls.kind!r}")
