"""docs/architecture.md is true: the import rules hold and every module it names exists."""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "mrms"
DOC = ROOT / "docs" / "architecture.md"
#: allowed from every package
FOUNDATION = {"errors", "_validate", "_child", "palette", "limits", "_memory"}


def _rules() -> dict[str, set[str]]:
    text = DOC.read_text(encoding="utf-8")
    block = text.split("<!-- rules: the test reads this table -->", 1)[1].strip().split("\n\n")[0]
    rules: dict[str, set[str]] = {}
    for line in block.splitlines()[2:]:
        package, allowed = (c.strip() for c in line.strip("|").split("|"))
        rules[package] = set() if allowed == "(nothing)" else {a.strip()
                                                               for a in allowed.split(",")}
    return rules


def _imports(package: Path = PACKAGE) -> dict[str, dict[str, set[str]]]:
    """package -> imported package -> the files that import it (any import, anywhere)."""
    modules = {p.stem for p in package.iterdir() if p.suffix == ".py" or p.is_dir()}
    out: dict[str, dict[str, set[str]]] = {}
    for path in package.rglob("*.py"):
        rel = path.relative_to(package)
        if len(rel.parts) == 1:
            continue  # top-level modules: __init__ re-exports, the foundation
        src = rel.parts[0]
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names: list[str] = []
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                parts = node.module.split(".")
                if parts[0] == "mrms":
                    names = [a.name for a in node.names] if len(parts) == 1 else [parts[1]]
            elif isinstance(node, ast.Import):
                names = [a.name.split(".")[1] for a in node.names
                         if a.name.startswith("mrms.")]
            for dst in names:
                if dst != src and dst in modules:  # not attributes such as __version__
                    out.setdefault(src, {}).setdefault(dst, set()).add(str(rel))
    return out


def test_every_package_has_a_rule() -> None:
    packages = {p.name for p in PACKAGE.iterdir() if (p / "__init__.py").is_file()}
    assert packages == set(_rules()), "add the package to the rules table of the doc"


def _violations(package: Path = PACKAGE) -> list[str]:
    rules = _rules()
    bad = []
    for src, targets in sorted(_imports(package).items()):
        for dst, files in sorted(targets.items()):
            if dst not in FOUNDATION and dst not in rules.get(src, set()):
                bad.append(f"{src} -> {dst} ({', '.join(sorted(files))})")
    return bad


def test_imports_follow_the_rules() -> None:
    bad = _violations()
    assert not bad, "imports the rules of docs/architecture.md do not allow:\n" + "\n".join(bad)


def test_the_scan_catches_an_upward_import(tmp_path: Path) -> None:
    # positive control: a robots module importing the simulator, inside a function and
    # under TYPE_CHECKING, is reported; an import of an allowed package is not
    pkg = tmp_path / "mrms"
    for name in ("robots", "sim", "plant"):
        (pkg / name).mkdir(parents=True)
        (pkg / name / "__init__.py").write_text("")
    (pkg / "robots" / "arm.py").write_text(
        "from typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n    from mrms.sim.simulator import Simulator\n"
        "def f():\n    import mrms.sim._fast\n")
    (pkg / "plant" / "plant.py").write_text("from mrms.robots.arm import f\n"
                                            "from mrms import errors\n")
    assert _violations(pkg) == ["robots -> sim (robots/arm.py)"]


def test_every_named_module_exists() -> None:
    text = DOC.read_text(encoding="utf-8")
    table = text.split("## Where each concept lives", 1)[1].split("\n## ", 1)[0]
    names = re.findall(r"`([\w/.]+\.py|[\w/]+/)`", table)
    assert len(names) > 30
    missing = [n for n in names if not ((PACKAGE / n).exists() or (ROOT / n).exists())]
    assert not missing, f"docs/architecture.md names modules that do not exist: {missing}"
