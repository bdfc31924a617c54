"""The :class:`Arm`: a fixed-base serial manipulator with its nominal model.

An ``Arm`` owns the *nominal* Pinocchio model (what a controller believes)
and a ``Data`` for it. It never changes after loading: the perturbed "true"
plant is a copy made by :mod:`mrms.plant`.

Joint coordinates
-----------------
Pinocchio configurations ``q`` have ``nq`` entries; a continuous joint uses
two (cos, sin). mrms also uses *joint coordinates* ``s`` with one angle or
displacement per degree of freedom (``nv`` entries), which is what
trajectories are written in. :meth:`Arm.to_coordinates` and
:meth:`Arm.from_coordinates` convert; :meth:`Arm.difference` and
:meth:`Arm.integrate` are the batched equivalents of ``pinocchio.difference``
and ``pinocchio.integrate`` for the 1-DoF joints an arm is made of.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:  # pragma: no cover
    import pinocchio as pin

    from mrms.robots.validation import Finding

__all__ = ["Arm", "JointInfo"]

FloatArray = NDArray[np.float64]
IndexArray = NDArray[np.intp]


@dataclass(frozen=True)
class JointInfo:
    """One actuated joint of an arm.

    Attributes:
        name: Joint name from the URDF.
        kind: ``"revolute"``, ``"continuous"`` or ``"prismatic"``.
        idx_q: Index of the joint's first entry in ``q``.
        idx_v: Index of the joint in ``v`` (and in joint coordinates).
        lower: Lower position limit [rad or m]; ``-inf`` if unbounded.
        upper: Upper position limit [rad or m]; ``+inf`` if unbounded.
        velocity_limit: [rad/s or m/s]; ``inf`` if the URDF gives none.
        effort_limit: [N·m or N]; ``inf`` if the URDF gives none.
    """

    name: str
    kind: str
    idx_q: int
    idx_v: int
    lower: float
    upper: float
    velocity_limit: float
    effort_limit: float


@dataclass(frozen=True, eq=False)
class Arm:
    """A fixed-base serial arm with its nominal dynamics model.

    Create arms with :func:`mrms.load_arm`; the constructor is internal.

    Attributes:
        name: Registry name or the URDF file stem.
        model: Nominal Pinocchio model (never modified).
        data: Pinocchio data owned by this arm (for single-arm queries).
        source: Where the model came from (URDF path or ``generated:...``).
        joints: Actuated joints in ``v`` order.
        q_home: Home configuration, shape ``(nq,)``, inside the limits.
        home_source: Where ``q_home`` came from (SRDF state, registry, midpoint).
        urdf_text: The validated URDF text the model was built from.
        package_dirs: Roots meshes may be resolved from.
        findings: Non-fatal validation findings (warnings and notes).
        ee_frame: Name of the frame used as end effector (tip).
        origin: How :func:`mrms.load_arm` loaded it (description file, its
            SHA-256 and the keywords; :class:`mrms.robots.origin.ArmOrigin`),
            recorded in results so that runs can be replayed and re-run.
        inertia_meshes: Absolute paths of the mesh files an ``inertia_from``
            estimate read (empty without one); the origin hashes them.
    """

    name: str
    model: pin.Model
    data: pin.Data
    source: str
    joints: tuple[JointInfo, ...]
    q_home: FloatArray
    home_source: str
    urdf_text: str
    package_dirs: tuple[Path, ...]
    findings: tuple[Finding, ...] = ()
    ee_frame: str = ""
    origin: Any = None
    inertia_meshes: tuple[str, ...] = ()
    _geometry_builder: Any = field(default=None, repr=False)
    _geometry_cache: dict[str, Any] = field(default_factory=dict, repr=False)

    # ------------------------------------------------------------------ sizes
    @property
    def nq(self) -> int:
        """Size of a configuration vector."""
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        """Degrees of freedom (size of velocities, torques, joint coordinates)."""
        return int(self.model.nv)

    @property
    def dof(self) -> int:
        """Alias of :attr:`nv`."""
        return int(self.model.nv)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Names of the actuated joints in ``v`` order."""
        return tuple(j.name for j in self.joints)

    @property
    def lower_limits(self) -> FloatArray:
        """Lower position limits in joint coordinates, shape ``(nv,)``."""
        return np.array([j.lower for j in self.joints])

    @property
    def upper_limits(self) -> FloatArray:
        """Upper position limits in joint coordinates, shape ``(nv,)``."""
        return np.array([j.upper for j in self.joints])

    @property
    def velocity_limits(self) -> FloatArray:
        """Velocity limits, shape ``(nv,)`` (``inf`` where unknown)."""
        return np.array([j.velocity_limit for j in self.joints])

    @property
    def effort_limits(self) -> FloatArray:
        """Effort limits, shape ``(nv,)`` (``inf`` where unknown)."""
        return np.array([j.effort_limit for j in self.joints])

    @property
    def has_continuous_joints(self) -> bool:
        """True when some joint is continuous (then ``nq != nv``)."""
        return any(j.kind == "continuous" for j in self.joints)

    @property
    def total_mass(self) -> float:
        """Sum of the body masses of the nominal model [kg]."""
        return float(sum(inertia.mass for inertia in self.model.inertias))

    @property
    def s_home(self) -> FloatArray:
        """Home pose in joint coordinates, shape ``(nv,)``."""
        return self.to_coordinates(self.q_home)

    # --------------------------------------------------------- index helpers
    def _index(self) -> tuple[IndexArray, IndexArray, IndexArray, IndexArray]:
        """(simple_q, simple_v, cont_q, cont_v) index arrays, cached."""
        cached = self._geometry_cache.get("_index")
        if cached is None:
            simple = [j for j in self.joints if j.kind != "continuous"]
            cont = [j for j in self.joints if j.kind == "continuous"]
            cached = (
                np.array([j.idx_q for j in simple], dtype=np.intp),
                np.array([j.idx_v for j in simple], dtype=np.intp),
                np.array([j.idx_q for j in cont], dtype=np.intp),
                np.array([j.idx_v for j in cont], dtype=np.intp),
            )
            self._geometry_cache["_index"] = cached
        return cached

    # ---------------------------------------------------- configuration maps
    def to_coordinates(self, q: FloatArray) -> FloatArray:
        """Joint coordinates of configurations.

        Args:
            q: Configurations, shape ``(..., nq)``.

        Returns:
            Joint coordinates, shape ``(..., nv)``; continuous joints give
            ``atan2(sin, cos)`` in ``(-pi, pi]``.
        """
        q = np.asarray(q, dtype=float)
        sq, sv, cq, cv = self._index()
        s = np.empty(q.shape[:-1] + (self.nv,))
        s[..., sv] = q[..., sq]
        if cq.size:
            s[..., cv] = np.arctan2(q[..., cq + 1], q[..., cq])
        return s

    def from_coordinates(self, s: FloatArray) -> FloatArray:
        """Configurations from joint coordinates (inverse of :meth:`to_coordinates`).

        Args:
            s: Joint coordinates, shape ``(..., nv)``.

        Returns:
            Configurations, shape ``(..., nq)``.
        """
        s = np.asarray(s, dtype=float)
        sq, sv, cq, cv = self._index()
        q = np.empty(s.shape[:-1] + (self.nq,))
        q[..., sq] = s[..., sv]
        if cq.size:
            q[..., cq] = np.cos(s[..., cv])
            q[..., cq + 1] = np.sin(s[..., cv])
        return q

    def difference(
        self, q0: FloatArray, q1: FloatArray, out: FloatArray | None = None
    ) -> FloatArray:
        """Tangent vector from ``q0`` to ``q1`` (batched ``pinocchio.difference``).

        Args:
            q0: Configurations, shape ``(..., nq)``.
            q1: Configurations, shape ``(..., nq)`` (broadcast against ``q0``).
            out: Optional output array of shape ``(..., nv)``.

        Returns:
            ``q1 ⊖ q0``, shape ``(..., nv)``; continuous joints give the wrapped
            angle difference in ``(-pi, pi]``.
        """
        sq, sv, cq, cv = self._index()
        q0 = np.asarray(q0, dtype=float)
        q1 = np.asarray(q1, dtype=float)
        if not cq.size:  # only 1-DoF joints with nq = nv = 1: q and v share one layout
            return np.subtract(q1, q0, out=out)
        shape = np.broadcast_shapes(q0.shape, q1.shape)[:-1] + (self.nv,)
        if out is None:
            out = np.empty(shape)
        out[..., sv] = q1[..., sq] - q0[..., sq]
        if cq.size:
            c0, s0 = q0[..., cq], q0[..., cq + 1]
            c1, s1 = q1[..., cq], q1[..., cq + 1]
            out[..., cv] = np.arctan2(c0 * s1 - s0 * c1, c0 * c1 + s0 * s1)
        return out

    def integrate(self, q: FloatArray, v: FloatArray, out: FloatArray | None = None) -> FloatArray:
        """Configuration reached from ``q`` by the tangent step ``v``.

        Batched ``pinocchio.integrate``: ``q`` has shape ``(..., nq)``, ``v``
        shape ``(..., nv)``; the leading dimensions broadcast (one ``q``
        against a batch of steps or the reverse). ``out`` may alias ``q``.
        """
        sq, sv, cq, cv = self._index()
        v = np.asarray(v, dtype=float)
        q_in = np.asarray(q, dtype=float)
        if not cq.size:  # only 1-DoF joints with nq = nv = 1: q and v share one layout
            return np.add(q_in, v, out=out)
        shape = np.broadcast_shapes(q_in.shape[:-1], v.shape[:-1]) + (self.nq,)
        if out is None:
            out = np.empty(shape)
        # Read the continuous joints' (cos, sin) before ``out`` (maybe ``q``) is written.
        c, s = q_in[..., cq].copy(), q_in[..., cq + 1].copy()
        if out is not q:
            out[...] = q_in
        out[..., sq] += v[..., sv]
        if cq.size:
            dc, ds = np.cos(v[..., cv]), np.sin(v[..., cv])
            nc = c * dc - s * ds
            ns = s * dc + c * ds
            norm = np.hypot(nc, ns)
            out[..., cq] = nc / norm
            out[..., cq + 1] = ns / norm
        return out

    # ------------------------------------------------------------- geometry
    def geometry(self, kind: str = "visual") -> pin.GeometryModel:
        """Visual or collision geometry of the arm (loaded on first use).

        Args:
            kind: ``"visual"`` or ``"collision"``.

        Raises:
            ValueError: For another kind.
            MeshNotFoundError: If a mesh the URDF references is missing.
        """
        if kind not in ("visual", "collision"):
            raise ValueError(f"geometry kind must be 'visual' or 'collision', got {kind!r}")
        if kind not in self._geometry_cache:
            self._geometry_cache[kind] = self._geometry_builder(kind)
        return self._geometry_cache[kind]

    @property
    def visual_model(self) -> pin.GeometryModel:
        """Visual geometry (see :meth:`geometry`)."""
        return self.geometry("visual")

    @property
    def collision_model(self) -> pin.GeometryModel:
        """Collision geometry (see :meth:`geometry`)."""
        return self.geometry("collision")

    def __repr__(self) -> str:
        return f"Arm(name={self.name!r}, nq={self.nq}, nv={self.nv}, source={self.source!r})"
