"""No test asserts on wall-clock time: results must not depend on machine load.

Speed is measured by ``benchmarks/``; tests wait on events (pipes, files,
pids) and use a clock only as a generous deadline against hanging. This scan
finds ``assert`` statements that read a value computed from a clock call
(``time.perf_counter()``, ``time.time()``, ``time.monotonic()``, ...).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent
CLOCKS = {"perf_counter", "perf_counter_ns", "time", "time_ns", "monotonic", "monotonic_ns",
          "process_time", "process_time_ns", "thread_time"}


def _calls_clock(node: ast.AST) -> bool:
    for sub in ast.walk(node):
        if isinstance(sub, ast.Call):
            f = sub.func
            if (isinstance(f, ast.Attribute) and f.attr in CLOCKS
                    and isinstance(f.value, ast.Name) and f.value.id == "time"):
                return True
            if isinstance(f, ast.Name) and f.id in {"perf_counter", "monotonic"}:
                return True
    return False


def timed_asserts(source: str) -> list[int]:
    """Line numbers of asserts that use a clock reading, directly or via a local name."""
    tree = ast.parse(source)
    found = []
    for func in ast.walk(tree):
        if not isinstance(func, (ast.FunctionDef, ast.AsyncFunctionDef)):
            continue
        clocked: set[str] = set()
        for node in ast.walk(func):  # names assigned from a clock reading (or from such names)
            if isinstance(node, ast.Assign) and (_calls_clock(node.value) or any(
                    isinstance(n, ast.Name) and n.id in clocked for n in ast.walk(node.value))):
                clocked.update(t.id for t in node.targets if isinstance(t, ast.Name))
        for node in ast.walk(func):
            if isinstance(node, ast.Assert) and (_calls_clock(node.test) or any(
                    isinstance(n, ast.Name) and n.id in clocked for n in ast.walk(node.test))):
                found.append(node.lineno)
    return found


def test_the_scan_catches_a_wall_clock_assert():
    # Positive control: the pattern issue 12 removed from tests/robots/test_validation.py.
    src = ("import time\n"
           "def test_x():\n"
           "    start = time.perf_counter()\n"
           "    work()\n"
           "    elapsed = time.perf_counter() - start\n"
           "    assert elapsed < 1.0\n"
           "def test_deadline_only():\n"
           "    deadline = time.monotonic() + 60\n"
           "    while time.monotonic() < deadline:\n"
           "        break\n"
           "    assert done()\n")
    assert timed_asserts(src) == [6]


@pytest.mark.parametrize("path", sorted(TESTS.rglob("test_*.py")), ids=lambda p: str(
    p.relative_to(TESTS)))
def test_no_assert_reads_the_clock(path: Path):
    lines = timed_asserts(path.read_text(encoding="utf-8"))
    assert not lines, (f"{path.relative_to(TESTS)} asserts on wall-clock time at lines {lines}; "
                       "measure speed in benchmarks/ and wait on events in tests")
