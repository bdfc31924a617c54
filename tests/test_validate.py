"""mrms._validate: one message catalogue, key paths, suggestions; the registries.

The checks of every package go through :mod:`mrms._validate`, so their
messages read alike (``KEY must be a finite number > 0, got VALUE``), name the
key path where the value sits in an experiment, list every valid choice and
suggest the closest one to a misspelt name.
"""

from __future__ import annotations

import dataclasses
import re
from typing import Any, ClassVar

import numpy as np
import pytest

from mrms import _validate as v
from mrms.errors import ConfigError, DimensionError, TopologyError


# ------------------------------------------------------------------ the catalogue
@pytest.mark.parametrize(("call", "message"), [
    (lambda: v.real(-1, "sim.dt", 0, low_open=True), "sim.dt must be a finite number > 0, got -1"),
    (lambda: v.real(float("nan"), "a", 0), "a must be a finite number >= 0, got nan"),
    (lambda: v.real(True, "a"), "a must be a finite number, got True"),
    (lambda: v.real("1", "a", 0, 1, low_open=True), "a must be a finite number in (0, 1], got '1'"),
    (lambda: v.real(-2, "g", 0, unit="m/s²"), "g must be a finite number >= 0 [m/s²], got -2"),
    (lambda: v.real("x", "h", unit="rad", finite=False), "h must be a number [rad], got 'x'"),
    (lambda: v.integer(2.5, "n", 1), "n must be an integer >= 1, got 2.5"),
    (lambda: v.integer(True, "n", 1, 64), "n must be an integer in [1, 64], got True"),
    (lambda: v.reals([1.0, -2.0], "kp", 0, low_open=True),
     "kp must be finite numbers > 0, got kp[1] = -2.0"),
    (lambda: v.reals(np.array(-1.0), "kp", 0, low_open=True),
     "kp must be a finite number > 0, got -1.0"),
    (lambda: v.reals("abc", "kp"), "kp must be a number or a list of numbers, got 'abc'"),
    (lambda: v.reals([[1.0]], "w", ndim=1),
     "w must be a number or a flat list of numbers, got shape (1, 1)"),
    (lambda: v.reals([[1.0, np.inf]], "kp", index_note=lambda i: f"follower {i[0] + 1}"),
     "kp must be finite numbers, got kp[0, 1] = inf (follower 1)"),
    (lambda: v.boolean(1, "flag"), "flag must be true or false, got 1"),
    (lambda: v.string(3, "name"), "name must be a string, got 3"),
    (lambda: v.string("", "arms[0]", empty=False), "arms[0] must not be empty"),
    (lambda: v.strings("a", "lock"), "lock must be a list of strings, got 'a'"),
    (lambda: v.table(3, "sim"), "sim must be a table, got 3"),
    (lambda: v.choice("rk5", "sim.integrator", ("rk4", "euler")),
     "sim.integrator must be one of ['rk4', 'euler'], got 'rk5' (did you mean 'rk4'?)"),
    (lambda: v.choice(3, "k", ("a",)), "k must be one of ['a'], got 3"),
    (lambda: v.known_keys({"kpp": 1, "zz": 2}, "controller", ("kp", "kv")),
     "controller: unknown keys 'kpp' (did you mean 'kp'?), 'zz'; valid keys: ['kp', 'kv']"),
    (lambda: v.known_keys({"x": 1}, "", ("a",), where="for kind 'k'"),
     "unknown key 'x' for kind 'k'; valid keys: ['a']"),
    (lambda: v.required_keys({}, "t", ("a", "b")), "t: missing keys ['a', 'b']"),
    (lambda: v.required_keys({"a": 1}, "t", ("a", "b"), where="for kind 'k'"),
     "t: missing key 'b' for kind 'k'"),
])
def test_messages(call: Any, message: str) -> None:
    with pytest.raises(ConfigError) as info:
        call()
    assert str(info.value) == message


