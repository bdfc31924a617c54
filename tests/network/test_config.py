"""The network's configuration: conversions, round trips, and every refusal by message."""

from __future__ import annotations

import numpy as np
import pytest

from mrms.errors import ConfigError
from mrms.network import (
    BernoulliLoss,
    ConstantDelay,
    EdgeChannel,
    GilbertElliottLoss,
    NetworkConfig,
    NoLoss,
    Schedule,
    SinusoidDelay,
    Trigger,
    UniformDelay,
    delay_kinds,
    loss_kinds,
)


def test_shorthands_and_defaults() -> None:
    c = NetworkConfig(delay=0.05, loss=0.1)
    assert c.delay == ConstantDelay(0.05) and c.loss == BernoulliLoss(0.1)
    assert NetworkConfig().delay == ConstantDelay(0.0) and NetworkConfig().loss == NoLoss()
    # a table without a kind: constant delay, Bernoulli loss (so --set network.delay.value works)
    c = NetworkConfig.from_dict({"delay": {"value": 0.02}, "loss": {"p": 0.3}})
    assert c.delay == ConstantDelay(0.02) and c.loss == BernoulliLoss(0.3)
    assert set(delay_kinds()) >= {"constant", "sinusoid", "uniform"}
    assert set(loss_kinds()) >= {"none", "bernoulli", "gilbert-elliott"}


def test_each_family_registers_its_own_kinds() -> None:
    from dataclasses import dataclass

    from mrms.network import Delay, Loss

    # each family refuses a second class for one of its kinds, naming the first
    with pytest.raises(TypeError, match=r"loss kind 'bernoulli' is already used by "
                       r"mrms\.network\.models\.BernoulliLoss"):
        @dataclass(frozen=True)
        class Other(Loss):
            kind = "bernoulli"
    with pytest.raises(TypeError, match=r"delay kind 'uniform' is already used by "):
        @dataclass(frozen=True)
        class OtherDelay(Delay):
            kind = "uniform"

    @dataclass(frozen=True)
    class Kept(Delay, register=False):
        kind = "kept-out"
    assert "kept-out" not in delay_kinds() and "uniform" not in loss_kinds()
    assert UniformDelay(0.0, 0.1).to_dict() == {"kind": "uniform", "min": 0.0, "max": 0.1}
    assert GilbertElliottLoss(p_good_bad=0.1).to_dict()["kind"] == "gilbert-elliott"


def test_round_trip_through_the_table() -> None:
    c = NetworkConfig(
        delay={"kind": "sinusoid", "mean": 0.02, "amplitude": 0.01, "frequency": 0.5},
        loss={"kind": "gilbert-elliott", "p_good_bad": 0.05, "p_bad_good": 0.4},
        schedule={"graphs": [[[0, 1], [1, 2]], [[0, 2]]], "dwell": 0.5, "order": "random",
                  "window": 2.0, "failures": [{"edge": [0, 1], "at": 1.0, "until": 2.0},
                                              {"edge": [1, 2], "at": 3.0}],
                  "on_down": "forget"},
        trigger={"threshold": 0.01, "relative": 0.1, "leader": True},
        edges=[{"edge": [0, 1], "delay": {"kind": "uniform", "min": 0.0, "max": 0.1}},
               {"edge": [1, 2], "loss": 0.5}],
        seed=7)
    back = NetworkConfig.from_dict(c.to_dict())
    assert back == c
    assert back.channel((0, 1)) == (UniformDelay(0.0, 0.1), c.loss)
    assert back.channel((1, 2)) == (c.delay, BernoulliLoss(0.5))
    assert back.channel((0, 2)) == (c.delay, c.loss)
    assert c.max_delay == pytest.approx(0.1)


def test_is_ideal() -> None:
    assert NetworkConfig().is_ideal
    assert NetworkConfig(delay=0.0, loss=0.0, schedule={}).is_ideal
    assert NetworkConfig(loss={"kind": "gilbert-elliott", "p_good_bad": 0.0}).is_ideal
    assert not NetworkConfig(delay=1e-6).is_ideal
    assert not NetworkConfig(loss=1e-6).is_ideal
    assert not NetworkConfig(trigger={}).is_ideal          # a trigger, even of threshold 0
    assert not NetworkConfig(edges=[{"edge": [0, 1], "delay": 0.1}]).is_ideal
    assert not NetworkConfig(schedule={"failures": [{"edge": [0, 1], "at": 1.0}]}).is_ideal


def test_loss_rates() -> None:
    assert BernoulliLoss(0.2).rate == 0.2
    ge = GilbertElliottLoss(p_good_bad=0.1, p_bad_good=0.3, loss_good=0.0, loss_bad=1.0)
    assert ge.rate == pytest.approx(0.1 / 0.4)
    assert SinusoidDelay(mean=0.1, amplitude=0.05).bounds == pytest.approx((0.05, 0.15))


