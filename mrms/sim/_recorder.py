"""The recording buffers of a run: one sample every ``record_every`` steps, in the
layout of :class:`~mrms.results.Result`."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from mrms.control._serial import square_sum
from mrms.results.result import Result

if TYPE_CHECKING:  # pragma: no cover
    from mrms.team.team import Team

__all__ = ["Recorder", "recorded_samples", "sample_bytes"]


def recorded_samples(n_steps: int, every: int) -> int:
    """Samples of a run of ``n_steps`` steps recorded every ``every`` steps: the initial
    state, one every ``every`` steps, and the final state when ``every`` does not divide
    ``n_steps`` (so the record always ends at ``t = n_steps * dt``)."""
    return n_steps // every + 1 + (1 if n_steps % every else 0)


def sample_bytes(n: int, m: int, nq: int) -> int:
    """Bytes of one recorded sample of a team of ``n`` followers (``m`` = nv joints, ``nq``
    coordinates): ``t``, ``q``, ``dq``, ``tau`` of the ``n + 1`` arms, ``e_p``, ``e_v``,
    ``q_desired``, ``leader_acc``, ``leader_acc_est``, ``theta_f_norm``, ``theta_l_norm``."""
    return 8 * (1 + (n + 1) * (nq + 2 * m) + 2 * n * m + nq + 2 * m + n + 1)


class Recorder:
    """Preallocated recording buffers (the file layout of :class:`~mrms.results.Result`).

    Loops fill one sample with :meth:`record` (arm by arm) or :meth:`record_team` (team
    arrays); :meth:`result` makes the :class:`~mrms.results.Result` of what was recorded.
    """

    def __init__(self, n_rec: int, n: int, m: int, nq: int) -> None:
        self.k = 0
        #: the network layer's recorder (:class:`mrms.sim._netrecord.NetworkRecorder`) or None
        self.network: Any = None
        self.t = np.zeros(n_rec)
        self.q = np.zeros((n_rec, n + 1, nq))
        self.dq = np.zeros((n_rec, n + 1, m))
        self.tau = np.zeros((n_rec, n + 1, m))
        self.e_p = np.zeros((n_rec, n, m))
        self.e_v = np.zeros((n_rec, n, m))
        self.q_desired = np.zeros((n_rec, nq))
        self.leader_acc = np.zeros((n_rec, m))
        self.leader_acc_est = np.zeros((n_rec, m))
        self.theta_f_norm = np.zeros((n_rec, n))
        self.theta_l_norm = np.zeros(n_rec)

    #: True for a recorder that streams its samples to disk (:mod:`mrms.sim._stream`)
    streamed = False

    def attach_network(self, recorder: Any) -> None:
        """Record the network layer's arrays too (:class:`mrms.sim._netrecord.NetworkRecorder`
        of this recorder's length), row ``k`` with sample ``k``."""
        self.network = recorder

    def fit(self, k: int, stop: int, every: int, n_steps: int) -> int:
        """The end of a compiled loop's step range from ``k`` whose samples fit in the
        buffers: ``stop`` (all of them fit; a streamed recorder may shorten it)."""
        return stop

    def record(self, t, ql, vl, Q, V, tau_l, tau, st, qd, al, al_est, ad):  # type: ignore[no-untyped-def]
        k = self.k
        self.t[k] = t
        self.q[k, 0], self.q[k, 1:] = ql, Q
        self.dq[k, 0], self.dq[k, 1:] = vl, V
        self.tau[k, 0], self.tau[k, 1:] = tau_l, tau
        self.e_p[k], self.e_v[k] = st.e_p, st.e_v
        self._record_rest(k, qd, al, al_est, ad)

    def record_team(self, t, Q, V, tau, e, qd, al, al_est, ad):  # type: ignore[no-untyped-def]
        """:meth:`record` from team arrays with the leader in row 0 and ``e = [E_p, E_v]``."""
        k = self.k
        self.t[k] = t
        self.q[k] = Q
        self.dq[k] = V
        self.tau[k] = tau
        m = self.e_p.shape[2]
        self.e_p[k] = e[:, :m]
        self.e_v[k] = e[:, m:]
        self._record_rest(k, qd, al, al_est, ad)

    def _record_rest(self, k, qd, al, al_est, ad):  # type: ignore[no-untyped-def]
        """The leader's desired pose and acceleration, the weight norms; next sample."""
        self.q_desired[k] = qd
        self.leader_acc[k] = al
        self.leader_acc_est[k] = al_est
        if "theta_f" in ad:
            row = self.theta_f_norm[k]
            np.einsum("bpq,bpq->b", ad["theta_f"], ad["theta_f"], out=row)
            np.sqrt(row, out=row)
        if "theta_l" in ad:
            self.theta_l_norm[k] = float(np.sqrt(square_sum(ad["theta_l"])))
        self.k += 1

    def result(self, team: Team, metadata: dict[str, Any],
               network: tuple[Any, dict[str, Any]] | None = None) -> Result:
        """The :class:`~mrms.results.Result` of the finite samples recorded; ``network``:
        (runtime, connectivity report) of a run with a network layer, whose ``net_*`` arrays
        and ``metadata["network"]`` (:func:`mrms.sim._netrecord.network_stats`) it gets."""
        k = self.k
        # a diverged last sample may hold non-finite values: keep only finite samples
        # (leader_acc_est is NaN by design for laws without an estimate)
        checked = (self.q, self.dq, self.tau, self.e_p, self.e_v, self.leader_acc,
                   self.theta_f_norm, self.theta_l_norm)
        while k > 0 and not all(np.all(np.isfinite(a[k - 1])) for a in checked):
            k -= 1
        # views of the buffers, not copies: the recording is held once (the memory
        # estimate of a run, Simulator.memory_needed, counts it once)
        result = Result(
            t=self.t[:k], q=self.q[:k], dq=self.dq[:k], tau=self.tau[:k], e_p=self.e_p[:k],
            e_v=self.e_v[:k], H=np.array(team.topology.H, dtype=float),
            b=team.topology.leader_gains.astype(float), q_desired=self.q_desired[:k],
            leader_acc=self.leader_acc[:k], leader_acc_est=self.leader_acc_est[:k],
            theta_f_norm=self.theta_f_norm[:k], theta_l_norm=self.theta_l_norm[:k],
            metadata=metadata,
        )
        if network is not None:
            from mrms.sim._netrecord import network_stats

            net, report = network
            result.network = self.network.arrays(result.t.size, result.t, net)
            t_end = float(result.t[-1]) if result.t.size else 0.0
            metadata["network"] = network_stats(net, t_end, report)
        return result
