"""Batched dynamics of a team: one Pinocchio call per group of rows that share a model.

:class:`PlantBatch` evaluates :meth:`mrms.plant.Plant.forward_dynamics` for a
whole team of plants at once (batched Pinocchio calls where plants share one
model, friction and disturbances as one array operation); :class:`RowDynamics`
is the batched Pinocchio call itself, also used for the controllers' nominal
RNEA. Both give the per-plant results up to rounding (``tests/perf``).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Sequence
from itertools import starmap
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from mrms import _validate as _v
from mrms.errors import DimensionError
from mrms.plant.uncertainty import Disturbance, JointFriction

if TYPE_CHECKING:  # pragma: no cover
    from mrms.plant.plant import Plant

__all__ = ["ALGORITHMS", "PlantBatch", "RowDynamics"]

#: Pinocchio algorithms :class:`RowDynamics` batches.
ALGORITHMS: tuple[str, ...] = ("aba", "rnea")

FloatArray = NDArray[np.float64]


def _fingerprint(model: Any) -> tuple[Any, ...]:
    """Cheap key of a model's dynamics: equal models have equal keys."""
    inertias = np.array([[i.mass, *np.asarray(i.lever), *np.asarray(i.inertia).ravel()]
                         for i in model.inertias])
    return (model.nq, model.nv, model.njoints, inertias.tobytes(),
            np.asarray(model.armature).tobytes())


def _groups(models: Sequence[Any]) -> list[list[int]]:
    """Row indices grouped by equal Pinocchio model (first appearance order).

    Models are compared with ``==`` only when their inertias match (a perturbed
    team has one key per plant, so this stays linear in the team size).
    """
    reps: list[Any] = []
    groups: list[list[int]] = []
    by_key: dict[tuple[Any, ...], list[int]] = {}
    keys: dict[int, tuple[Any, ...]] = {}
    for i, model in enumerate(models):
        key = keys.get(id(model))
        if key is None:
            key = keys[id(model)] = _fingerprint(model)
        for g in by_key.get(key, []):
            if model is reps[g] or model == reps[g]:
                groups[g].append(i)
                break
        else:
            by_key.setdefault(key, []).append(len(reps))
            reps.append(model)
            groups.append([i])
    return groups


