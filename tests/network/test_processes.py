"""The state-independent network: evaluation grid, link timeline, seeded streams, chunks."""

from __future__ import annotations

import numpy as np
import pytest

from mrms.errors import ConfigError
from mrms.network import NetworkConfig
from mrms.network.models import GilbertElliottLoss
from mrms.network.processes import LinkTimeline, NetworkPlan, first_evaluation

EDGES = [(0, 1), (1, 2), (0, 3), (2, 3)]


def _events(plan: NetworkPlan, n_steps: int, chunk: int) -> tuple[list, np.ndarray]:
    """Every evaluation's events (global index, edge, send step) and the status table."""
    out, status = [], []
    for k0 in range(0, n_steps + 1, chunk):
        c = plan.chunk(k0, min(chunk, n_steps + 1 - k0))
        status.append(c.status)
        for local in range(c.count * plan.stages):
            lo, hi = c.ev_ptr[local], c.ev_ptr[local + 1]
            g = k0 * plan.stages + local
            out += [(g, int(e), int(k)) for e, k in zip(c.ev_edge[lo:hi], c.ev_send[lo:hi],
                                                         strict=True)]
    return out, np.concatenate(status)


def test_first_evaluation_on_the_grid() -> None:
    x = np.array([3.0, 3.2, 3.5, 3.5 + 1e-6, 3.7, 4.0])
    # Euler: one evaluation per step, at the step instants
    assert first_evaluation(x, None, False).tolist() == [3, 4, 4, 4, 4, 4]
    # RK4: evaluations at k, k + 1/2 (stages 1, 2) and k + 1 (stage 3): index 4k + stage
    assert first_evaluation(x, None, True).tolist() == [11, 13, 13, 15, 15, 15]
    # a message sent at step 3 with no delay is first seen at step 3's own first evaluation,
    # one sent at step 2 arriving at 3.0 at step 2's last stage (t_2 + dt)
    send = np.array([3, 2, 3, 3, 3, 3])
    assert first_evaluation(x, send, True).tolist() == [12, 13, 13, 15, 15, 15]
    assert first_evaluation(x, send, False).tolist() == [3, 4, 4, 4, 4, 4]
    # within the tolerance a multiple of the step arrives exactly at it
    assert first_evaluation(np.array([5.0 + 1e-12, 5.0 - 1e-12]), None, True).tolist() == [19, 19]


@pytest.mark.parametrize("rk4", [True, False])
def test_chunks_do_not_change_the_network(rk4: bool) -> None:
    cfg = NetworkConfig(delay={"kind": "uniform", "min": 0.0, "max": 0.0137},
                        loss={"kind": "gilbert-elliott", "p_good_bad": 0.1, "p_bad_good": 0.3},
                        schedule={"graphs": [[[0, 1], [1, 2]], [[0, 3], [2, 3], [1, 2]]],
                                  "dwell": 0.0071, "on_down": "forget",
                                  "failures": [{"edge": [0, 3], "at": 0.05, "until": 0.08}]},
                        seed=3)
    a = _events(NetworkPlan(cfg, EDGES, 1e-3, 300, rk4), 300, 512)
    b = _events(NetworkPlan(cfg, EDGES, 1e-3, 300, rk4), 300, 37)
    assert a[0] == b[0] and np.array_equal(a[1], b[1])
    assert any(k < 0 for _, _, k in a[0])          # resets happened
    assert len(a[0]) > 100


def test_each_edge_has_its_own_stream() -> None:
    """A message's fate depends on (seed, sender, receiver, step), not on the other edges."""
    cfg = NetworkConfig(loss=0.5, delay={"kind": "uniform", "min": 0.0, "max": 0.01}, seed=11)
    full = NetworkPlan(cfg, EDGES, 1e-3, 999, True).chunk(0, 1000)
    part = NetworkPlan(cfg, [EDGES[1], EDGES[3]], 1e-3, 999, True).chunk(0, 1000)
    assert np.array_equal(full.status[:, [1, 3]], part.status)
    assert np.array_equal(full.delay[:, [1, 3]], part.delay)
    other = NetworkPlan(NetworkConfig(loss=0.5, seed=12), EDGES, 1e-3, 999, True).chunk(0, 1000)
    assert not np.array_equal(full.status, other.status)
    again = NetworkPlan(cfg, EDGES, 1e-3, 999, True).chunk(0, 1000)
    assert np.array_equal(full.status, again.status) and np.array_equal(full.delay, again.delay)


