"""Grid syntax, the product order and deterministic seeds."""

from __future__ import annotations

import numpy as np
import pytest

from mrms.errors import ConfigError
from mrms.scenarios import get_scenario
from mrms.sweep import GridAxis, Sweep, parse_grid
from mrms.sweep.grid import MAX_AXIS_VALUES


@pytest.fixture(scope="module")
def base():
    return get_scenario("paper-case1").with_overrides(["sim.duration=0.2", "sim.dt=0.005"])


@pytest.mark.parametrize(("text", "values"), [
    ("controller.kp=0.5:6:0.5", tuple(0.5 * k for k in range(1, 13))),  # b lands: included
    ("x=0.1:0.3:0.1", (0.1, 0.2, 0.3)),  # decimal arithmetic, not 0.30000000000000004
    ("x=0:1:0.3", (0.0, 0.3, 0.6, 0.9)),  # b off the grid: stops below it
    ("x=1:10:3", (1, 4, 7, 10)),  # integers stay integers
    ("x=2:2:1", (2,)),
    ("x = 1e-3 : 3e-3 : 1e-3", (0.001, 0.002, 0.003)),
    ("controller.kv=5,10,20", (5, 10, 20)),
    ("sim.integrator=rk4,euler", ("rk4", "euler")),
    ('x="a,b"', ("a,b",)),
    ("controller.kp=[1,2], [3, 4],5", ([1, 2], [3, 4], 5)),
    ("x=true,false", (True, False)),
    ("x=3", (3,)),
])
def test_parse_grid(text: str, values: tuple) -> None:
    axis = parse_grid(text)
    assert axis.values == values
    assert [type(v) for v in axis.values] == [type(v) for v in values]


@pytest.mark.parametrize(("text", "pattern"), [
    ("controller.kp", r"--grid expects KEY=a:b:step or KEY=v1,v2,\.\.\., got 'controller\.kp'"),
    ("x=", r"--grid x: no values after '='"),
    ("x=1:2", r"--grid x: a range is a:b:step \(three numbers\), got '1:2'"),
    ("x=a:b:c", r"--grid x: range bounds and step must be numbers"),
    ("x=0:1:0", r"--grid x: the step must be > 0, got 0"),
    ("x=0:1:-0.5", r"--grid x: the step must be > 0"),
    ("x=2:1:0.5", r"--grid x: empty range '2:1:0\.5' \(b < a\)"),
    ("x=0:1:inf", r"--grid x: range bounds and step must be finite"),
    ("x=0:1e9:1", rf"--grid x: range '0:1e9:1' has \d+ values; at most {MAX_AXIS_VALUES}"),
    ("x=1,,2", r"--grid x: empty item in the list"),
    ("x=1,2,1", r"--grid x: value 1 appears twice"),
    ("seed=1,2", r"--grid seed: not sweepable; use --seeds"),
    ("initial.seed=1,2", r"--grid initial\.seed: not sweepable; use --seeds"),
    ("a b=1", r"--grid: key must be a dotted path"),
])
def test_parse_grid_errors(text: str, pattern: str) -> None:
    with pytest.raises(ConfigError, match=pattern):
        parse_grid(text)


def test_product_order_and_indices(base) -> None:
    sweep = Sweep(base, (parse_grid("controller.kp=1,2"), parse_grid("controller.kv=5,10,20")),
                  seeds=2)
    runs = sweep.points()
    assert sweep.n_runs == len(runs) == 12
    assert [r.point for r in runs] == list(range(12))
    assert [(r.params["controller.kp"], r.params["controller.kv"], r.replica)
            for r in runs[:4]] == [(1, 5, 0), (1, 5, 1), (1, 10, 0), (1, 10, 1)]
    exp = sweep.experiment(runs[5])
    assert (exp.controller["kp"], exp.controller["kv"]) == (1, 20)
    assert (exp.seed, exp.initial["seed"]) == (runs[5].seed, runs[5].initial_seed)


