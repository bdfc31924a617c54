"""Property-based fuzzing (issue 9): loaders in a subprocess, topology in-process."""

from __future__ import annotations

import itertools
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mrms.errors import TopologyError
from mrms.team.topology import Topology, unreachable_followers

ROOT = Path(__file__).resolve().parents[2]


def _run_target(target: str, n: int) -> str:
    proc = subprocess.run([sys.executable, "-m", "tests.adversarial._fuzz_targets", target, str(n)],
                          cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "Traceback" not in proc.stderr, proc.stderr[-3000:]
    return proc.stdout


def test_fuzz_urdf_loader_in_subprocess() -> None:
    out = _run_target("urdf", 300)
    assert "refused" in out


def test_fuzz_toml_loader_in_subprocess() -> None:
    pytest.importorskip("mrms.scenarios.toml_io")
    out = _run_target("toml", 150)
    assert "refused" in out


def _reachable_by_closure(n: int, edges: list[tuple[int, int]]) -> set[int]:
    """Independent check: transitive closure by repeated boolean matrix products."""
    A = np.zeros((n + 1, n + 1), dtype=bool)
    for j, i in edges:
        A[j, i] = True
    R = A | np.eye(n + 1, dtype=bool)
    for _ in range(n.bit_length() + 1):
        R = R | ((R.astype(np.int64) @ R.astype(np.int64)) > 0)
    return {i for i in range(1, n + 1) if R[0, i]}


@st.composite
def digraphs(draw: st.DrawFn) -> tuple[int, list[tuple[int, int]]]:
    n = draw(st.integers(1, 10))
    pairs = [(j, i) for j, i in itertools.product(range(n + 1), range(1, n + 1)) if j != i]
    edges = draw(st.lists(st.sampled_from(pairs), unique=True, max_size=len(pairs)))
    return n, edges


@settings(max_examples=3000, deadline=None)
@given(digraphs())
def test_spanning_tree_verdict_agrees_with_independent_reachability(g) -> None:
    n, edges = g
    expected = sorted(set(range(1, n + 1)) - _reachable_by_closure(n, edges))
    assert unreachable_followers(n, edges) == expected
    if expected:
        with pytest.raises(TopologyError, match=r"cannot be reached from the leader"):
            Topology.from_edges(edges, n_followers=n)
    else:
        topo = Topology.from_edges(edges, n_followers=n)
        assert np.linalg.matrix_rank(topo.H) == n
