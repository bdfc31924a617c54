"""Tests of mrms.team.topology: the paper's printed matrices, error paths, invariants."""

from __future__ import annotations

import json
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse.csgraph import breadth_first_order

from mrms.errors import DimensionError, TopologyError
from mrms.team.topology import PRESETS, Topology, unreachable_followers

SOLVE_RTOL = 1e-10  # solve_H against numpy.linalg.solve
EIG_ATOL = 1e-9  # "positive real part" margin for eigenvalues of H

I2 = np.eye(2)
Z2 = np.zeros((2, 2))

# --------------------------------------------------------------------------- paper matrices
# Typed from shared/paper.md, Case 1 (5 arms) and Case 2 (9 arms), in units of I_2.

PAPER5_A = np.array(
    [
        [0, 0, 0, 0, 0],
        [0, 0, 1, 1, 1],
        [0, 0, 0, 1, 0],
        [1, 0, 1, 0, 0],
        [1, 0, 0, 0, 0],
    ]
)
PAPER5_L = np.array(
    [
        [3, -1, -1, -1],
        [0, 1, -1, 0],
        [0, -1, 1, 0],
        [0, 0, 0, 0],
    ]
)
PAPER5_B = np.diag([0, 0, 1, 1])

PAPER9_L = np.array(
    [
        [3, -1, -1, -1, 0, 0, 0, 0],
        [0, 2, -1, 0, 0, -1, 0, 0],
        [0, -1, 3, 0, -1, 0, -1, 0],
        [0, 0, 0, 0, 0, 0, 0, 0],
        [0, 0, 0, -1, 1, 0, 0, 0],
        [0, 0, 0, 0, 0, 0, 0, 0],
        [0, -1, -1, 0, 0, 0, 3, -1],
        [0, 0, 0, 0, -1, 0, 0, 1],
    ]
)
PAPER9_B = np.diag([0, 0, 1, 1, 0, 1, 0, 0])


def test_paper5_reproduces_printed_matrices() -> None:
    t = Topology.preset("paper5")
    assert t.n_followers == 4
    np.testing.assert_array_equal(t.laplacian, PAPER5_L)
    np.testing.assert_array_equal(t.leader_matrix, PAPER5_B)
    np.testing.assert_array_equal(t.full_adjacency, PAPER5_A)
    np.testing.assert_array_equal(t.block("laplacian", 2), np.kron(PAPER5_L, I2))
    np.testing.assert_array_equal(t.block("leader_matrix", 2), np.kron(PAPER5_B, I2))


def test_paper9_reproduces_printed_matrices() -> None:
    t = Topology.preset("paper9")
    assert t.n_followers == 8
    np.testing.assert_array_equal(t.laplacian, PAPER9_L)
    np.testing.assert_array_equal(t.leader_matrix, PAPER9_B)
    np.testing.assert_array_equal(t.block("H", 2), np.kron(PAPER9_L + PAPER9_B, I2))


def test_block_adjacency_of_paper5_matches_preset() -> None:
    A = np.block([[I2 if a else Z2 for a in row] for row in PAPER5_A])
    assert A.shape == (10, 10)
    preset = Topology.preset("paper5")
    assert Topology.from_block_adjacency(A, m=2) == preset
    assert Topology.from_block_adjacency(A) == preset  # m inferred from 2 zero rows
    assert Topology.from_block_adjacency(PAPER5_A, m=1) == preset


def test_block_adjacency_round_trip_with_weights() -> None:
    t = Topology.from_edges([(0, 1, 2.5), (1, 2), (2, 1, 0.5), (0, 3, 3.0)])
    for m in (1, 2, 3):
        assert Topology.from_block_adjacency(t.block("full_adjacency", m), m=m) == t
        assert Topology.from_block_adjacency(t.block("full_adjacency", m)) == t


def test_presets_listed() -> None:
    assert PRESETS == ("paper5", "paper9")
    for name in PRESETS:
        Topology.preset(name)


# --------------------------------------------------------------------------- error paths


