"""The local pool's handling of dying workers, on a fake pool (deterministic, no processes)."""

from __future__ import annotations

from concurrent.futures import Future
from concurrent.futures.process import BrokenProcessPool

import pytest

from mrms.sweep import executors
from mrms.sweep.executors import LocalExecutor


class FakePool:
    """Completes futures at once; ``deadly`` points break the pool, like a killed worker.

    A broken pool fails every future still in flight, as ProcessPoolExecutor does.
    ``break_on_submit`` makes the n-th submit raise (the pool broke between two calls).
    """

    log: list[tuple[int, int]] = []  # (pool number, point) of every accepted submission
    pools = 0

    def __init__(self, deadly: set[int], break_on_submit: int | None = None) -> None:
        FakePool.pools += 1
        self.number = FakePool.pools
        self.deadly = deadly
        self.break_on_submit = break_on_submit
        self.n_submits = 0
        self.broken = False
        self.futures: list[tuple[Future, int]] = []

    def submit(self, fn, payload):  # noqa: ANN001
        self.n_submits += 1
        if self.broken or self.n_submits == self.break_on_submit:
            raise BrokenProcessPool("A child process terminated abruptly")
        point = payload["point"]
        FakePool.log.append((self.number, point))
        fut: Future = Future()
        self.futures.append((fut, point))
        if point in self.deadly:
            self.broken = True
            for f, _p in self.futures:
                if not f.done():
                    f.set_exception(BrokenProcessPool("terminated abruptly"))
        elif not fut.done():
            fut.set_result({"point": point, "status": "ok", "metrics": {}, "error": "",
                            "wall_time_s": 0.0})
        return fut

    def shutdown(self, wait: bool = True, cancel_futures: bool = False) -> None:
        pass


@pytest.fixture()
def fake(monkeypatch):
    FakePool.log, FakePool.pools = [], 0

    def install(deadly=(), break_on_submit=None):  # noqa: ANN001, ANN202
        first = [True]

        def make(self):  # noqa: ANN001, ANN202
            pool = FakePool(set(deadly), break_on_submit if first[0] else None)
            first[0] = False
            return pool

        monkeypatch.setattr(LocalExecutor, "_pool", make)

    return install


def _payloads(n: int) -> list[dict]:
    return [{"point": i} for i in range(n)]


def test_a_run_that_kills_its_worker_is_retried_alone_then_recorded(fake) -> None:
    fake(deadly={3})
    out = {o["point"]: o for o in LocalExecutor(2, max_retries=2).run(_payloads(8))}
    assert sorted(out) == list(range(8))
    assert out[3]["status"] == "error"
    assert out[3]["error"] == ("WorkerDied: the worker process died (killed or crashed) in "
                               "each of 3 attempts")
    assert all(out[i]["status"] == "ok" for i in range(8) if i != 3)
    attempts_of_3 = [pool for pool, p in FakePool.log if p == 3]
    assert len(attempts_of_3) == 3 and len(set(attempts_of_3)) == 3  # a fresh pool each time


def test_retries_zero_still_confirms_the_culprit_alone_once(fake) -> None:
    fake(deadly={0})
    out = {o["point"]: o for o in LocalExecutor(1, max_retries=0).run(_payloads(3))}
    assert out[0]["error"].endswith("in each of 2 attempts")  # in company, then alone
    assert out[1]["status"] == out[2]["status"] == "ok"  # its neighbour is not blamed


def test_a_pool_that_breaks_between_calls_loses_nothing(fake) -> None:
    fake(break_on_submit=3)
    outcomes = list(LocalExecutor(2).run(_payloads(10)))
    assert sorted(o["point"] for o in outcomes) == list(range(10))
    assert {o["status"] for o in outcomes} == {"ok"}
    assert FakePool.pools == 2


def test_executor_arguments_are_checked() -> None:
    with pytest.raises(Exception, match=r"--workers must be an integer >= 1, got 0"):
        LocalExecutor(0)
    with pytest.raises(Exception, match=r"--retries must be an integer >= 0, got -1"):
        LocalExecutor(1, max_retries=-1)
    assert executors.default_workers() >= 1