class RowDynamics:
    """One Pinocchio algorithm over the rows of ``(n, ·)`` arrays, one model per row.

    ``out[i] = algorithm(models[i], q[i], v[i], x[i])`` with ``algorithm`` ABA
    (``x`` torques, ``out`` accelerations) or RNEA (``x`` accelerations, ``out``
    torques). Rows whose models are equal share one ``pinocchio.ModelPool`` and
    one ``rneaInParallel``/``abaInParallel`` call. A pool applies the model of
    the slot of the *thread* to every element that thread processes, so rows
    with different models are never batched on one thread: each gets a
    single-slot pool, or, with ``threads=2``, neighbouring distinct rows are
    paired on a two-slot pool run with two threads (threads = batch size).

    The batched calls use Pinocchio's world-frame ABA; :meth:`Plant.forward_dynamics`
    uses ``pinocchio.aba``'s default local convention. The two agree to rounding
    (about 1e-15 relative).

    Args:
        models: One Pinocchio model per row (the same object may repeat).
        algorithm: ``"aba"`` or ``"rnea"``.
        threads: OpenMP threads per batched call (1 or more).
    """

    def __init__(self, models: Sequence[Any], algorithm: str, threads: int = 1) -> None:
        import pinocchio as pin

        _v.choice(algorithm, "algorithm", ALGORITHMS)
        threads = _v.integer(threads, "threads", 1)
        self.algorithm = algorithm
        self.threads = threads
        self.n = len(models)
        self._call = pin.abaInParallel if algorithm == "aba" else pin.rneaInParallel
        self.groups = _groups(models)
        # (first row, number of rows, threads, pool) for rows batched in place; rows of
        # larger groups that are not contiguous are gathered.
        self._blocks: list[tuple[int, int, int, Any]] = []
        self._gathered: list[tuple[NDArray[np.intp], int, Any]] = []
        singles: list[int] = []
        for rows in self.groups:
            if len(rows) == 1:
                singles.append(rows[0])
                continue
            th = min(threads, len(rows))
            pool = pin.ModelPool(models[rows[0]], max(th, 1))
            if rows == list(range(rows[0], rows[0] + len(rows))):
                self._blocks.append((rows[0], len(rows), th, pool))
            else:
                self._gathered.append((np.array(rows, dtype=np.intp), th, pool))
        singles.sort()
        k = 0
        while k < len(singles):
            i = singles[k]
            if threads >= 2 and k + 1 < len(singles) and singles[k + 1] == i + 1:
                # two different models on two threads: each thread gets exactly one row
                pool = pin.ModelPool(models[i], 2)
                pool.getModels()[1] = models[i + 1]
                self._blocks.append((i, 2, 2, pool))
                k += 2
            else:
                self._blocks.append((i, 1, 1, pin.ModelPool(models[i], 1)))
                k += 1
        self._blocks.sort(key=lambda b: b[0])

    def bind(self, q: FloatArray, v: FloatArray, x: FloatArray,
             out: FloatArray) -> Callable[[], None]:
        """A function that fills ``out`` from the current contents of ``q``, ``v``, ``x``.

        Args:
            q: ``(n, nq)`` configurations (any strides).
            v: ``(n, nv)`` velocities.
            x: ``(n, nv)`` torques (ABA) or accelerations (RNEA).
            out: ``(n, nv)`` output whose rows are contiguous (``out.strides[1] == 8``).

        The arrays are bound once; call the returned function after refilling them.
        """
        n = self.n
        for name, arr in (("q", q), ("v", v), ("x", x), ("out", out)):
            if arr.ndim != 2 or arr.shape[0] != n:
                raise DimensionError(f"{name} must have {n} rows, got shape {arr.shape}")
        if out.strides[1] != out.itemsize:
            raise DimensionError("out must have contiguous rows")
        call = self._call
        jobs: list[tuple[Any, tuple[Any, ...]]] = []
        for first, size, th, pool in self._blocks:
            rows = slice(first, first + size)
            jobs.append((call, (th, pool, q[rows].T, v[rows].T, x[rows].T, out[rows].T)))
        for idx, th, pool in self._gathered:
            bufs = [np.zeros((len(idx), a.shape[1])) for a in (q, v, x, out)]
            jobs.append((_gather_call, (call, th, pool, idx, q, v, x, out, *bufs)))
        if len(jobs) == 1:
            fn, args = jobs[0]
            return lambda: fn(*args)
        if all(fn is call for fn, _ in jobs):  # one C-level loop over the calls
            arglist = [args for _, args in jobs]
            consume: Callable[[Any], None] = deque(maxlen=0).extend
            return lambda: consume(starmap(call, arglist))

        def run() -> None:
            for fn, args in jobs:
                fn(*args)

        return run


def _gather_call(call: Any, th: int, pool: Any, idx: NDArray[np.intp], q: FloatArray,
                 v: FloatArray, x: FloatArray, out: FloatArray, bq: FloatArray,
                 bv: FloatArray, bx: FloatArray, bo: FloatArray) -> None:
    np.take(q, idx, axis=0, out=bq)
    np.take(v, idx, axis=0, out=bv)
    np.take(x, idx, axis=0, out=bx)
    call(th, pool, bq.T, bv.T, bx.T, bo.T)
    out[idx] = bo


