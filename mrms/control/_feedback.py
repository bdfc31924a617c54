"""Shared pieces of the consensus laws: gains, the τ3 solve, nominal RNEA.

``tau3`` of (37)–(39) solves ``H T = b ⊗ â_l − Kp E_p − Kv E_v`` over
followers, column by column over joints. ``centralized`` factorizes H once
(cached LU) and applies the inverse formed from it; ``distributed`` runs Jacobi sweeps in
which each follower combines only its in-neighbours' τ3 (eq. (46)).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from mrms import _validate as _v
from mrms.errors import DimensionError

if TYPE_CHECKING:  # pragma: no cover
    from mrms.team.team import Team

FloatArray = NDArray[np.float64]

MODES: tuple[str, ...] = ("centralized", "distributed")


def check_gain(name: str, value: Any) -> FloatArray:
    """A gain (number or nested list of numbers), finite and > 0, as a float array.

    Raises:
        ConfigError: Booleans, strings or other non-numbers, non-finite or
            non-positive entries; the message names ``controller.<name>``.
    """
    return _v.reals(value, _v.key("controller", name), 0, low_open=True)


def gain_array(name: str, value: Any, n: int, m: int) -> FloatArray:
    """A gain given as a number, ``(m,)`` per joint or ``(n, m)``, as ``(n, m)``."""
    arr = check_gain(name, value)
    try:
        return np.broadcast_to(arr, (n, m)).copy()
    except ValueError as exc:
        raise DimensionError(
            f"{_v.key('controller', name)} must be a number, {m} values (one per joint) or an "
            f"({n}, {m}) array, got shape {arr.shape}"
        ) from exc


def check_consensus(cfg: Any) -> None:
    """The fields every consensus law's config shares: ``kp``, ``kv``, ``mode``, ``sweeps``
    (converted to ``int`` in the frozen ``cfg``). A gain left at None is derived from the
    arm when the law is bound (:mod:`mrms.control.tuning`)."""
    for name in ("kp", "kv"):
        if getattr(cfg, name) is not None:
            check_gain(name, getattr(cfg, name))
    _v.choice(cfg.mode, _v.key("controller", "mode"), MODES)
    object.__setattr__(cfg, "sweeps", _v.integer(cfg.sweeps, _v.key("controller", "sweeps"), 1))


def check_positive(name: str, value: Any) -> float:
    """A finite number > 0, else ConfigError naming ``controller.<name>``."""
    return _v.real(value, _v.key("controller", name), 0, low_open=True)


class ConsensusSolver:
    """Solves ``H T = r`` for the followers' τ3 in either execution mode.

    Args:
        team: The team (its topology gives H and the edges).
        mode: ``"centralized"`` or ``"distributed"``.
        sweeps: Jacobi sweeps per solve in distributed mode (warm-started
            from the previous solve's τ3, i.e. what neighbours sent last).
    """

    def __init__(self, team: Team, mode: str, sweeps: int) -> None:
        _v.choice(mode, _v.key("controller", "mode"), MODES)
        sweeps = _v.integer(sweeps, _v.key("controller", "sweeps"), 1)
        topo = team.topology
        self.mode = mode
        self.sweeps = sweeps
        self.topology = topo
        n, m = team.n_followers, team.nv
        # Centralized: H is factorized once (here, per bind) and its (n, n) inverse
        # formed from the factors, so a step costs one small matmul. LAPACK's getrs on
        # a 5x5 system is threaded in OpenBLAS and took ~1 ms per call on a loaded
        # 2-core machine (15x the whole rest of an oracle step); a matmul of this size
        # is not. SciPy's lu_solve even took 10-16 ms for the one solve against I on
        # that machine, numpy's LAPACK (np.linalg.solve: LU + two triangular solves)
        # 10 µs, so the inverse is formed with numpy.
        if mode == "centralized":
            self._h_inv: FloatArray | None = np.linalg.solve(np.asarray(topo.H, dtype=float),
                                                            np.eye(n))
        else:
            self._h_inv = None
        follower_edges = [(j, i, w) for (j, i, w) in topo.edges if j != 0]
        self._senders = np.array([j - 1 for j, _, _ in follower_edges], dtype=np.intp)
        self._receivers = np.array([i - 1 for _, i, _ in follower_edges], dtype=np.intp)
        self._weights = np.array([w for _, _, w in follower_edges], dtype=float)[:, None]
        self._inv_diag = (1.0 / np.diag(topo.H))[:, None]
        self._adjacency = np.ascontiguousarray(topo.adjacency, dtype=float)
        self._tau3 = np.zeros((n, m))
        self._acc = np.zeros((n, m))
        # network layer (distributed mode): the neighbours' τ3 as received, one row per
        # follower edge in topology order, and the weighted incidence summing them
        self._received: FloatArray | None = None
        self._incidence = np.zeros((n, len(follower_edges)))
        self._incidence[self._receivers, np.arange(len(follower_edges))] = self._weights[:, 0]

    @property
    def h_inv(self) -> FloatArray | None:
        """Centralized mode: the ``(n, n)`` inverse of H formed once (read it, do not
        write it); distributed mode: None (there is no H⁻¹, only neighbour sweeps)."""
        return self._h_inv

    def reset(self) -> None:
        """Forget the warm start (distributed mode)."""
        self._tau3[:] = 0.0

    def receive_from(self, received: FloatArray | None) -> None:
        """Distributed mode through a network layer: from now on every solve is one
        Jacobi update (46) with the neighbours' τ3 as they arrived,
        ``τ3_i = (d_i + b_i)^-1 (Σ_j a_ij τ̂3_j + r_i)``, where ``received`` is an
        ``(n_follower_edges, m)`` array (follower edges in topology order, zero rows
        for edges that hold nothing) that the caller refills before each solve; None
        goes back to the sweeps over live values. No effect in centralized mode.
        """
        self._received = received

    @property
    def last(self) -> FloatArray:
        """The τ3 of the last solve, ``(n, m)`` (distributed mode: what a follower sends)."""
        return self._tau3

    def solve(self, rhs: FloatArray, out: FloatArray) -> FloatArray:
        """Write the solution of ``H T = rhs`` (``(n, m)``) into ``out``."""
        if self._h_inv is not None:
            np.matmul(self._h_inv, rhs, out=out)
            return out
        # Jacobi (46): τ3_i = (d_i + b_i)^-1 (Σ_j a_ij τ3_j + r_i). Row i of Ā is
        # nonzero only at i's in-neighbours, so Ā @ τ3 sums exactly the messages
        # follower i receives (one small matmul per sweep instead of a scatter-add).
        t, acc = self._tau3, self._acc
        if self._received is not None:
            np.matmul(self._incidence, self._received, out=acc)
            acc += rhs
            np.multiply(acc, self._inv_diag, out=t)
            out[:] = t
            return out
        for _ in range(self.sweeps):
            np.matmul(self._adjacency, t, out=acc)
            acc += rhs
            np.multiply(acc, self._inv_diag, out=t)
        out[:] = t
        return out

    def transpose_apply(self, s: FloatArray, out: FloatArray) -> FloatArray:
        """``out = Hᵀ s`` computed from each follower's out-neighbours' values.

        ``(Hᵀ s)_i = (d_i + b_i) s_i − Σ_{k : i → k} a_ki s_k``: follower i
        needs the ``s`` of the followers that listen to it.
        """
        np.divide(s, self._inv_diag, out=out)
        if self._senders.size:
            np.subtract.at(out, self._senders, self._weights * s[self._receivers])
        return out


class NominalDynamics:
    """One nominal RNEA per follower: τ_i = C0 q̇ + G0 + M0 a (eq. (29)).

    :meth:`rnea` calls ``pinocchio.rnea`` follower by follower; :meth:`bind`
    returns the batched equivalent (one ``rneaInParallel`` per distinct model).
    """

    def __init__(self, team: Team) -> None:
        self.models = [arm.model for arm in team.followers]
        self._datas: list[Any] | None = None

    @property
    def datas(self) -> list[Any]:
        """One Pinocchio ``Data`` per follower (made on first use)."""
        if self._datas is None:
            self._datas = [model.createData() for model in self.models]
        return self._datas

    def bind(self, q: FloatArray, v: FloatArray, a: FloatArray, out: FloatArray,
             threads: int = 1) -> Any:
        """A function ``f()`` writing every follower's nominal RNEA of the current
        ``(q, v, a)`` into ``out`` (n, m), batched over followers that share a model."""
        from mrms.plant.batch import RowDynamics

        return RowDynamics(self.models, "rnea", threads).bind(q, v, a, out)

    def rnea(self, q: FloatArray, v: FloatArray, a: FloatArray, out: FloatArray) -> FloatArray:
        """Write RNEA of every follower's nominal model into ``out`` (n, m)."""
        import pinocchio as pin

        for i, (model, data) in enumerate(zip(self.models, self.datas, strict=True)):
            out[i] = pin.rnea(model, data, q[i], v[i], a[i])
        return out