def test_seeds_are_spawned_per_replica_and_shared_across_points(base) -> None:
    sweep = Sweep(base, (parse_grid("controller.kp=1,2,3"),), seeds=4, base_seed=7)
    runs = sweep.points()
    children = np.random.SeedSequence(7).spawn(4)
    for r in runs:
        expect = children[r.replica].generate_state(2, dtype=np.uint32)
        assert (r.seed, r.initial_seed) == (int(expect[0]), int(expect[1]))
    # common random numbers: replica k has the same plants at every gain
    assert {(r.seed, r.initial_seed) for r in runs if r.replica == 1} == {
        (runs[1].seed, runs[1].initial_seed)}
    assert len({r.seed for r in runs}) == 4


def test_independent_seeds_differ_at_every_point(base) -> None:
    sweep = Sweep(base, (parse_grid("controller.kp=1,2,3"),), seeds=2, independent_seeds=True)
    runs = sweep.points()
    assert len({r.seed for r in runs}) == len(runs) == 6
    children = np.random.SeedSequence(base.seed).spawn(6)
    assert runs[4].seed == int(children[4].generate_state(2, dtype=np.uint32)[0])


def test_without_seeds_the_experiment_keeps_its_own(base) -> None:
    exp = base.with_overrides(["seed=11", "initial.seed=5"])
    runs = Sweep(exp, (parse_grid("controller.kp=1,2"),)).points()
    assert [(r.seed, r.initial_seed, r.replica) for r in runs] == [(11, 5, 0), (11, 5, 0)]
    assert Sweep(base).points()[0].initial_seed == 1  # InitialConditions' default


def test_check_names_bad_keys_and_values(base) -> None:
    with pytest.raises(ConfigError, match=r"^--grid controller\.kpp=1: controller: unknown key "
                                          r"'kpp' \(did you mean 'kp'\?\)"):
        Sweep(base, (parse_grid("controller.kpp=1,2"),)).check()
    with pytest.raises(ConfigError, match=r"^--grid sim\.dtt=0\.1: sim: unknown key 'dtt'"):
        Sweep(base, (parse_grid("sim.dtt=0.1"),)).check()
    with pytest.raises(ConfigError, match=r"^--grid bogus\.x=1: .*unknown key 'bogus'"):
        Sweep(base, (parse_grid("bogus.x=1"),)).check()
    with pytest.raises(ConfigError, match=r"^--grid controller\.kp=-1: controller\.kp must be a "
                                          r"finite number > 0"):
        Sweep(base, (parse_grid("controller.kp=2,-1"), parse_grid("controller.kv=5"))).check()
    with pytest.raises(ConfigError, match=r"^--grid sim\.integrator=rk5: sim\.integrator must be"):
        Sweep(base, (parse_grid("sim.integrator=rk4,rk5"),)).check()
    # each value fine alone, the combination not: dt > duration
    with pytest.raises(ConfigError, match=r"^--grid sim\.duration=0\.01, sim\.dt=0\.02: "
                                          r"sim\.dt \(0\.02\) must not exceed sim\.duration"):
        Sweep(base, (parse_grid("sim.duration=0.2,0.01"), parse_grid("sim.dt=0.005,0.02"))).check()


@pytest.mark.parametrize(("kwargs", "pattern"), [
    ({"seeds": 0}, r"--seeds must be an integer >= 1, got 0"),
    ({"base_seed": -1}, r"--base-seed must be an integer >= 0, got -1"),
    ({"axes": (GridAxis("x", (1,)), GridAxis("x", (2,)))}, r"keys given more than once: \['x'\]"),
    ({"axes": tuple(GridAxis(f"k{i}", tuple(range(100))) for i in range(4))},
     r"the sweep has 100000000 runs; at most"),
])
def test_sweep_errors(base, kwargs: dict, pattern: str) -> None:
    with pytest.raises(ConfigError, match=pattern):
        Sweep(base, **kwargs)
