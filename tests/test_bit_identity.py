"""The bit-identity tool (benchmarks/bit_identity.py) digests results and sees differences."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests._scripts import load_script

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "bit_identity.py"


@pytest.fixture(scope="module")
def tool():  # type: ignore[no-untyped-def]
    return load_script(SCRIPT)


def test_every_builtin_scenario_in_both_modes_and_integrators(tool) -> None:  # type: ignore[no-untyped-def]
    from mrms.scenarios.builtin import scenario_names

    labels = {c.label for c in tool.cases()}
    for name in scenario_names():
        for integrator in ("rk4", "euler"):
            for mode in ("fast", "simple"):
                assert f"{name}/{integrator}/{mode}" in labels
    laws = {c.label.split("+")[1].split("/")[0] for c in tool.cases() if "+" in c.label}
    assert {"pd", "oracle", "conventional", "distributed", "projection", "kinematic"} <= laws
    assert {"net-bursty", "net-triggered", "net-switching", "net-derived"} <= laws


def test_network_cases_digest_the_network_arrays(tool) -> None:  # type: ignore[no-untyped-def]
    label = "paper-case1+net-bursty/euler/simple"
    arrays = tool.digest(0.01, label, quiet=True)["cases"][label]["arrays"]
    assert any(k.startswith("net_") for k in arrays), sorted(arrays)


def test_digests_repeat_and_a_change_is_reported(tool, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    only = "paper-case1/euler/fast,paper-case1+inverse-rate/euler/simple"
    first = tool.digest(0.01, only, quiet=True)
    second = tool.digest(0.01, only, quiet=True)
    assert len(first["cases"]) == 2
    same, differ, one_sided = tool.compare(first, second)
    assert (len(same), differ, one_sided) == (2, [], [])
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    a.write_text(json.dumps(first))
    assert tool.main(["compare", str(a), str(a)]) == 0
    assert capsys.readouterr().out.strip().endswith(
        "bit-identical: 1 scenarios (2 cases: modes, integrators, laws and variants; "
        "compiled loop not compared)")
    # one flipped array digest: that case and that array are named, exit code 1
    entry = second["cases"]["paper-case1/euler/fast"]
    entry["arrays"]["tau"] = "0" * 64
    entry["digest"] = tool._combined(entry["arrays"])
    b.write_text(json.dumps(second))
    assert tool.main(["compare", str(a), str(b)]) == 1
    out = capsys.readouterr().out
    assert "DIFFERENT paper-case1/euler/fast: tau" in out
    assert "NOT bit-identical: 1 of 2 cases differ (1 identical)" in out


def test_the_case_counts_benchmarks_readme_states(tool) -> None:  # type: ignore[no-untyped-def]
    """benchmarks/README.md says how many cases ``digest --list`` prints, and how many of
    them run the compiled loop: the numbers are the tool's own."""
    import re

    readme = (SCRIPT.parent / "README.md").read_text(encoding="utf-8")
    m = re.search(r"`python benchmarks/bit_identity.py digest --list` prints \((\d+): (\d+) in "
                  r"the Python\s+modes and (\d+) on the compiled loop", readme)
    assert m, "benchmarks/README.md no longer states the case counts"
    labels = [c.label for c in tool.cases()]
    compiled = [label for label in labels if label.endswith("/compiled")]
    assert [int(g) for g in m.groups()] == [len(labels), len(labels) - len(compiled),
                                            len(compiled)]