def test_checks_return_converted_values_and_take_an_error_class() -> None:
    assert v.real(np.float32(0.5), "a", 0) == 0.5 and isinstance(v.real(1, "a"), float)
    assert v.integer(np.int64(3), "n", 1) == 3 and type(v.integer(np.int64(3), "n")) is int
    assert v.reals([1, 2], "x").dtype == np.float64
    assert v.strings(["a"], "x") == ("a",)
    with pytest.raises(TopologyError, match=r"^topology\.n must be an integer >= 1, got 0$"):
        v.integer(0, "topology.n", 1, error=TopologyError)


def test_suggestions() -> None:
    assert v.suggest("controler", ["controller", "sim"]) == " (did you mean 'controller'?)"
    assert v.suggest("zzz", ["controller", "sim"]) == ""
    assert v.suggest(3, ["a"]) == ""


# ------------------------------------------------------------ key paths, scopes
def test_join_key_and_scope() -> None:
    assert v.join("arms", 0, "urdf") == "arms[0].urdf"
    assert v.join("", "sim", "dt") == "sim.dt"
    assert v.key("rbf", "width") == "rbf.width"
    with v.scope("controller.rbf_f"):
        assert v.key("rbf", "width") == "controller.rbf_f.width"
        with v.scope("x"):
            assert v.key("rbf", "width") == "x.width"
        assert v.key("rbf") == "controller.rbf_f"
    assert v.key("rbf", "width") == "rbf.width"


def test_at_names_the_key_and_keeps_library_error_classes() -> None:
    with pytest.raises(ConfigError, match=r"^sim: bad$"):
        with v.at("sim"):
            raise ValueError("bad")
    with pytest.raises(TopologyError, match=r"^topology: no tree$") as info:
        with v.at("topology"):
            raise TopologyError("no tree")
    assert isinstance(info.value.__cause__, TopologyError)
    with pytest.raises(ConfigError, match=r"^topology: no tree$") as info2:
        with v.at("topology", config_error=True):
            raise TopologyError("no tree")
    assert type(info2.value) is ConfigError
    with pytest.raises(DimensionError, match=r"^sim\.dt has 2 entries$"):
        with v.at("sim"):
            raise DimensionError("sim.dt has 2 entries")  # already named: unchanged


def test_from_table_checks_keys_and_values_under_the_key() -> None:
    from mrms.control.rbf import RBFSpec

    spec = v.from_table(RBFSpec, {"width": [1, 2], "n_nodes": 3}, "controller.rbf_f")
    assert spec.width == (1.0, 2.0) and spec.n_nodes == 3
    with pytest.raises(ConfigError, match=r"^controller\.rbf_f: unknown key 'nodes' \(did you "
                                          r"mean 'n_nodes'\?\); valid keys: \['layout'"):
        v.from_table(RBFSpec, {"nodes": 3}, "controller.rbf_f")
    with pytest.raises(ConfigError, match=r"^controller\.rbf_l\.width must be a finite number "
                                          r"> 0, got -1$"):
        v.from_table(RBFSpec, {"width": -1}, "controller.rbf_l")
    with pytest.raises(ConfigError, match=r"^rbf\.width must be a finite number > 0, got -1$"):
        RBFSpec(width=-1)


def test_to_table_is_the_way_back_of_from_table() -> None:
    """Unset fields are left out, the rest as the caller's ``plain`` writes them; the
    configs that use it round-trip."""
    from mrms.control.neuro import NeuroSyncConfig
    from mrms.control.rbf import RBFSpec

    @dataclasses.dataclass(frozen=True)
    class Box:
        size: tuple[float, ...] = (1.0, 2.0)
        label: str | None = None

    seen: list[str] = []

    def plain(name: str, value: Any) -> Any:
        seen.append(name)
        return list(value) if isinstance(value, tuple) else value

    assert v.to_table(Box(), plain) == {"size": [1.0, 2.0]} and seen == ["size"]
    assert v.to_table(Box(label="x"), plain) == {"size": [1.0, 2.0], "label": "x"}
    assert v.from_table(Box, v.to_table(Box(label="x"), plain), "box") == Box(label="x")
    spec = RBFSpec(width=(1.0, 2.0), n_nodes=3)
    assert spec.to_dict()["width"] == [1.0, 2.0] and "input_scale" not in spec.to_dict()
    assert v.from_table(RBFSpec, spec.to_dict(), "rbf") == spec
    cfg = NeuroSyncConfig(kp=(1.0, 2.0), gamma_f=3.0, rbf_f=spec)
    d = cfg.to_dict()
    assert d["kp"] == [1.0, 2.0] and d["rbf_f"] == spec.to_dict() and "kv" not in d
    assert d["rate"] == "direct" and d["sweeps"] == 50


