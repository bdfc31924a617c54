"""Fuzz harnesses run in a subprocess by test_fuzz.py (a crash there cannot take pytest down).

``python -m tests.adversarial._fuzz_targets urdf N`` runs N hypothesis examples
of mutated URDFs through ``load_arm``; ``toml N`` does the same for experiment
files. Any outcome other than success or an ``MrmsError`` fails the run.
"""

from __future__ import annotations

import re
import sys
import tempfile
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mrms.errors import MrmsError

DATA = Path(__file__).resolve().parents[1] / "data" / "urdf"
BASE = (DATA / "valid_2link.urdf").read_text()
NUMBERS = [m.span() for m in re.finditer(r'(?<=")-?[0-9.eE+-]+(?=")', BASE)]
TOKENS = ["<", ">", "/>", "</link>", "<link name=\"x\"/>", "<!DOCTYPE r>", "&amp;", "&x;",
          "<joint name=\"j\" type=\"revolute\"/>", "\x00", "<!--", "]]>", "<?xml?>", "\"", "'"]
WEIRD = ["nan", "inf", "-inf", "-1", "0", "1e308", "1e-320", "abc", "", " ", "1 2", "0x10"]


def _mutations() -> st.SearchStrategy[str]:
    flip = st.tuples(st.integers(0, len(BASE) - 1), st.characters()).map(
        lambda p: BASE[: p[0]] + p[1] + BASE[p[0] + 1:])
    cut = st.integers(0, len(BASE)).map(lambda k: BASE[:k])
    insert = st.tuples(st.integers(0, len(BASE)), st.sampled_from(TOKENS)).map(
        lambda p: BASE[: p[0]] + p[1] + BASE[p[0]:])
    number = st.tuples(st.sampled_from(NUMBERS), st.sampled_from(WEIRD)).map(
        lambda p: BASE[: p[0][0]] + p[1] + BASE[p[0][1]:])
    return st.one_of(flip, cut, insert, number)


def fuzz_urdf(n: int) -> None:
    from mrms.robots import load_arm

    tmp = Path(tempfile.mkdtemp())
    counts = {"ok": 0, "refused": 0}

    @settings(max_examples=n, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(_mutations())
    def run(text: str) -> None:
        path = tmp / "fuzz.urdf"
        path.write_bytes(text.encode("utf-8", "surrogatepass"))
        try:
            load_arm(path)
            counts["ok"] += 1
        except MrmsError:
            counts["refused"] += 1

    run()
    print(counts)


def fuzz_toml(n: int) -> None:
    from mrms.scenarios.builtin import get_scenario
    from mrms.scenarios.toml_io import dump_experiment, load_experiment_file

    base = dump_experiment(get_scenario("paper-case1"))
    lines = base.splitlines()
    tmp = Path(tempfile.mkdtemp())
    counts = {"ok": 0, "refused": 0}
    values = st.sampled_from(["nan", "inf", "-1", "0", "1e400", "\"x\"", "[1, 2]", "{}",
                              "true", "[" + ", ".join(["1"] * 200000) + "]", "'''", "="])

    @settings(max_examples=n, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(st.integers(0, max(len(lines) - 1, 0)), values, st.booleans())
    def run(k: int, value: str, replace_key: bool) -> None:
        mutated = list(lines)
        if "=" in mutated[k]:
            key, _ = mutated[k].split("=", 1)
            mutated[k] = ("bogus_key" if replace_key else key.strip()) + " = " + value
        else:
            mutated.insert(k, "zz = " + value)
        path = tmp / "exp.toml"
        path.write_text("\n".join(mutated) + "\n")
        try:
            load_experiment_file(path)
            counts["ok"] += 1
        except MrmsError:
            counts["refused"] += 1

    run()
    print(counts)


if __name__ == "__main__":
    target, n = sys.argv[1], int(sys.argv[2])
    {"urdf": fuzz_urdf, "toml": fuzz_toml}[target](n)
