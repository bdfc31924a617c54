"""The public API: what the top level exports, explicit sorted ``__all__``, ``simulate``'s
keywords, the leader's ``kv`` (``kd`` deprecated), config objects for every law, and
every docstring example runs (doctest)."""

from __future__ import annotations

import doctest
import importlib
import inspect
import pkgutil
import warnings
from typing import Any

import pytest

import mrms


def _isort_key(name: str) -> tuple[int, str]:
    return (0 if name.isupper() else 1 if name[:1].isupper() else 2, name)


def _packages() -> list[Any]:
    return [importlib.import_module(m.name) for m in pkgutil.walk_packages(mrms.__path__, "mrms.")
            if m.ispkg]


def test_the_top_level_exports_what_the_readme_and_guide_use() -> None:
    needed = {"Controller", "Disturbance", "InitialConditions", "LeaderConfig", "TeamState",
              "run_experiment", "Sinusoid", "MultiSine", "ViaPoints", "Trajectory",
              "around_home", "simulate", "Simulator", "load_arm", "Team", "Topology",
              "NeuroSyncController", "NeuroSyncConfig", "PDController", "ConsensusConfig",
              "SimConfig", "Result", "get_scenario", "Experiment"}
    assert needed <= set(mrms.__all__)
    assert list(mrms.__all__) == sorted(mrms.__all__, key=_isort_key)
    assert all(hasattr(mrms, name) for name in mrms.__all__)


@pytest.mark.parametrize("module", _packages(), ids=lambda m: m.__name__)
def test_every_package_has_an_explicit_sorted_all(module: Any) -> None:
    names = getattr(module, "__all__", None)
    assert names is not None, f"{module.__name__} has no __all__"
    assert list(names) == sorted(names, key=_isort_key), module.__name__
    missing = [n for n in names if not hasattr(module, n)]
    assert not missing, f"{module.__name__}.__all__ names what it does not define: {missing}"


def test_simulate_spells_out_its_keywords() -> None:
    params = inspect.signature(mrms.simulate).parameters
    for name in ("sim", "leader", "initial", "observer", "mode", "threads", "network"):
        assert params[name].kind is inspect.Parameter.KEYWORD_ONLY, name
        assert params[name].annotation is not inspect.Parameter.empty, name
    assert "Args:" in (mrms.simulate.__doc__ or "")
    assert not any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())


def test_the_leader_gain_is_kv_and_kd_is_deprecated() -> None:
    cfg = mrms.LeaderConfig(kp=300.0, kv=30.0)
    assert cfg.to_dict() == {"mode": "computed-torque", "kp": 300.0, "kv": 30.0}
    with pytest.warns(DeprecationWarning, match="leader.kd is deprecated"):
        old = mrms.LeaderConfig(kd=25.0)
    assert old.kv == 25.0
    with pytest.warns(DeprecationWarning, match="leader.kd is deprecated"):
        assert old.kd == 25.0
    with pytest.raises(mrms.ConfigError, match="give kv only"):
        mrms.LeaderConfig(kv=1.0, kd=2.0)
    with pytest.warns(DeprecationWarning), pytest.raises(
            mrms.ConfigError, match=r"leader\.kv must be a finite number > 0, got True"):
        mrms.LeaderConfig(kd=True)  # type: ignore[arg-type]
    exp = mrms.get_scenario("paper-case1").with_overrides(["leader.kd=30", "sim.duration=0.01"])
    with pytest.warns(DeprecationWarning, match="leader.kd is deprecated"):
        result = mrms.run_experiment(exp)
    assert result.metadata["leader"]["kv"] == 30


def test_every_law_takes_a_config_object() -> None:
    from mrms.control import controller_class, controller_names

    for name in controller_names():
        cls = controller_class(name)
        assert cls.config_class is not None, name
        config = cls.config_class(kp=3.0)
        law = cls(config)
        assert law.config == config
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert mrms.PDController(kp=3.0).config == mrms.ConsensusConfig(kp=3.0)
    with pytest.raises(TypeError, match="takes a ConsensusConfig"):
        mrms.PDController(mrms.NeuroSyncConfig())


def _modules_with_examples() -> list[str]:
    out = []
    for m in pkgutil.walk_packages(mrms.__path__, "mrms."):
        spec = importlib.util.find_spec(m.name)
        origin = getattr(spec, "origin", None)
        if origin and origin.endswith(".py") and ">>>" in open(origin, encoding="utf-8").read():
            out.append(m.name)
    return ["mrms", *out] if ">>>" in (mrms.__doc__ or "") else out


@pytest.mark.parametrize("name", _modules_with_examples())
def test_docstring_examples_run(name: str) -> None:
    module = importlib.import_module(name)
    failures, tried = doctest.testmod(module, optionflags=doctest.ELLIPSIS, verbose=False)
    assert failures == 0, f"{name}: {failures} of {tried} examples failed"


@pytest.mark.parametrize("name", ["mrms", "mrms.sim.simulator", "mrms._validate",
                                  "mrms.control.base", "mrms.trajectories.base"])
def test_the_main_entry_points_have_examples_that_run(name: str) -> None:
    failures, tried = doctest.testmod(importlib.import_module(name), verbose=False)
    assert tried >= 2 and failures == 0, (name, tried, failures)