class PlantBatch:
    """Forward dynamics of a team of plants in a few batched calls.

    The same dynamics as :meth:`Plant.forward_dynamics` for every plant (row
    ``i`` is ``plants[i]``): the torque models' generalized forces are added
    with one array operation per model kind when every plant has the same
    kinds in the same order (joint friction with one smoothing, disturbances
    of one signal and size), else plant by plant; then ABA runs through
    :class:`RowDynamics` on the plants' perturbed models.

    Args:
        plants: The plants, all with the same ``nq`` and ``nv``.
        threads: OpenMP threads for the ABA calls (see :class:`RowDynamics`).
    """

    def __init__(self, plants: Sequence[Plant], threads: int = 1) -> None:
        if not plants:
            raise DimensionError("PlantBatch needs at least one plant")
        self.plants = tuple(plants)
        nv = self.plants[0].nv
        self.nv = nv
        self.aba = RowDynamics([p.model for p in self.plants], "aba", threads)
        self._terms = _batched_torques(self.plants)
        self._has_torque = any(p.has_torque_models for p in self.plants)
        self._tau = np.zeros((len(self.plants), nv))
        self._extra = np.zeros((len(self.plants), nv))
        self._tmp = np.zeros((len(self.plants), nv))

    @property
    def batched_torques(self) -> bool:
        """True when the torque models are evaluated as whole-team array operations."""
        return self._terms is not None

    def bind(self, q: FloatArray, v: FloatArray, tau: FloatArray,
             out: FloatArray) -> Callable[[float], None]:
        """A function ``f(t)`` writing every plant's acceleration [rad/s²] into ``out``.

        Args:
            q: ``(n, nq)`` configurations, read at each call.
            v: ``(n, nv)`` velocities.
            tau: ``(n, nv)`` applied torques [N·m].
            out: ``(n, nv)`` accelerations, rows contiguous.
        """
        if not self._has_torque:
            aba = self.aba.bind(q, v, tau, out)
            return lambda t: aba()
        tau_total = self._tau
        aba = self.aba.bind(q, v, tau_total, out)
        terms = self._terms
        if terms is None:
            plants, extra = self.plants, self._extra

            def per_plant(t: float) -> None:
                for i, plant in enumerate(plants):
                    plant.extra_torque(t, q[i], v[i], extra[i])
                np.add(tau, extra, out=tau_total)
                aba()

            return per_plant
        tmp, extra = self._tmp, self._extra
        if len(terms) == 1 and terms[0][0] == "friction":
            # τ + (0 − f) is τ − f in IEEE arithmetic: one subtraction instead of three ops
            _, b, c, smoothing = terms[0]

            def friction_only(t: float) -> None:
                np.divide(v, smoothing, out=tmp)
                np.tanh(tmp, out=tmp)
                np.multiply(tmp, c, out=tmp)
                np.multiply(b, v, out=extra)
                np.add(extra, tmp, out=extra)
                np.subtract(tau, extra, out=tau_total)
                aba()

            return friction_only

        def general(t: float) -> None:
            extra[:] = 0.0
            for term in terms:
                _apply_term(term, t, v, extra, tmp)
            np.add(tau, extra, out=tau_total)
            aba()

        return general


def _batched_torques(plants: Sequence[Plant]) -> list[tuple[Any, ...]] | None:
    """Stacked per-plant states of the torque models, or None if they do not stack.

    Plants without torque models join with zero coefficients (a zero force, exactly)
    when the others share one stackable list.
    """
    lists = [p.torque_models for p in plants]
    ref = next((lst for lst in lists if lst), None)
    if ref is None:
        return []
    if any(lst and len(lst) != len(ref) for lst in lists):
        return None
    nv = plants[0].nv
    terms: list[tuple[Any, ...]] = []
    for k in range(len(ref)):
        models = [lst[k][0] for lst in lists if lst]
        states = [lst[k][1] if lst else None for lst in lists]
        if all(type(u) is JointFriction for u in models) and \
                len({getattr(u, "smoothing", None) for u in models}) == 1:
            zero = np.zeros(nv)
            terms.append(("friction",
                          np.stack([zero if s is None else s["b"] for s in states]),
                          np.stack([zero if s is None else s["c"] for s in states]),
                          float(models[0].smoothing)))  # type: ignore[attr-defined]
        elif all(type(u) is Disturbance for u in models) and \
                len({s["w"].shape for s in states if s is not None}) == 1:
            shape = next(s["w"].shape for s in states if s is not None)
            full = [s if s is not None else {"w": np.zeros(shape), "phase": np.zeros(shape),
                                             "amp": np.zeros(shape)} for s in states]
            terms.append(("disturbance", np.stack([s["w"] for s in full]),
                          np.stack([s["phase"] for s in full]),
                          np.stack([s["amp"] for s in full])))
        else:
            return None
    return terms


def _apply_term(term: tuple[Any, ...], t: float, v: FloatArray, extra: FloatArray,
                tmp: FloatArray) -> None:
    """Add one stacked torque model's force to ``extra`` (as the models' ``torque``)."""
    if term[0] == "friction":
        _, b, c, smoothing = term
        np.divide(v, smoothing, out=tmp)
        np.tanh(tmp, out=tmp)
        np.multiply(tmp, c, out=tmp)
        extra -= b * v + tmp
    else:
        _, w, phase, amp = term
        extra += np.sum(amp * np.sin(w * t + phase), axis=2)