@pytest.mark.parametrize(
    ("edges", "n", "match"),
    [
        ([(0, 1), (2, 3), (3, 2)], 3, r"followers \[2, 3\] cannot be reached from the leader"),
        ([(0, 1), (1, 1)], None, r"edge \(1, 1\) is a self loop"),
        ([(0, 1), (1, 0)], None, r"edge \(1, 0\) points into the leader"),
        ([(0, 1), (1, 5)], 2, r"edge \(1, 5\): node 5 is out of range.*1\.\.2"),
        ([(0, 1), (-1, 1)], 2, r"must be an integer >= 0, got -1"),
        ([(0, 1), (0.0, 2)], 2, r"must be an integer >= 0, got 0\.0"),
        ([(0, 1), (True, 2)], 2, r"must be an integer >= 0, got True"),
        ([(0, 1), (0, 1)], None, r"edge \(0, 1\) appears twice"),
        ([(0, 1, 0.0)], None, r"edge \(0, 1\): weight must be a finite number > 0, got 0\.0"),
        ([(0, 1, -2)], None, r"edge \(0, 1\): weight must be .*got -2"),
        ([(0, 1, float("nan"))], None, r"edge \(0, 1\): weight must be .*got nan"),
        ([(0, 1, float("inf"))], None, r"edge \(0, 1\): weight must be .*got inf"),
        ([(0, 1, "x")], None, r"edge \(0, 1\): weight must be .*got 'x'"),
        ([(0, 1, 1, 1)], None, r"must be a pair \(j, i\) or a triple"),
        ([], None, r"cannot infer n_followers from an empty edge list"),
        ([(0, 1)], 0, r"n_followers must be an integer >= 1, got 0"),
        ([(0, 1)], 1.5, r"n_followers must be an integer >= 1, got 1\.5"),
        ("01", None, r"edges must be an iterable"),
    ],
)
def test_from_edges_errors(edges: object, n: object, match: str) -> None:
    with pytest.raises(TopologyError, match=match):
        Topology.from_edges(edges, n_followers=n)  # type: ignore[arg-type]


def test_unreachable_message_is_actionable() -> None:
    with pytest.raises(TopologyError) as info:
        Topology.from_edges([(0, 1), (1, 2), (4, 3), (3, 5)], n_followers=5)
    msg = str(info.value)
    assert "followers [3, 4, 5] cannot be reached from the leader (node 0)" in msg
    assert "add an edge from the leader or from a reachable follower" in msg
    assert "reachable: [1, 2]" in msg
    assert isinstance(info.value, ValueError)


def test_weights_argument() -> None:
    t = Topology.from_edges([(0, 1), (1, 2)], weights=[2.0, 3.0])
    assert t.edges == ((0, 1, 2.0), (1, 2, 3.0))
    assert Topology.from_edges([(0, 1), (1, 2)], weights=4).edges == ((0, 1, 4.0), (1, 2, 4.0))
    with pytest.raises(TopologyError, match=r"weights has 1 entries but there are 2 edges"):
        Topology.from_edges([(0, 1), (1, 2)], weights=[1.0])
    with pytest.raises(TopologyError, match=r"carries its own weight and weights is given"):
        Topology.from_edges([(0, 1, 2.0)], weights=[1.0])


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: Topology.chain(0), r"topology\.n \(number of followers\) must be an integer >= 1"),
        (lambda: Topology.star(-1), r"topology\.n \(number of followers\) .* >= 1, got -1"),
        (lambda: Topology.ring(2.0), r"topology\.n \(number of followers\) .* >= 1, got 2\.0"),
        (lambda: Topology.balanced_tree(0), r"topology\.n \(number of followers\) .* >= 1"),
        (lambda: Topology.balanced_tree(5, 0), r"topology\.branching .* >= 1, got 0"),
        (lambda: Topology.random_spanning_tree(0, 1), r"topology\.n \(number of followers\) .* "
                                                      r">= 1"),
        (
            lambda: Topology.random_spanning_tree(3, 1, extra_edges=-1),
            r"extra_edges must be an integer >= 0",
        ),
        (
            lambda: Topology.random_spanning_tree(3, 1, extra_edges=7),
            r"extra_edges=7 exceeds the 6 edges left .* use 0\.\.6",
        ),
        (
            lambda: Topology.random_spanning_tree(3, None),  # type: ignore[arg-type]
            r"seed must be an int or numpy Generator",
        ),
        (lambda: Topology.k_nearest(0, 1), r"topology\.n \(number of followers\) .* >= 1"),
        (lambda: Topology.k_nearest(3, 0), r"topology\.k \(neighbours per follower\) .* >= 1"),
        (lambda: Topology.k_nearest(3, 4), r"k_nearest: k=4 exceeds n=3; use 1 <= k <= n"),
    ],
)
def test_generator_parameter_errors(call: object, match: str) -> None:
    with pytest.raises(TopologyError, match=match):
        call()  # type: ignore[operator]