@pytest.mark.parametrize(("table", "match"), [
    ({"delai": 0.1}, r"network: unknown key 'delai' \(did you mean 'delay'\?\)"),
    ({"delay": -0.1}, r"network\.delay\.value must be a finite number >= 0 \[s\], got -0\.1"),
    ({"delay": "fast"}, r"network\.delay must be a delay in seconds or a table"),
    ({"delay": {"kind": "sinus"}}, r"network\.delay\.kind must be one of .*did you mean "
                                   r"'sinusoid'"),
    ({"delay": {"kind": "sinusoid", "mean": 0.1, "amplitude": 0.2}},
     r"network\.delay\.amplitude \(0\.2\) must not exceed network\.delay\.mean"),
    ({"delay": {"kind": "sinusoid", "mean": 0.1, "frequency": 0}},
     r"network\.delay\.frequency must be a finite number > 0 \[Hz\]"),
    ({"delay": {"kind": "uniform", "min": 0.2, "max": 0.1}},
     r"network\.delay\.max \(0\.1\) must be >= network\.delay\.min"),
    ({"delay": {"kind": "constant", "mean": 1}}, r"network\.delay: unknown key 'mean' for delay "
                                                 r"kind 'constant'"),
    ({"loss": 1.5}, r"network\.loss\.p must be a finite number in \[0, 1\], got 1\.5"),
    ({"loss": {"kind": "gilbert-elliott", "p_bad_good": 0.0}},
     r"network\.loss\.p_bad_good must be a finite number in \(0, 1\]"),
    ({"loss": True}, r"network\.loss must be a loss probability or a table"),
    ({"seed": -1}, r"network\.seed must be an integer >= 0"),
    ({"trigger": {"threshold": -1}}, r"network\.trigger\.threshold must be a finite number >= 0"),
    ({"trigger": {"leader": 1}}, r"network\.trigger\.leader must be true or false"),
    ({"trigger": {"treshold": 0.1}}, r"network\.trigger: unknown key 'treshold' \(did you mean "
                                     r"'threshold'\?\)"),
    ({"schedule": {"graphs": [[[0, 1]]]}}, r"network\.schedule\.dwell is required with graphs"),
    ({"schedule": {"dwell": 1.0}}, r"network\.schedule\.dwell needs network\.schedule\.graphs"),
    ({"schedule": {"graphs": [[[0, 1]]], "dwell": 0}},
     r"network\.schedule\.dwell must be a finite number > 0 \[s\]"),
    ({"schedule": {"graphs": [[[0, 1], [0, 1]]], "dwell": 1}},
     r"network\.schedule\.graphs\[0\] lists an edge twice"),
    ({"schedule": {"graphs": [[[0, 1, 2]]], "dwell": 1}},
     r"network\.schedule\.graphs\[0\]\[0\] must be an edge \[sender, receiver\]"),
    ({"schedule": {"graphs": [[[1, 0]]], "dwell": 1}},
     r"receiver >= 1 \(a follower\)"),
    ({"schedule": {"graphs": "all", "dwell": 1}}, r"network\.schedule\.graphs must be a list"),
    ({"schedule": {"graphs": [[[0, 1]]], "dwell": 1, "order": "cycle"}},
     r"network\.schedule\.order must be one of \['cyclic', 'random'\].*did you mean 'cyclic'"),
    ({"schedule": {"on_down": "drop"}}, r"network\.schedule\.on_down must be one of "
                                        r"\['hold', 'forget'\]"),
    ({"schedule": {"failures": [{"edge": [0, 1], "at": 2.0, "until": 1.0}]}},
     r"network\.schedule\.failures\[0\]\.until \(1\.0\) must be later than "
     r"network\.schedule\.failures\[0\]\.at \(2\.0\)"),
    ({"schedule": {"failures": [{"edge": [0, 1]}]}}, r"network\.schedule\.failures\[0\]"),
    ({"edges": [{"edge": [0, 1]}]}, r"network\.edges\[0\]\.edge \[0, 1\]: give its 'delay', its "
                                    r"'loss' or both"),
    ({"edges": [{"edge": [0, 1], "delay": 0.1}, {"edge": [0, 1], "loss": 0.1}]},
     r"network\.edges\[1\]: edge \[0, 1\] is already given in network\.edges\[0\]"),
    ({"edges": {"edge": [0, 1]}}, r"network\.edges must be a list of tables"),
    # a string is refused as a whole, not read letter by letter
    ({"edges": "0-1"}, r"network\.edges must be a list of tables \{edge, delay, loss\}, "
                       r"got '0-1'"),
    ({"schedule": {"failures": "0-1"}},
     r"network\.schedule\.failures must be a list of tables \{edge, at, until\}, got '0-1'"),
    ({"schedule": {"graphs": [{"edge": [0, 1]}], "dwell": 1}},
     r"network\.schedule\.graphs\[0\] must be a list of edges \[sender, receiver\]"),
    ({"delay": "10ms"}, r"network\.delay must be a delay in seconds or a table with a 'kind' "
                        r"\(\['constant', "),
    ({"loss": [0.1]}, r"network\.loss must be a loss probability or a table with a 'kind'"),
])
def test_refusals_name_the_key(table: dict, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        NetworkConfig.from_dict(table)


def test_python_objects_are_accepted_as_they_are() -> None:
    sched = Schedule(graphs=[[(0, 1)]], dwell=0.1)
    trig = Trigger(threshold=0.5)
    ch = EdgeChannel(edge=(0, 1), delay=ConstantDelay(0.2))
    c = NetworkConfig(delay=UniformDelay(0.0, 0.01), schedule=sched, trigger=trig, edges=[ch])
    assert c.schedule is sched and c.trigger is trig and c.edges == (ch,)
    assert c.max_delay == 0.2
    assert sched.window_s == pytest.approx(0.1)
    assert Schedule().window_s is None and Schedule().is_static


def test_delay_samples_stay_in_bounds() -> None:
    t = np.linspace(0.0, 10.0, 1001)
    u = np.random.default_rng(0).random(t.size)
    for d in (ConstantDelay(0.1), SinusoidDelay(mean=0.1, amplitude=0.1, frequency=2.0),
              UniformDelay(0.02, 0.08)):
        x = d.sample(t, u)
        lo, hi = d.bounds
        assert np.all(x >= lo - 1e-15) and np.all(x <= hi + 1e-15)
        assert np.all(x >= 0.0)
