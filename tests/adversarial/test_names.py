"""An experiment's name never becomes a path (issue 16, item 5).

``mrms sweep`` without ``--out`` writes ``NAME-sweep.csv`` in the working
folder; a name such as ``../x``, ``/abs/x`` or one holding a NUL byte or a
newline is made a safe file name first (:func:`mrms.results._outputs.file_stem`),
so the file lands in the working folder and nowhere else.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from mrms.cli.main import main
from mrms.results._outputs import file_stem

NAMES = [
    ("../x", "x"), ("../../outside", "outside"), ("/abs/x", "abs-x"), ("a\x00b", "a-b"),
    ("two\nlines", "two-lines"), ("..", "experiment"), ("-rf", "rf"), (".hidden", "hidden"),
    ("x" * 300, "x" * 100), ("paper-case1", "paper-case1"), ("ü/..", "experiment"),
]


@pytest.mark.parametrize(("name", "stem"), NAMES, ids=[repr(n)[:20] for n, _ in NAMES])
def test_file_stem_keeps_a_name_inside_one_folder(name: str, stem: str) -> None:
    got = file_stem(name)
    assert got == stem
    assert "/" not in got and "\x00" not in got and not got.startswith((".", "-"))


@pytest.mark.parametrize("name", ["../x", "/abs/x", "a\x00b"])
def test_sweep_default_output_stays_in_the_working_folder(tmp_path: Path, monkeypatch,
                                                          name: str) -> None:
    work = tmp_path / "work" / "here"
    work.mkdir(parents=True)
    monkeypatch.chdir(work)
    toml = work / "exp.toml"
    escaped = name.replace("\x00", "\\u0000")
    toml.write_text(f'name = "{escaped}"\narms = ["paper-2link"]\n'
                    'topology = {preset = "paper5"}\n[controller]\nname = "pd"\n'
                    '[trajectory]\nkind = "paper"\n[sim]\nduration = 0.05\n')
    before = {p for p in tmp_path.rglob("*")}
    assert main(["sweep", str(toml), "--workers", "1", "--quiet"]) == 0
    new = {p for p in tmp_path.rglob("*")} - before
    written = work / f"{file_stem(name)}-sweep.csv"
    assert written in new
    assert all(p.parent == work for p in new), sorted(map(str, new))
    assert not Path("/abs/x-sweep.csv").exists()