def test_unknown_preset_lists_presets() -> None:
    match = r"topology\.preset must be one of \['paper5', 'paper9'\], got 'paper7'"
    with pytest.raises(TopologyError, match=match):
        Topology.preset("paper7")


def test_block_adjacency_errors() -> None:
    A = np.kron(PAPER5_A, I2)
    bad = A.copy()
    bad[2:4, 4:6] = [[1.0, 0.5], [0.0, 1.0]]  # block (1, 2) is not w*I_2
    with pytest.raises(TopologyError, match=r"block \(1, 2\) .* not a scalar multiple of I_2"):
        Topology.from_block_adjacency(bad, m=2)
    bad = A.copy()
    bad[2:4, 4:6] = np.diag([1.0, 2.0])  # diagonal but not a multiple of I_2
    with pytest.raises(TopologyError, match=r"block \(1, 2\) .* not a scalar multiple of I_2"):
        Topology.from_block_adjacency(bad, m=2)
    with pytest.raises(TopologyError, match=r"size 10 is not \(n\+1\)\*m .* for m=3"):
        Topology.from_block_adjacency(A, m=3)
    with pytest.raises(TopologyError, match=r"must be a square matrix"):
        Topology.from_block_adjacency(np.zeros((4, 6)))
    with pytest.raises(TopologyError, match=r"entry \(2, 0\) = -1\.0 is negative"):
        Topology.from_block_adjacency([[0, 0, 0], [0, 0, 1], [-1, 1, 0]], m=1)
    with pytest.raises(TopologyError, match=r"non-finite"):
        Topology.from_block_adjacency([[0, 0], [np.nan, 0]], m=1)
    with pytest.raises(TopologyError, match=r"block row 0 \(the leader\) must be zero"):
        Topology.from_block_adjacency([[0, 1], [1, 0]], m=1)
    with pytest.raises(TopologyError, match=r"edge \(1, 1\) is a self loop"):
        Topology.from_block_adjacency([[0, 0], [1, 1]], m=1)
    with pytest.raises(TopologyError, match=r"m must be an integer >= 1, got 0"):
        Topology.from_block_adjacency(A, m=0)
    with pytest.raises(TopologyError, match=r"m=4 inferred from the leading zero rows"):
        # follower 1 (rows 2:4) receives nothing, so 4 leading rows are zero
        Topology.from_block_adjacency(np.kron([[0, 0, 0], [0, 0, 0], [1, 1, 0]], I2))


def test_query_and_layout_errors() -> None:
    t = Topology.preset("paper5")
    with pytest.raises(TopologyError, match=r"follower 0 does not exist; followers are 1\.\.4"):
        t.in_neighbors(0)
    with pytest.raises(TopologyError, match=r"follower 5 does not exist"):
        t.out_neighbors(5)
    with pytest.raises(TopologyError, match=r"matrix name must be one of \['H', .*got 'L'"):
        t.block("L", 2)
    with pytest.raises(TopologyError, match=r"got 'laplacain' \(did you mean 'laplacian'\?\)"):
        t.block("laplacain", 2)
    with pytest.raises(TopologyError, match=r"Topology\.draw layout must be one of "
                                            r"\['circular', 'layered'\], got 'spring'$"):
        t.draw(layout="spring")
    with pytest.raises(TopologyError, match=r"got 'layerd' \(did you mean 'layered'\?\)"):
        t.draw(layout="layerd")
    with pytest.raises(DimensionError, match=r"rhs must have shape \(4,\) or \(4, k\).*\(3,\)"):
        t.solve_H(np.ones(3))
    with pytest.raises(TopologyError, match=r"topology: missing key 'edges'"):
        Topology.from_dict({"n_followers": 2})
    with pytest.raises(TopologyError, match=r"unknown key 'm'"):
        Topology.from_dict({"n_followers": 1, "edges": [[0, 1, 1.0]], "m": 2})