def test_loss_rates_match_the_models() -> None:
    n = 200_000
    b = NetworkPlan(NetworkConfig(loss=0.3), [(0, 1)], 1e-3, n - 1, False).chunk(0, n)
    frac = float(np.mean(b.status[:, 0] == 2))
    assert abs(frac - 0.3) < 4 * np.sqrt(0.3 * 0.7 / n)
    ge = GilbertElliottLoss(p_good_bad=0.05, p_bad_good=0.2, loss_good=0.01, loss_bad=0.9)
    g = NetworkPlan(NetworkConfig(loss=ge), [(0, 1)], 1e-3, n - 1, False).chunk(0, n)
    lost = g.status[:, 0] == 2
    assert abs(float(np.mean(lost)) - ge.rate) < 0.02
    # bursty: a loss is followed by a loss far more often than the marginal rate
    after = float(np.mean(lost[1:][lost[:-1]]))
    assert after > 0.6 > ge.rate + 0.2


def test_status_and_arrivals() -> None:
    cfg = NetworkConfig(delay=0.0035, schedule={
        "failures": [{"edge": [0, 1], "at": 0.010, "until": 0.020}]})
    c = NetworkPlan(cfg, [(0, 1)], 1e-3, 40, False).chunk(0, 41)
    st = c.status[:, 0]
    # sent at 7..9 ms: the link fails at 10 ms before they arrive (10.5..12.5 ms): dropped
    assert st[6] == 1 and st[7:10].tolist() == [3, 3, 3]
    assert st[10:20].tolist() == [0] * 10 and st[20] == 1
    # a message sent at step k arrives at k + 3.5 and is first seen at step k + 4 (Euler)
    lo, hi = c.ev_ptr[4], c.ev_ptr[5]
    assert c.ev_send[lo:hi].tolist() == [0]
    assert c.ev_delay[lo:hi] == pytest.approx([3.5])


def test_link_timeline() -> None:
    cfg = NetworkConfig(schedule={"graphs": [[[0, 1]], [[1, 2]], [[0, 1], [1, 2]]],
                                  "dwell": 0.25,
                                  "failures": [{"edge": [1, 2], "at": 0.6, "until": 0.7}]})
    tl = LinkTimeline(cfg.schedule, [(0, 1), (1, 2)], 0.01, 200, 0)
    t = np.array([0.0, 0.24, 0.25, 0.5, 0.65, 0.74, 0.75, 0.8]) / 0.01
    assert tl.up(0, t).tolist() == [True, True, False, True, True, True, True, True]
    assert tl.up(1, t).tolist() == [False, False, True, True, False, True, False, False]
    assert tl.down_times(0) == pytest.approx([25.0, 100.0, 175.0])   # graphs 0 1 2 0 1 2 0 1
    assert tl.sequence is not None and tl.sequence[:4].tolist() == [0, 1, 2, 0]
    rnd = NetworkConfig(schedule={"graphs": [[[0, 1]], [[1, 2]]],
                                      "dwell": 0.1, "order": "random"}).schedule
    a = LinkTimeline(rnd, [(0, 1), (1, 2)], 0.01, 1000, seed=5)
    b = LinkTimeline(rnd, [(0, 1), (1, 2)], 0.01, 1000, seed=5)
    c = LinkTimeline(rnd, [(0, 1), (1, 2)], 0.01, 1000, seed=6)
    assert np.array_equal(a.sequence, b.sequence) and not np.array_equal(a.sequence, c.sequence)
    assert 0.3 < float(np.mean(a.sequence)) < 0.7


def test_dwell_shorter_than_the_step_is_refused() -> None:
    cfg = NetworkConfig(schedule={"graphs": [[[0, 1]]], "dwell": 1e-4})
    with pytest.raises(ConfigError, match=r"network\.schedule\.dwell \(0\.0001 s\) must be at "
                                          r"least sim\.dt \(0\.001 s\)"):
        NetworkPlan(cfg, [(0, 1)], 1e-3, 10, True)


def test_chunks_must_come_in_order() -> None:
    plan = NetworkPlan(NetworkConfig(delay=0.01), [(0, 1)], 1e-3, 100, True)
    plan.chunk(0, 10)
    with pytest.raises(ValueError, match="in order: expected step 10, got 20"):
        plan.chunk(20, 10)
