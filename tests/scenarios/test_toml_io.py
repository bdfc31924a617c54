"""Experiment files: TOML round trips, bit-identical reruns, one message test per error class."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mrms.cli.main import main
from mrms.errors import ConfigError
from mrms.results.result import ARRAY_KEYS, Result
from mrms.scenarios import SCENARIOS, get_scenario, run_experiment, toml_io
from mrms.scenarios.experiment import Experiment
from mrms.scenarios.toml_io import (
    MAX_ARRAY_ITEMS,
    MAX_FILE_BYTES,
    check_experiment,
    dump_experiment,
    expand_defaults,
    load_experiment_file,
    load_experiment_text,
)

ROOT = Path(__file__).resolve().parents[2]
SHORT = ["sim.duration=0.1", "sim.dt=0.005"]


def _same_arrays(a: Result, b: Result) -> None:
    for key in ARRAY_KEYS:
        x, y = getattr(a, key), getattr(b, key)
        assert x.shape == y.shape, key
        assert np.array_equal(x, y, equal_nan=True), f"{key} differs"


# ---------------------------------------------------------------- round trips
@pytest.mark.parametrize("name", list(SCENARIOS))
def test_every_builtin_scenario_round_trips_through_toml(name: str) -> None:
    exp = SCENARIOS[name]
    assert load_experiment_text(dump_experiment(exp), build=False) == exp


def test_dump_is_readable_toml_with_tables() -> None:
    text = dump_experiment(get_scenario("paper-case1"))
    assert text.startswith("# mrms experiment 'paper-case1'")
    for header in ("[topology]", "[controller]", "[trajectory]", "[[uncertainty]]", "[sim]"):
        assert f"\n{header}\n" in text
    assert "omega = 1.5707963267948966" in text  # repr: exact


def test_arm_tables_and_relative_paths_round_trip(tmp_path: Path) -> None:
    shutil.copy(ROOT / "robots" / "paper_2link.urdf", tmp_path / "my_arm.urdf")
    (tmp_path / "meshes").mkdir()
    base = dump_experiment(get_scenario("paper-case1").with_overrides(SHORT), header=False)
    text = base.replace('arms = [\n    "paper-2link",\n]\n', "").replace(
        "\n[topology]", '\n[[arms]]\nurdf = "my_arm.urdf"\npackage_dirs = ["meshes"]\n'
        'name = "mine"\n\n[topology]', 1)
    path = tmp_path / "exp.toml"
    path.write_text(text)
    exp = load_experiment_file(path)
    assert exp.arms[0]["urdf"] == str(tmp_path / "my_arm.urdf")
    assert exp.arms[0]["package_dirs"] == [str(tmp_path / "meshes")]
    again = load_experiment_text(dump_experiment(exp))
    assert again == exp
    assert "\n[[arms]]\n" in dump_experiment(exp)
    result = run_experiment(exp, progress=False)
    assert result.metadata["arms"][0] == "mine"


def test_config_show_runs_back_to_the_same_result(tmp_path: Path, capsys) -> None:
    """`mrms config show` -> file -> `mrms run file.toml` equals `mrms run SCENARIO`."""
    sets = [x for s in SHORT for x in ("--set", s)]
    assert main(["config", "show", "paper-case1", *sets]) == 0
    path = tmp_path / "case1.toml"
    path.write_text(capsys.readouterr().out)
    # 0.1 s does not synchronize: both runs say so (exit 5) and save their results
    assert main(["run", str(path), "--quiet", "--out", str(tmp_path / "from_file")]) == 5
    assert main(["run", "paper-case1", *sets, "--quiet", "--out", str(tmp_path / "builtin")]) == 5
    capsys.readouterr()
    a, b = Result.load(tmp_path / "from_file"), Result.load(tmp_path / "builtin")
    _same_arrays(a, b)
    assert a.metadata["experiment"] == b.metadata["experiment"]


def test_config_show_file_is_normalized_and_defaults_run_the_same(tmp_path: Path,
                                                                   capsys) -> None:
    exp = get_scenario("paper-case3").with_overrides(SHORT)
    messy = tmp_path / "messy.toml"
    messy.write_text('name="paper-case3"\n' + dump_experiment(exp, header=False).split("\n", 1)[1])
    assert main(["config", "show", str(messy)]) == 0
    normalized = capsys.readouterr().out
    assert load_experiment_text(normalized) == exp
    assert main(["config", "show", str(messy), "--defaults"]) == 0
    full = load_experiment_text(capsys.readouterr().out)
    assert full == expand_defaults(exp)
    assert {"divergence_bound", "integrator"} <= set(full.sim)
    assert {"mode", "kp", "kv"} <= set(full.leader)
    _same_arrays(run_experiment(full, progress=False), run_experiment(exp, progress=False))


def test_config_check_prints_ok(tmp_path: Path, capsys) -> None:
    path = tmp_path / "e.toml"
    path.write_text(dump_experiment(get_scenario("paper-case1")))
    assert main(["config", "check", str(path)]) == 0
    assert "ok" in capsys.readouterr().out


# ------------------------------------------------------------ error messages
@pytest.fixture(scope="module")
def base_text() -> str:
    return dump_experiment(get_scenario("paper-case1"), header=False)


def _sub(text: str, old: str, new: str) -> str:
    assert old in text, old
    return text.replace(old, new, 1)


# (label, old, new, message regex); each row is one class of config error.
MUTATIONS = [
    # out of range
    ("range-controller", "kp = 2.0", "kp = -1", r"controller\.kp must be a finite number > "
                                                r"0.*got -1"),
    ("range-sim", "dt = 0.001", "dt = -0.001", r"sim\.dt must be a finite number > 0, got -0\.001"),
    ("range-sim-relation", "duration = 20.0", "duration = 0.0001",
     r"sim\.dt \(0\.001\) must not exceed sim\.duration"),
    ("range-gamma", "gamma_f = 20.0", "gamma_f = 0", r"controller\.gamma_f must be a finite "
                                                     r"number > 0, got 0"),
    ("range-uncertainty", "factor = 0.8", "factor = -0.8",
     r"uncertainty\[0\]\.factor must be a finite number > 0"),
    ("range-trajectory", "omega = 1.5707963267948966", "omega = -1",
     r"trajectory\.omega must be a finite number > 0"),
    ("range-seed", "seed = 0", "seed = -1", r"seed must be an integer >= 0, got -1"),
    ("range-rbf", '[controller.rbf_f]\nlayout = "line"\nn_nodes = 7',
     '[controller.rbf_f]\nlayout = "line"\nn_nodes = 0',
     r"controller\.rbf_f\.n_nodes must be an integer >= 1"),
    ("range-topology", 'preset = "paper5"', 'generator = "chain"\nn = 0',
     r"topology\.n \(number of followers\) must be an integer >= 1"),
    # non-finite
    ("nan", "kp = 2.0", "kp = nan", r"controller\.kp must be finite, got nan"),
    ("inf", "dt = 0.001", "dt = inf", r"sim\.dt must be finite, got inf"),
    ("neg-inf", "factor = 0.8", "factor = -inf", r"uncertainty\[0\]\.factor must be finite"),
    # wrong types
    ("type-gain", "kp = 2.0", 'kp = "abc"', r"controller\.kp must be a number.*got 'abc'"),
    ("type-int", "record_every = 10", "record_every = 2.5",
     r"sim\.record_every must be an integer >= 1, got 2\.5"),
    ("type-bool", "duration = 20.0", "duration = true",
     r"sim\.duration must be a finite number > 0, got True"),
    ("type-seed", "seed = 0", "seed = 1.5", r"seed must be an integer >= 0, got 1\.5"),
    ("type-name", 'name = "paper-case1"', "name = 3", r"name must be a string, got 3"),
    ("type-date", "dt = 0.001", "dt = 1979-05-27",
     r"sim\.dt must be a number, string, boolean, array or table, got the date/time"),
    ("type-arm", '"paper-2link"', "3", r"arms\[0\] must be an arm name, a URDF path or a table"),
    ("type-rbf", 'nn_input = "error"\n\n[controller.rbf_f]\nlayout = "line"\nn_nodes = 7\n'
     'width = 1.0\ninput_scale = [\n    0.5,\n    0.5,\n    1.0,\n    1.0,\n]\n'
     'input_center = [\n    0.0,\n    0.0,\n    0.0,\n    0.0,\n]\n',
     'nn_input = "error"\nrbf_f = 3\n', r"controller\.rbf_f must be an RBFSpec, a "
                                                      r"table of its fields or None"),
    ("type-table", "kp = 2.0", "kp = { a = 1 }",
     r"controller\.kp must be a number.*got \{'a': 1\}"),
    ("type-subtable", 'preset = "paper5"', 'preset = "paper5"\n[controller.x]',
     r"controller: unknown key 'x'"),
    # unknown keys
    ("unknown-top", 'name = "paper-case1"', 'name = "paper-case1"\nfoo = 1',
     r"unknown key 'foo'; valid keys: \['name', 'arms'"),
    ("unknown-controller", "kp = 2.0", "kpp = 2.0", r"controller: unknown key 'kpp'"),
    ("unknown-sim", "dt = 0.001", "dtt = 0.001", r"sim: unknown key 'dtt'"),
    ("unknown-uncertainty", "factor = 0.8", "factr = 0.8",
     r"uncertainty\[0\].*unknown key 'factr'"),
    ("unknown-rbf", '[controller.rbf_f]\nlayout = "line"',
     '[controller.rbf_f]\nnodes = 3\nlayout = "line"',
     r"controller\.rbf_f: unknown key 'nodes'"),
    ("unknown-trajectory", "omega = 1.5707963267948966", "omega = 1.0\nphase = 1",
     r"trajectory: unknown key 'phase' for kind 'paper'"),
    ("unknown-topology", 'preset = "paper5"', 'preset = "paper5"\nn = 3',
     r"topology: unknown key 'n' next to 'preset'"),
    ("unknown-arm-key", '"paper-2link",', '{ urdf = "paper-2link", lock = [] },',
     r"arms\[0\]: unknown key 'lock'"),
    # unknown choices
    ("choice-controller", 'name = "neuro"', 'name = "bogus"',
     r"controller\.name must be one of \['conventional', 'neuro', 'oracle', 'pd'\]"),
    ("choice-uncertainty", 'kind = "inertial-scaling"', 'kind = "bogus"',
     r"uncertainty\[0\]\.kind must be one of \[.*'inertial-scaling'"),
    ("choice-trajectory", 'kind = "paper"', 'kind = "bogus"',
     r"trajectory\.kind must be one of \['around-home', .*'paper'"),
    ("choice-preset", 'preset = "paper5"', 'preset = "paper7"',
     r"topology\.preset must be one of \['paper5', 'paper9'\], got 'paper7' "
     r"\(did you mean 'paper9'\?\)"),
    ("choice-rate", 'rate = "direct"', 'rate = "fast"',
     r"controller\.rate must be one of \['direct', 'inverse'\]"),
    ("choice-integrator", 'integrator = "rk4"', 'integrator = "rk5"',
     r"sim\.integrator must be one of \['rk4', 'euler'\]"),
    # missing keys / structure
    ("missing-topology", 'preset = "paper5"', "",
     r"topology needs 'preset', 'generator' or 'edges'"),
    ("graph", 'preset = "paper5"', "n_followers = 2\nedges = [[1, 2]]",
     r"topology: followers \[1, 2\] cannot be reached from the leader"),
    ("empty-arms", 'arms = [\n    "paper-2link",\n]', "arms = []",
     r"arms must be a non-empty list"),
    # resource caps
    ("huge-array", "kp = 2.0", "kp = [" + ", ".join(["1.0"] * (MAX_ARRAY_ITEMS + 1)) + "]",
     rf"controller\.kp has {MAX_ARRAY_ITEMS + 1} items; at most {MAX_ARRAY_ITEMS}"),
    ("too-deep", "kp = 2.0", "kp = " + "[" * 20 + "]" * 20, r"nested more than \d+ levels"),
    # what only the arms can tell (the simulator is built, not run)
    ("arm-unknown", '"paper-2link"', '"nope-arm"',
     r"arms\[0\]: unknown arm 'nope-arm'.*Built-in arms: paper-2link"),
    ("arm-dof", '"paper-2link"', '"chain-3"',
     r"trajectory kind 'paper' is for 2-joint arms; chain-3 has 3 joints"),
    ("arm-lock", '"paper-2link",', '{ urdf = "paper-2link", lock_joints = ["nope"] },',
     r"arms\[0\]: .*cannot lock joint 'nope': no such joint"),
    ("gain-shape", "kp = 2.0", "kp = [1.0, 2.0, 3.0]",
     r"controller\.kp must be a number, 2 values \(one per joint\)"),
]


@pytest.mark.parametrize(("label", "old", "new", "pattern"), MUTATIONS,
                         ids=[m[0] for m in MUTATIONS])
def test_config_error_messages_name_file_and_key(tmp_path: Path, base_text: str, label: str,
                                                 old: str, new: str, pattern: str) -> None:
    path = tmp_path / "exp.toml"
    path.write_text(_sub(base_text, old, new))
    with pytest.raises(ConfigError, match=rf"^{re.escape(str(path))}: .*{pattern}"):
        load_experiment_file(path)


def test_syntax_error_names_file_line_and_column(tmp_path: Path, base_text: str) -> None:
    path = tmp_path / "bad.toml"
    text = _sub(base_text, "dt = 0.001", "dt = = 0.001")
    line = text.splitlines().index("dt = = 0.001") + 1
    path.write_text(text)
    with pytest.raises(ConfigError, match=rf"{re.escape(str(path))}, line {line}, column 6: "
                                          r"invalid TOML: Invalid value"):
        load_experiment_file(path)


def test_duplicate_key_is_a_syntax_error_with_line(tmp_path: Path, base_text: str) -> None:
    path = tmp_path / "dup.toml"
    path.write_text(_sub(base_text, "dt = 0.001", "dt = 0.001\ndt = 0.002"))
    with pytest.raises(ConfigError, match=r"dup\.toml, line \d+, column \d+: invalid TOML: "
                                          r"Cannot overwrite a value"):
        load_experiment_file(path)


def test_unterminated_string_names_the_line(tmp_path: Path) -> None:
    path = tmp_path / "eof.toml"
    path.write_text('name = "x\n')
    with pytest.raises(ConfigError, match=r"eof\.toml, line 1, column \d+: invalid TOML"):
        load_experiment_file(path)


def test_missing_file_folder_and_oversized_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"nope\.toml: no such experiment file$"):
        load_experiment_file(tmp_path / "nope.toml")
    with pytest.raises(ConfigError, match=r"no such experiment file \(it is a folder\)"):
        load_experiment_file(tmp_path)
    big = tmp_path / "big.toml"
    big.write_bytes(b"#" * (MAX_FILE_BYTES + 1))
    with pytest.raises(ConfigError, match=rf"big\.toml: file is {MAX_FILE_BYTES + 1} bytes; "
                                          rf"experiment files are limited to {MAX_FILE_BYTES}"):
        load_experiment_file(big)


def test_binary_file_is_not_utf8(tmp_path: Path) -> None:
    path = tmp_path / "bin.toml"
    path.write_bytes(b'name = "x"\n\xff\xfe\x00')
    with pytest.raises(ConfigError, match=r"bin\.toml, line 2: not UTF-8 text \(byte 11\)"):
        load_experiment_file(path)


def test_empty_file_lists_missing_keys(tmp_path: Path) -> None:
    path = tmp_path / "empty.toml"
    path.write_text("")
    # issue 14: name and controller have defaults (the file's stem, the derived neuro law)
    with pytest.raises(ConfigError, match=r"empty\.toml: missing keys \['arms', 'topology', "
                                          r"'trajectory'\]"):
        load_experiment_file(path)


def test_nothing_runs_before_validation(tmp_path: Path, base_text: str, monkeypatch) -> None:
    """A bad file fails `mrms run` with exit 2 and no simulation step taken."""
    from mrms.sim.simulator import Simulator

    calls: list[object] = []
    monkeypatch.setattr(Simulator, "run", lambda self, *a, **k: calls.append(self))
    path = tmp_path / "exp.toml"
    for old, new in (("kp = 2.0", "kp = -1"), ('"paper-2link"', '"chain-3"')):
        path.write_text(_sub(base_text, old, new))
        assert main(["run", str(path), "--quiet"]) == 2
    assert calls == []


def test_cli_reports_one_line_with_key_path(tmp_path: Path, base_text: str, capsys) -> None:
    path = tmp_path / "exp.toml"
    path.write_text(_sub(base_text, "kp = 2.0", "kp = -1"))
    assert main(["config", "show", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.strip().splitlines() == [
        f"mrms: error: {path}: controller.kp must be a finite number > 0, got -1"]


def test_check_experiment_needs_no_arm() -> None:
    exp = get_scenario("paper-case1").with_overrides(["arms=[\"not-loaded\"]"])
    check_experiment(exp)  # arm names are only resolved by the build step


def test_dump_refuses_none_inside_lists() -> None:
    exp = Experiment.from_dict({**get_scenario("paper-case1").to_dict(),
                                "controller": {"name": "neuro", "kp": 2.0, "rbf_f": None}})
    assert "rbf_f" not in dump_experiment(exp)  # None = library default, left out
    bad = Experiment.from_dict({**exp.to_dict(), "trajectory": {"kind": "paper",
                                                                "x": [1.0, None]}})
    with pytest.raises(ConfigError, match=r"trajectory\.x\[1\] is None, which TOML cannot hold"):
        dump_experiment(bad)


# ------------------------------------------------------------------ property
_floats = st.floats(allow_nan=False, allow_infinity=False, width=64)
_text = st.text(st.characters(blacklist_categories=("Cs",)), max_size=40)


@settings(max_examples=60, deadline=None)
@given(kp=st.one_of(_floats, st.lists(_floats, min_size=1, max_size=4)), dt=_floats,
       seed=st.integers(0, 2**63 - 1), description=_text,
       extra=st.dictionaries(st.from_regex(r"[a-z_]{1,8}", fullmatch=True),
                             st.one_of(_floats, st.integers(-2**63, 2**63 - 1), st.booleans(),
                                       _text), max_size=4))
def test_dump_then_load_is_the_identity(kp, dt, seed, description, extra) -> None:
    """Any plain-data experiment comes back equal, floats bit for bit (validation aside)."""
    data = get_scenario("paper-case1").to_dict()
    data.update(seed=seed, description=description)
    data["controller"] = {**data["controller"], "kp": kp, **extra}
    data["sim"] = {**data["sim"], "dt": dt}
    exp = Experiment.from_dict(data)
    assert Experiment.from_dict(toml_io.tomllib.loads(dump_experiment(exp))) == exp