# --------------------------------------------------- suggestions where users type
def test_misspelt_scenario_key_kind_and_arm_get_suggestions() -> None:
    from mrms.errors import ArmNotFoundError
    from mrms.robots import load_arm
    from mrms.scenarios import get_scenario

    with pytest.raises(ConfigError, match=r"unknown scenario 'paper-cas1' \(did you mean "
                                          r"'paper-case1'\?\); built-in scenarios: paper-case1"):
        get_scenario("paper-cas1")
    exp = get_scenario("paper-case1")
    with pytest.raises(ConfigError, match=r"--set controler\.kp: unknown key 'controler' \(did "
                                          r"you mean 'controller'\?\); valid keys: \['name'"):
        exp.with_overrides(["controler.kp=3"])
    with pytest.raises(ArmNotFoundError, match=r"unknown arm 'pnada' \(did you mean 'panda'\?\)"):
        load_arm("pnada")


def test_every_trajectory_kind_is_listed_with_a_suggestion() -> None:
    from mrms.scenarios import get_scenario, run_experiment

    exp = get_scenario("paper-case1").with_overrides(["trajectory.kind=sinusiod",
                                                      "sim.duration=0.01"])
    with pytest.raises(ConfigError) as info:
        run_experiment(exp)
    assert str(info.value) == (
        "trajectory.kind must be one of ['around-home', 'multisine', 'paper', 'sinusoid', "
        "'viapoints'], got 'sinusiod' (did you mean 'sinusoid'?)")


def test_unknown_uncertainty_kind_lists_and_suggests() -> None:
    from mrms.plant import uncertainty_from_dict

    with pytest.raises(ConfigError, match=r"^uncertainty\[0\]\.kind must be one of "
                                          r"\['disturbance', .*got 'tip-paylod' \(did you mean "
                                          r"'tip-payload'\?\)$"):
        uncertainty_from_dict({"kind": "tip-paylod"}, key="uncertainty[0]")


# ------------------------------------------------------------------- registries
def test_a_new_law_is_one_class_found_by_name() -> None:
    from mrms.control import PDController, controller_from_dict, controller_names
    from mrms.control.base import _REGISTRY
    from mrms.control.baselines import ConsensusConfig

    assert {"neuro", "pd", "oracle", "conventional"} <= set(controller_names())

    @dataclasses.dataclass(frozen=True)
    class HalfConfig(ConsensusConfig):
        half: float = 0.5

    class Half(PDController):
        name: ClassVar[str] = "test-half"
        config_class: ClassVar[type[Any] | None] = HalfConfig

    try:
        assert "test-half" in controller_names()
        law = controller_from_dict({"name": "test-half", "kp": 3.0, "half": 0.25})
        assert isinstance(law, Half) and law.config.half == 0.25 and law.kp_value == 3.0
        with pytest.raises(ConfigError, match=r"^controller: unknown key 'hlf' \(did you mean "
                                              r"'half'\?\) for 'test-half'"):
            controller_from_dict({"name": "test-half", "hlf": 1})
        with pytest.raises(TypeError, match=r"controller name 'test-half' is already used"):
            type("Other", (PDController,), {"name": "test-half"})
    finally:
        del _REGISTRY["test-half"]
    with pytest.raises(ConfigError, match=r"^controller\.name must be one of \['conventional', "
                                          r"'neuro', 'oracle', 'pd'\], got 'nero' \(did you "
                                          r"mean 'neuro'\?\)$"):
        controller_from_dict({"name": "nero"})