# --------------------------------------------------------------------------- invariants

SIZES = [1, 2, 3, 5, 8, 13, 20]


def _generated() -> list[tuple[str, Topology]]:
    out: list[tuple[str, Topology]] = []
    for n in SIZES:
        out += [
            (f"chain({n})", Topology.chain(n)),
            (f"star({n})", Topology.star(n)),
            (f"ring({n})", Topology.ring(n)),
            (f"balanced_tree({n})", Topology.balanced_tree(n)),
            (f"balanced_tree({n}, 3)", Topology.balanced_tree(n, 3)),
            (f"k_nearest({n}, 1)", Topology.k_nearest(n, 1)),
            (f"k_nearest({n}, {n})", Topology.k_nearest(n, n)),
            (f"k_nearest({n}, {(n + 1) // 2})", Topology.k_nearest(n, (n + 1) // 2)),
        ]
        for seed in range(3):
            extra = min(seed * n, n * (n - 1))
            out.append(
                (f"random({n}, {seed}, {extra})", Topology.random_spanning_tree(n, seed, extra))
            )
    return out + [(name, Topology.preset(name)) for name in PRESETS]


@pytest.mark.parametrize(("name", "t"), _generated(), ids=lambda x: x if isinstance(x, str) else "")
def test_matrix_invariants(name: str, t: Topology) -> None:
    n = t.n_followers
    np.testing.assert_array_equal(t.laplacian.sum(axis=1), np.zeros(n))
    np.testing.assert_array_equal(t.degree, np.diag(t.adjacency.sum(axis=1)))
    np.testing.assert_array_equal(t.H, t.laplacian + np.diag(t.leader_gains))
    assert np.all(np.diag(t.adjacency) == 0)
    assert np.linalg.matrix_rank(t.H) == n
    assert np.all(np.linalg.eigvals(t.H).real > EIG_ATOL)  # nonsingular M-matrix
    assert unreachable_followers(n, t.edges) == []
    assert t.depth() == int(t.hop_distances.max()) >= 1
    np.testing.assert_array_equal(t.listens_to_leader, t.leader_gains > 0)


@pytest.mark.parametrize(("name", "t"), _generated(), ids=lambda x: x if isinstance(x, str) else "")
def test_solve_H_matches_numpy(name: str, t: Topology) -> None:
    rng = np.random.default_rng(7)
    n = t.n_followers
    for rhs in (rng.normal(size=n), rng.normal(size=(n, 3))):
        np.testing.assert_allclose(t.solve_H(rhs), np.linalg.solve(t.H, rhs), rtol=SOLVE_RTOL)
        np.testing.assert_allclose(
            t.solve_H_transpose(rhs), np.linalg.solve(t.H.T, rhs), rtol=SOLVE_RTOL
        )
    assert t.H_lu() is t.H_lu()  # cached


@pytest.mark.parametrize("n", SIZES)
def test_depths(n: int) -> None:
    assert Topology.chain(n).depth() == n
    assert Topology.star(n).depth() == 1
    assert Topology.ring(n).depth() == n
    assert Topology.k_nearest(n, n).depth() == 1
    assert Topology.balanced_tree(n, 1) == Topology.chain(n)
    assert Topology.k_nearest(n, 1) == Topology.chain(n)
    assert Topology.balanced_tree(n).depth() == int(np.floor(np.log2(n + 1)))


def test_generator_structure() -> None:
    assert [e[:2] for e in Topology.ring(4).edges] == [(0, 1), (1, 2), (2, 3), (3, 4), (4, 1)]
    assert Topology.ring(1).edges == ((0, 1, 1.0),)
    assert [e[:2] for e in Topology.balanced_tree(6).edges] == [
        (0, 1), (0, 2), (1, 3), (1, 4), (2, 5), (2, 6)
    ]  # fmt: skip
    assert [e[:2] for e in Topology.k_nearest(4, 2).edges] == [
        (0, 1), (0, 2), (1, 2), (1, 3), (2, 3), (2, 4), (3, 4)
    ]  # fmt: skip
    tree = Topology.random_spanning_tree(10, 42)
    assert len(tree.edges) == 10
    assert all(len(tree.in_neighbors(i)) + tree.listens_to_leader[i - 1] == 1 for i in range(1, 11))
    assert Topology.random_spanning_tree(10, 42, extra_edges=5) == Topology.random_spanning_tree(
        10, np.random.default_rng(42), extra_edges=5
    )
    assert len(Topology.random_spanning_tree(10, 42, extra_edges=5).edges) == 15
    full = Topology.random_spanning_tree(4, 0, extra_edges=12)
    assert len(full.edges) == 16  # every possible edge
    seeds = {Topology.random_spanning_tree(6, s) for s in range(20)}
    assert len(seeds) > 1


def test_neighbours_and_leader_mask_paper5() -> None:
    t = Topology.preset("paper5")
    assert t.in_neighbors(1) == (2, 3, 4)
    assert t.in_neighbors(3) == (2,)
    assert t.in_neighbors(4) == ()
    assert t.out_neighbors(2) == (1, 3)
    assert t.out_neighbors(1) == ()
    assert t.listens_to_leader.tolist() == [False, False, True, True]
    np.testing.assert_array_equal(t.leader_gains, [0, 0, 1, 1])
    np.testing.assert_array_equal(t.hop_distances, [2, 2, 1, 1])
    assert t.depth() == 2


def test_immutability_and_io() -> None:
    t = Topology.from_edges([(0, 2, 2.0), (2, 1), (1, 3, 0.5)])
    with pytest.raises(AttributeError):
        t.n_followers = 5  # type: ignore[misc]
    with pytest.raises(ValueError):
        t.laplacian[0, 0] = 9.0
    data = json.loads(json.dumps(t.to_dict()))
    assert data == {"n_followers": 3, "edges": [[0, 2, 2.0], [1, 3, 0.5], [2, 1, 1.0]]}
    assert Topology.from_dict(data) == t
    assert eval(repr(t), {"Topology": Topology}) == t  # noqa: S307 - repr round trip
    assert repr(Topology.chain(2)) == "Topology.from_edges([(0, 1), (1, 2)], n_followers=2)"
    assert Topology(3, [(2, 1), (0, 2), (1, 3, 0.5)]) != t
    assert hash(Topology.chain(3)) == hash(Topology.chain(3))
    assert Topology.from_edges([(0, 1)], n_followers=1) == Topology.chain(1)


# --------------------------------------------------------------------------- property tests


def _reachable_by_bfs(n: int, edges: list[tuple[int, int]]) -> set[int]:
    """Followers reachable from node 0, via scipy's csgraph BFS."""
    graph = np.zeros((n + 1, n + 1))
    for j, i in edges:
        graph[j, i] = 1.0  # sender -> receiver
    order = breadth_first_order(graph, 0, directed=True, return_predecessors=False)
    return {int(k) for k in order} - {0}


def _reachable_by_closure(n: int, edges: list[tuple[int, int]]) -> set[int]:
    """Followers reachable from node 0, via the transitive closure (I + G)^(n) > 0."""
    step = np.eye(n + 1, dtype=np.int64)
    for j, i in edges:
        step[j, i] = 1
    closure = np.eye(n + 1, dtype=np.int64)
    for _ in range(n):
        closure = np.minimum(closure @ step, 1)
    return {int(k) for k in np.flatnonzero(closure[0]) if k != 0}


def _exact_rank(matrix: np.ndarray) -> int:
    """Rank by Gaussian elimination over the rationals (exact for integer matrices)."""
    rows = [[Fraction(int(x)) for x in row] for row in matrix]
    rank, n_cols = 0, len(rows[0]) if rows else 0
    for col in range(n_cols):
        pivot = next((r for r in range(rank, len(rows)) if rows[r][col] != 0), None)
        if pivot is None:
            continue
        rows[rank], rows[pivot] = rows[pivot], rows[rank]
        for r in range(len(rows)):
            if r != rank and rows[r][col] != 0:
                factor = rows[r][col] / rows[rank][col]
                rows[r] = [a - factor * b for a, b in zip(rows[r], rows[rank], strict=True)]
        rank += 1
    return rank


def _h_from_edges(n: int, edges: list[tuple[int, int]]) -> np.ndarray:
    """H = L̄ + B̄ built independently of the library (row = receiver)."""
    h = np.zeros((n, n), dtype=np.int64)
    for j, i in edges:
        h[i - 1, i - 1] += 1
        if j != 0:
            h[i - 1, j - 1] -= 1
    return h


@st.composite
def digraphs(draw: st.DrawFn) -> tuple[int, list[tuple[int, int]]]:
    n = draw(st.integers(min_value=1, max_value=11))  # n + 1 <= 12 nodes
    possible = [(j, i) for i in range(1, n + 1) for j in range(n + 1) if j != i]
    edges = draw(st.lists(st.sampled_from(possible), unique=True, max_size=len(possible)))
    return n, edges


@settings(max_examples=300, deadline=None)
@given(digraphs())
def test_reachability_and_singularity_agree(graph: tuple[int, list[tuple[int, int]]]) -> None:
    n, edges = graph
    reachable = _reachable_by_bfs(n, edges)
    assert reachable == _reachable_by_closure(n, edges)
    expected = sorted(set(range(1, n + 1)) - reachable)
    assert unreachable_followers(n, edges) == expected

    h = _h_from_edges(n, edges)
    singular = _exact_rank(h) < n
    assert singular == bool(expected)
    assert singular == (np.linalg.matrix_rank(h) < n)
    if expected:
        with pytest.raises(TopologyError, match=rf"followers \[{', '.join(map(str, expected))}\]"):
            Topology.from_edges(edges, n_followers=n)
    else:
        t = Topology.from_edges(edges, n_followers=n)
        np.testing.assert_array_equal(t.H, h)
        assert set(np.flatnonzero(t.hop_distances > 0) + 1) == reachable


# --------------------------------------------------------------------------- drawing


@pytest.mark.parametrize("layout", ["layered", "circular"])
@pytest.mark.parametrize("name", ["paper5", "paper9"])
def test_draw_headless(name: str, layout: str, tmp_path: object) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    t = Topology.preset(name)
    fig = t.draw(layout=layout)
    assert isinstance(fig, Figure)
    (ax,) = fig.axes
    (nodes,) = [c for c in ax.collections if c.get_gid() == "topology-nodes"]
    assert len(nodes.get_offsets()) == t.n_followers + 1
    labels = {txt.get_text() for txt in ax.texts}
    assert {"L", *map(str, range(1, t.n_followers + 1))} <= labels
    assert len(ax.patches) == len(t.edges)
    FigureCanvasAgg(fig).draw()  # renders with Agg, no pyplot or global backend
    fig.savefig(tmp_path / "topology.png")  # type: ignore[operator]


def test_draw_weights_and_given_axes() -> None:
    from matplotlib.figure import Figure

    fig = Figure()
    ax = fig.add_subplot()
    t = Topology.from_edges([(0, 1, 2.5), (1, 2), (2, 1, 0.5)])
    assert t.draw(ax) is fig
    assert {"2.5", "1", "0.5"} <= {txt.get_text() for txt in ax.texts}
    fig2 = Topology.chain(3).draw()
    assert len(fig2.axes[0].texts) == 4  # node labels only: unit weights are not labelled
