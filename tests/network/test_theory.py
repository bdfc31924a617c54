"""mrms.network.theory's delay predictions against an independent time-domain simulation
of the delayed linear disagreement dynamics it describes, and their analytic limits."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mrms.network.theory import delay_error, delay_margin
from mrms.team import Topology
from tests._tolerances import DELAY_THEORY_RTOL

# four followers: 1 and 3 hear the leader, 2 hears 1 and 3, 4 hears 2 and 3, 1 hears 4
EDGES = [(0, 1), (0, 3), (1, 2), (3, 2), (2, 4), (3, 4), (4, 1)]
KP, KV = 25.0, 10.0          # fast transients, so that 20 s reach the steady state
AMP, OMEGA = 0.2, math.pi / 2


def _simulate(topo: Topology, tau: float, kappa: float, h: float = 1e-3, T: float = 20.0
              ) -> float:
    """RMS of ‖[e; ė]‖ over the last two periods, ``e = H δ``, from RK4 on

    ``H δ̈ = −k_p (D δ − Ā δ(t−τ)) − k_v (D δ̇ − Ā δ̇(t−τ)) − (k_p D1 (x_l − x_l(t−τ))
    + k_v D1 (ẋ_l − ẋ_l(t−τ)) + κ b (ẍ_l − ẍ_l(t−τ)))``, ``x_l = a sin ωt``,

    with the delayed states read from the stored history (linear interpolation at the
    half steps; zero before t = 0, the leader's history is its own formula)."""
    H = np.asarray(topo.H, dtype=float)
    A = np.asarray(topo.adjacency, dtype=float)
    b = np.asarray(topo.leader_gains, dtype=float)
    D = np.diag(np.diag(H))
    Hi = np.linalg.inv(H)
    d1 = D @ np.ones(len(b))
    n_steps = int(round(T / h))
    lag = tau / h
    hist = np.zeros((n_steps + 1, 2, len(b)))       # δ, δ̇ at the step instants

    def xl(t: float) -> tuple[float, float, float]:
        return (AMP * math.sin(OMEGA * t), AMP * OMEGA * math.cos(OMEGA * t),
                -AMP * OMEGA**2 * math.sin(OMEGA * t))

    def delayed(k: int, frac: float) -> np.ndarray:
        x = k + frac - lag
        if x <= 0:
            return np.zeros((2, len(b)))
        i = int(math.floor(x))
        w = x - i
        return (1 - w) * hist[i] + w * hist[min(i + 1, n_steps)] if w > 1e-12 else hist[i]

    def f(k: int, frac: float, y: np.ndarray) -> np.ndarray:
        t = (k + frac) * h
        yd = delayed(k, frac)
        now, old = xl(t), xl(t - tau)
        rhs = (-KP * (D @ y[0] - A @ yd[0]) - KV * (D @ y[1] - A @ yd[1])
               - (KP * d1 * (now[0] - old[0]) + KV * d1 * (now[1] - old[1])
                  + kappa * b * (now[2] - old[2])))
        return np.array([y[1], Hi @ rhs])

    y = np.zeros((2, len(b)))
    for k in range(n_steps):
        k1 = f(k, 0.0, y)
        k2 = f(k, 0.5, y + 0.5 * h * k1)
        k3 = f(k, 0.5, y + 0.5 * h * k2)
        k4 = f(k, 1.0, y + h * k3)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        hist[k + 1] = y
    window = hist[n_steps - int(round(8.0 / h)):]    # two periods of 4 s
    e = np.einsum("ij,tkj->tki", H, window)
    return float(np.sqrt(np.mean(np.sum(e**2, axis=(1, 2)))))


@pytest.mark.parametrize("kappa", [0.0, 1.0])
def test_delay_error_equals_the_steady_state_of_the_delayed_dynamics(kappa: float) -> None:
    topo = Topology.from_edges(EDGES)
    tau = 0.05
    want = delay_error(topo, KP, KV, tau, [AMP], [OMEGA], delayed_feedforward=bool(kappa))
    got = _simulate(topo, tau, kappa)
    assert got == pytest.approx(want, rel=DELAY_THEORY_RTOL)
    # positive control: the other feed-forward gives a different number
    other = delay_error(topo, KP, KV, tau, [AMP], [OMEGA], delayed_feedforward=not kappa)
    assert abs(other - want) > 10 * DELAY_THEORY_RTOL * want


def test_delay_error_vanishes_without_delay_and_grows_like_the_delay() -> None:
    topo = Topology.from_edges(EDGES)
    for ff in (False, True):
        assert delay_error(topo, 2.0, 10.0, 0.0, [0.2, 0.2], [OMEGA, OMEGA],
                           delayed_feedforward=ff) == 0.0
        small = [delay_error(topo, 2.0, 10.0, t, [0.2], [OMEGA], delayed_feedforward=ff)
                 for t in (1e-4, 2e-4)]
        assert small[1] / small[0] == pytest.approx(2.0, rel=1e-3)


def test_delay_margin_infinite_for_the_paper_graph_and_finite_with_a_self_delay() -> None:
    """The laws here keep the receiver's own state live, so D − zĀ stays diagonally
    dominant: no crossing. A graph whose Ā is larger than D would cross; as a positive
    control a follower 'hearing' a neighbour with weight above its own degree must not be
    found stable for every delay (with a genuine topology the H matrix cannot do that, so
    the control uses a stand-in object with the same attributes)."""
    topo = Topology.from_edges(EDGES)
    assert delay_margin(topo, 2.0, 10.0, points=400) == math.inf

    class Crossing:
        H = np.array([[1.0, 0.0], [0.0, 1.0]])
        adjacency = np.array([[0.0, 3.0], [3.0, 0.0]])
        leader_gains = np.array([1.0, 0.0])

    assert math.isfinite(delay_margin(Crossing(), 2.0, 10.0, points=400))