def test_a_new_trajectory_recipe_is_one_registration() -> None:
    from mrms.trajectories import Sinusoid, TrajectoryKind, register_kind, trajectory_from_dict
    from mrms.trajectories.base import _KINDS

    register_kind(TrajectoryKind(
        name="test-still", keys=("at",), required=("at",), needs_arm=False,
        build=lambda p, arm: Sinusoid(p["at"], 0.0, 1.0, dof=2), description="test"))
    try:
        traj = trajectory_from_dict({"kind": "test-still", "at": 0.5})
        assert traj.evaluate(3.0)[0].tolist() == [0.5, 0.5]
        with pytest.raises(ConfigError, match=r"^trajectory: missing key 'at' for kind "
                                              r"'test-still'$"):
            trajectory_from_dict({"kind": "test-still"})
    finally:
        del _KINDS["test-still"]


def test_registered_classes_can_opt_out() -> None:
    from mrms.plant.uncertainty import Uncertainty, uncertainty_kinds

    @dataclasses.dataclass(frozen=True)
    class Quiet(Uncertainty, register=False):
        kind: ClassVar[str] = "test-quiet"

    assert "test-quiet" not in uncertainty_kinds()


def test_finite_tree_names_the_path_and_visits_parents_first() -> None:
    seen: list[tuple[str, int]] = []
    v.finite_tree({"a": [1.0, (2, {"b": 3.0})]}, each=lambda node, where, depth:
                  seen.append((where, depth)))
    assert seen == [("value", 0), ("a", 1), ("a[0]", 2), ("a[1]", 2), ("a[1][0]", 3),
                    ("a[1][1]", 3), ("a[1][1].b", 4)]
    with pytest.raises(ConfigError, match=r"^a\[1\]\[1\]\.b must be finite, got -inf$"):
        v.finite_tree({"a": [1.0, (2, {"b": float("-inf")})]})
    with pytest.raises(ConfigError, match=r"^the file must be finite, got nan$"):
        v.finite_tree(float("nan"), root="the file")


def test_experiment_and_toml_reader_share_the_finite_check() -> None:
    from mrms.scenarios.builtin import get_scenario
    from mrms.scenarios.experiment import Experiment
    from mrms.scenarios.toml_io import load_experiment_text

    data = get_scenario("paper-case1").to_dict()
    data["controller"]["kp"] = float("nan")
    with pytest.raises(ConfigError, match=r"^controller\.kp must be finite, got nan$"):
        Experiment.from_dict(data)
    with pytest.raises(ConfigError, match=r"^e\.toml: controller\.kp must be finite, got nan$"):
        load_experiment_text('name = "x"\n[controller]\nkp = nan\n', source="e.toml")


@pytest.mark.parametrize(("name", "raw", "note"), [
    ("joints", "lots", ""), ("joints", "0", ""), ("joints", "2.5", ""), ("followers", "-3", ""),
    ("memory", "abc", " (bytes; K/M/G/KiB/MiB/GiB suffixes are understood)"),
    ("memory", "0G", " (bytes; K/M/G/KiB/MiB/GiB suffixes are understood)"),
])
def test_limit_variables_are_refused_in_the_catalogue_wording(
        monkeypatch: pytest.MonkeyPatch, name: str, raw: str, note: str) -> None:
    """An ``MRMS_MAX_*`` variable says what :func:`mrms._validate.integer` says of a
    count: "must be an integer >= 1"."""
    from mrms import limits

    env = limits.LIMITS[name].env
    monkeypatch.setenv(env, raw)
    with pytest.raises(ConfigError, match=f"^{env} must be an integer >= 1"
                                          f"{re.escape(note)}, got '{re.escape(raw)}'$"):
        limits.get(name)
