"""Communication topology of a leader-follower team (paper section 2, eqs. 5-10).

Conventions (used throughout mrms):

* The leader is node ``0``; the followers are nodes ``1..n``.
* An edge ``(j, i)`` or ``(j, i, w)`` means follower ``i`` *receives* from node
  ``j`` (information flows ``j -> i``), with weight ``w > 0`` (default 1).
* ``Ā`` (:attr:`Topology.adjacency`) is ``n x n`` with ``Ā[i-1, j-1] = a_ij`` =
  weight of edge ``(j, i)``: row = receiver. The paper's printed matrices
  confirm this reading (row 1 of the 5-arm ``A`` is ``[0 0 I I I]`` and row 1
  of its ``L̄`` is ``[3I -I -I -I]``).
* ``D̄ = diag(row sums of Ā)``, ``L̄ = D̄ - Ā`` (eq. 7), ``b_i`` = weight of edge
  ``(0, i)``, ``B̄ = diag(b)`` (eqs. 9-10) and ``H = L̄ + B̄``.

All matrices are scalar ``n x n``. The paper's block matrices are these
``⊗ I_m`` (eq. 8 with ``a_ij = I_m``); :meth:`Topology.block` forms them.

``H`` is nonsingular iff every follower has a directed path from the leader
(a directed spanning tree rooted at the leader); it is then a nonsingular
M-matrix, all its eigenvalues have positive real part. A :class:`Topology`
can only be built for such graphs; :func:`unreachable_followers` checks an
edge list without raising.
"""

from __future__ import annotations

import numbers
from collections import deque
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from mrms import _validate as _v
from mrms import limits
from mrms.errors import DimensionError, TopologyError
from mrms.team._draw import LAYOUTS, draw_topology

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["GENERATORS", "LAYOUTS", "PRESETS", "Topology", "unreachable_followers"]

#: Names accepted by :meth:`Topology.preset`.
PRESETS: tuple[str, ...] = ("paper5", "paper9")

#: Names accepted by :meth:`Topology.block`.
_BLOCK_NAMES: tuple[str, ...] = (
    "H",
    "adjacency",
    "degree",
    "full_adjacency",
    "laplacian",
    "leader_matrix",
)

#: Relative tolerance for "this block is a multiple of I_m" in from_block_adjacency.
_BLOCK_RTOL = 1e-12

Edge = tuple[int, int, float]

# Paper, Case 1 (Figure 2), read from the printed A (rows = receivers).
_PAPER5_EDGES: tuple[tuple[int, int], ...] = (
    (2, 1), (3, 1), (4, 1),  # follower 1 receives from 2, 3, 4
    (3, 2),                  # follower 2 receives from 3
    (0, 3), (2, 3),          # follower 3 receives from the leader and 2
    (0, 4),                  # follower 4 receives from the leader
)  # fmt: skip

# Paper, Case 2 (Figure 8). The printed 9-arm A is garbled (its last row has 8
# blocks, rows 7 and 8 contradict L̄), so the edges come from the printed L̄ and
# B̄, which agree with each other. Off-diagonal -1 in row i, column j of L̄ means
# i receives from j; the diagonal (in-degree among followers) matches each row:
#   row 1 [ 3 -1 -1 -1  0  0  0  0] -> 1 receives from 2, 3, 4
#   row 2 [ 0  2 -1  0  0 -1  0  0] -> 2 receives from 3, 6
#   row 3 [ 0 -1  3  0 -1  0 -1  0] -> 3 receives from 2, 5, 7
#   row 4 [ 0  0  0  0  0  0  0  0] -> 4 receives from no follower
#   row 5 [ 0  0  0 -1  1  0  0  0] -> 5 receives from 4
#   row 6 [ 0  0  0  0  0  0  0  0] -> 6 receives from no follower
#   row 7 [ 0 -1 -1  0  0  0  3 -1] -> 7 receives from 2, 3, 8
#   row 8 [ 0  0  0  0 -1  0  0  1] -> 8 receives from 5
#   B̄ = diag(0, 0, 1, 1, 0, 1, 0, 0)  -> 3, 4, 6 receive from the leader
# Rows 1-6 of the printed A agree with this; its row 7 (leader only) and row 8
# (followers 2, 3 in an 8-block row) do not, and are ignored. Every follower is
# reachable: 0 -> 3, 4, 6; 3 -> 1, 2, 7; 4 -> 5; 5 -> 8.
_PAPER9_EDGES: tuple[tuple[int, int], ...] = (
    (2, 1), (3, 1), (4, 1),
    (3, 2), (6, 2),
    (0, 3), (2, 3), (5, 3), (7, 3),
    (0, 4),
    (4, 5),
    (0, 6),
    (2, 7), (3, 7), (8, 7),
    (5, 8),
)  # fmt: skip

_PRESET_EDGES: dict[str, tuple[tuple[int, int], ...]] = {
    "paper5": _PAPER5_EDGES,
    "paper9": _PAPER9_EDGES,
}


#: ``topology.generator`` values of an experiment -> :class:`Topology` class methods.
GENERATORS: dict[str, str] = {
    "chain": "chain", "star": "star", "ring": "ring", "balanced-tree": "balanced_tree",
    "random-tree": "random_spanning_tree", "k-nearest": "k_nearest",
}


# --------------------------------------------------------------------------- validation


def _check_count(name: str, value: object, minimum: int) -> int:
    """Return ``value`` as int, or raise TopologyError if it is not an int >= minimum."""
    return _v.integer(value, _v.key("topology", name), minimum, error=TopologyError)


def _check_followers(name: str, value: object) -> int:
    """A follower count: an int >= 1 within the limit ``MRMS_MAX_FOLLOWERS`` (checked before
    anything of size n is built; the topology's matrices hold n² numbers)."""
    n = _check_count(name, value, 1)
    limits.check("followers", n, where=_v.key("topology", name), what=f"{n} followers",
                 error=TopologyError)
    return n


def _listed(nodes: Sequence[int], most: int = 20) -> str:
    """``[1, 2, 3]``, or the first ``most`` and how many there are in all."""
    if len(nodes) <= most:
        return str(list(nodes))
    return f"[{', '.join(map(str, nodes[:most]))}, ...] ({len(nodes)} in all)"


def _split_edge(edge: object, default_weight: float) -> tuple[object, object, object]:
    try:
        items: tuple[object, ...] = tuple(edge)  # type: ignore[arg-type]
    except TypeError:
        items = ()
    if len(items) == 2:
        return items[0], items[1], default_weight
    if len(items) == 3:
        return items
    raise TopologyError(f"edge {edge!r} must be a pair (j, i) or a triple (j, i, weight)")


def _normalize_edges(
    edges: Iterable[Sequence[Any]], n_followers: int | None, weights: Any = None
) -> tuple[int, tuple[Edge, ...]]:
    """Validate an edge list; return ``(n_followers, sorted (j, i, w) tuple)``.

    Checks everything except reachability. ``n_followers=None`` infers it from the
    largest node index.
    """
    if isinstance(edges, (str, bytes)) or not isinstance(edges, Iterable):
        raise TopologyError(f"edges must be an iterable of (j, i) or (j, i, w), got {edges!r}")
    edges = list(edges)
    if weights is None or isinstance(weights, numbers.Real):
        default = 1.0 if weights is None else weights
        raw = [_split_edge(e, default) for e in edges]  # type: ignore[arg-type]
    else:
        weights = list(weights)
        if len(weights) != len(edges):
            raise TopologyError(
                f"weights has {len(weights)} entries but there are {len(edges)} edges; "
                "give one weight per edge, a single number, or None"
            )
        raw = []
        for e, w in zip(edges, weights, strict=True):
            j, i, _ = _split_edge(e, 1.0)
            if len(tuple(e)) == 3:
                raise TopologyError(
                    f"edge {tuple(e)!r} carries its own weight and weights is given too; "
                    "use either (j, i, w) triples or (j, i) pairs with weights"
                )
            raw.append((j, i, w))

    for j, i, _ in raw:
        for node in (j, i):
            _v.integer(node, f"edge ({j!r}, {i!r}): node index (0 = leader, 1..n = followers)",
                       0, error=TopologyError)
    if n_followers is None:
        if not raw:
            raise TopologyError("cannot infer n_followers from an empty edge list; pass it")
        n = max(max(int(j), int(i)) for j, i, _ in raw)  # type: ignore[call-overload]
        n = _check_followers("n_followers (inferred from the largest node index)", n)
    else:
        n = _check_followers("n_followers", n_followers)

    seen: set[tuple[int, int]] = set()
    out: list[Edge] = []
    for j_raw, i_raw, w_raw in raw:
        j, i = int(j_raw), int(i_raw)  # type: ignore[call-overload]
        name = f"edge ({j}, {i})"
        if j == i:
            raise TopologyError(f"{name} is a self loop; an edge (j, i) needs j != i")
        if i == 0:
            raise TopologyError(
                f"{name} points into the leader (node 0); the leader receives nothing, "
                f"receivers must be followers 1..{n}"
            )
        if j > n or i > n:
            raise TopologyError(
                f"{name}: node {max(j, i)} is out of range; with n_followers={n} valid nodes "
                f"are 0 (leader) and 1..{n} (followers)"
            )
        if (j, i) in seen:
            raise TopologyError(f"{name} appears twice; each edge may be given once")
        seen.add((j, i))
        w = _v.real(w_raw, f"{name}: weight", 0.0, low_open=True, error=TopologyError)
        out.append((j, i, w))
    return n, tuple(sorted(out))


def _hop_distances(n: int, edges: Iterable[Sequence[Any]]) -> np.ndarray:
    """BFS hop distance from the leader for nodes 0..n; -1 where unreachable."""
    succ: list[list[int]] = [[] for _ in range(n + 1)]
    for e in edges:
        succ[int(e[0])].append(int(e[1]))
    dist = np.full(n + 1, -1, dtype=int)
    dist[0] = 0
    queue = deque([0])
    while queue:
        j = queue.popleft()
        for i in succ[j]:
            if dist[i] < 0:
                dist[i] = dist[j] + 1
                queue.append(i)
    return dist


def unreachable_followers(n_followers: int, edges: Iterable[Sequence[Any]]) -> list[int]:
    """Followers with no directed path from the leader.

    Args:
        n_followers: Number of followers ``n``.
        edges: ``(j, i)`` or ``(j, i, w)`` items, ``j -> i``; validated as in
            :meth:`Topology.from_edges` (reachability aside).

    Returns:
        Sorted 1-based ids of the unreachable followers; empty iff the graph has a
        directed spanning tree rooted at the leader (iff ``H`` is nonsingular).

    Raises:
        TopologyError: If the edge list itself is invalid.
    """
    n, normalized = _normalize_edges(edges, n_followers)
    dist = _hop_distances(n, normalized)
    return [int(k) for k in np.flatnonzero(dist[1:] < 0) + 1]


def _readonly(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


# --------------------------------------------------------------------------- Topology


@dataclass(frozen=True)
class Topology:
    """Directed communication graph of one leader (node 0) and ``n`` followers.

    Immutable and validated at construction: the edges are checked (see
    :meth:`from_edges`) and every follower must be reachable from the leader.
    ``Topology(n_followers, edges)`` accepts the same edges as :meth:`from_edges`
    and stores them normalized as a sorted tuple of ``(j, i, w)``.

    Attributes:
        n_followers: Number of followers ``n >= 1``.
        edges: Sorted tuple of ``(j, i, w)``: follower ``i`` receives from node
            ``j`` with weight ``w > 0``.

    Raises:
        TopologyError: For invalid edges or followers unreachable from the leader.
    """

    n_followers: int
    edges: tuple[Edge, ...]
    _adjacency: np.ndarray = field(init=False, repr=False, compare=False)
    _b: np.ndarray = field(init=False, repr=False, compare=False)
    _dist: np.ndarray = field(init=False, repr=False, compare=False)
    _cache: dict[str, Any] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        n, edges = _normalize_edges(self.edges, self.n_followers)
        dist = _hop_distances(n, edges)
        missing = [int(k) for k in np.flatnonzero(dist[1:] < 0) + 1]
        if missing:
            reachable = [int(k) for k in np.flatnonzero(dist[1:] >= 0) + 1]
            raise TopologyError(
                f"followers {_listed(missing)} cannot be reached from the leader (node 0); "
                "every follower needs a directed path from the leader: add an edge from the "
                f"leader or from a reachable follower (reachable: {_listed(reachable)})"
            )
        adjacency = np.zeros((n, n))
        b = np.zeros(n)
        for j, i, w in edges:
            if j == 0:
                b[i - 1] = w
            else:
                adjacency[i - 1, j - 1] = w
        object.__setattr__(self, "n_followers", n)
        object.__setattr__(self, "edges", edges)
        object.__setattr__(self, "_adjacency", _readonly(adjacency))
        object.__setattr__(self, "_b", _readonly(b))
        object.__setattr__(self, "_dist", _readonly(dist))
        object.__setattr__(self, "_cache", {})

    # ------------------------------------------------------------------ constructors

    @classmethod
    def from_edges(
        cls,
        edges: Iterable[Sequence[Any]],
        n_followers: int | None = None,
        weights: float | Sequence[float] | None = None,
    ) -> Topology:
        """Build a topology from an edge list.

        Args:
            edges: ``(j, i)`` or ``(j, i, w)`` items: follower ``i`` receives from
                node ``j`` (0 = leader). Indices are integers.
            n_followers: Number of followers; inferred from the largest node index
                if ``None`` (pass it when the last follower would not appear).
            weights: ``None`` (weights from the triples, else 1), one number for
                all ``(j, i)`` pairs, or one weight per edge (then edges must be
                pairs).

        Raises:
            TopologyError: Naming the offending edge for self loops, edges into
                the leader, non-integer or out-of-range nodes, duplicates, and
                non-positive or non-finite weights; ``n_followers < 1``; or
                followers unreachable from the leader.
        """
        n, normalized = _normalize_edges(edges, n_followers, weights)
        return cls(n, normalized)

    @classmethod
    def from_block_adjacency(cls, A: Any, m: int | None = None) -> Topology:
        """Build a topology from the paper's adjacency matrix (eq. 5).

        ``A`` is ``(n+1)m x (n+1)m`` with blocks ``a_kl = w_kl I_m`` (row = receiver,
        block row 0 = leader, which must be zero), or the scalar ``(n+1) x (n+1)``
        form (``m = 1``).

        Inferring ``m``: if ``m`` is ``None`` it is taken as the number of leading
        all-zero rows of ``A``. For a valid graph this is exact: the leader's block
        row is zero and every follower receives from some node (needed to be
        reachable), so its rows are nonzero. Pass ``m`` explicitly for the scalar
        form whenever the first follower's row could be zero, or whenever in doubt.

        Args:
            A: Square, nonnegative, finite matrix.
            m: Block size (joints per arm), or ``None`` to infer it as above.

        Raises:
            TopologyError: If ``A`` is not square and finite, its size is not a
                multiple of ``m``, it has negative entries, a block is not a scalar
                multiple of ``I_m``, the leader's row is nonzero, a diagonal block
                (self loop) is nonzero, or the graph fails :meth:`from_edges`.
        """
        A = np.asarray(A, dtype=float)
        if A.ndim != 2 or A.shape[0] != A.shape[1] or A.shape[0] < 2:
            raise TopologyError(f"adjacency must be a square matrix of size >= 2, got {A.shape}")
        if not np.all(np.isfinite(A)):
            raise TopologyError("adjacency has non-finite entries")
        if np.any(A < 0):
            r, c = np.argwhere(A < 0)[0]
            raise TopologyError(f"adjacency entry ({r}, {c}) = {A[r, c]} is negative")
        size = A.shape[0]
        how = ""
        if m is None:
            zero_rows = ~np.any(A != 0, axis=1)
            m = int(np.argmin(zero_rows)) if not zero_rows.all() else size
            how = f" (m={m} inferred from the leading zero rows; pass m explicitly)"
        m = _check_count("m", m, 1)
        if size % m or size // m < 2:
            raise TopologyError(
                f"adjacency of size {size} is not (n+1)*m with n >= 1 followers for m={m}{how}"
            )
        n = size // m - 1
        blocks = A.reshape(n + 1, m, n + 1, m).transpose(0, 2, 1, 3)  # [k, l] = a_kl
        diag = np.einsum("klpp->klp", blocks)
        scale = np.abs(A).max()
        tol = _BLOCK_RTOL * scale
        weights = diag[:, :, 0]
        off = blocks - weights[:, :, None, None] * np.eye(m)
        bad = np.argwhere(np.abs(off).max(axis=(2, 3)) > tol)
        if len(bad):
            k, c = bad[0]
            raise TopologyError(
                f"block ({k}, {c}) of the adjacency (rows {k * m}:{(k + 1) * m}, columns "
                f"{c * m}:{(c + 1) * m}) is not a scalar multiple of I_{m}: "
                f"{blocks[k, c].tolist()}; blocks must be w*I_m with w >= 0{how}"
            )
        if np.any(weights[0] > 0):
            cols = [int(c) for c in np.flatnonzero(weights[0] > 0)]
            raise TopologyError(
                f"block row 0 (the leader) must be zero, the leader receives nothing; it has "
                f"nonzero blocks in block columns {cols}{how}"
            )
        edges = [(int(c), int(k), float(weights[k, c])) for k, c in np.argwhere(weights > 0)]
        return cls.from_edges(edges, n_followers=n)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Topology:
        """Inverse of :meth:`to_dict`: ``{"n_followers": n, "edges": [[j, i, w], ...]}``.

        Raises:
            TopologyError: If keys are missing or unknown, or the graph is invalid.
        """
        key = _v.key("topology")
        data = _v.table(data, key, error=TopologyError)
        _v.known_keys(data, key, ("n_followers", "edges"), error=TopologyError)
        _v.required_keys(data, key, ("n_followers", "edges"), error=TopologyError)
        return cls.from_edges(data["edges"], n_followers=data["n_followers"])

    @classmethod
    def preset(cls, name: str) -> Topology:
        """A topology used in the paper.

        Args:
            name: ``"paper5"`` (Case 1, Figure 2: 4 followers) or ``"paper9"``
                (Case 2, Figure 8: 8 followers, derived from the printed L̄ and B̄).

        Raises:
            TopologyError: For an unknown name; the message lists :data:`PRESETS`.
        """
        _v.choice(name, _v.key("topology", "preset"), PRESETS, error=TopologyError)
        return cls.from_edges(_PRESET_EDGES[name])

    # ------------------------------------------------------------------ generators

    @classmethod
    def chain(cls, n: int) -> Topology:
        """Chain ``0 -> 1 -> 2 -> ... -> n`` (depth ``n``)."""
        n = _check_followers("n (number of followers)", n)
        return cls.from_edges([(k - 1, k) for k in range(1, n + 1)], n)

    @classmethod
    def star(cls, n: int) -> Topology:
        """Every follower receives from the leader only (depth 1)."""
        n = _check_followers("n (number of followers)", n)
        return cls.from_edges([(0, k) for k in range(1, n + 1)], n)

    @classmethod
    def ring(cls, n: int) -> Topology:
        """Directed ring ``1 -> 2 -> ... -> n -> 1`` plus the leader link ``0 -> 1``.

        For ``n = 1`` this is just ``0 -> 1``.
        """
        n = _check_followers("n (number of followers)", n)
        edges = [(0, 1)] + [(k, k + 1) for k in range(1, n)]
        if n >= 2:
            edges.append((n, 1))
        return cls.from_edges(edges, n)

    @classmethod
    def balanced_tree(cls, n: int, branching: int = 2) -> Topology:
        """Breadth-first tree rooted at the leader: node ``k`` receives from ``(k-1)//branching``.

        Nodes ``1..branching`` hear the leader, the next ``branching**2`` hear them,
        and so on; ``branching=1`` is :meth:`chain`.
        """
        n = _check_followers("n (number of followers)", n)
        branching = _check_count("branching", branching, 1)
        return cls.from_edges([((k - 1) // branching, k) for k in range(1, n + 1)], n)

    @classmethod
    def random_spanning_tree(
        cls, n: int, seed: int | np.random.Generator, extra_edges: int = 0
    ) -> Topology:
        """Random directed spanning tree rooted at the leader, plus random extra edges.

        With ``rng = numpy.random.default_rng(seed)``: the followers are put in a
        random order ``v_1..v_n``; ``v_k`` receives from a parent drawn uniformly
        from ``{leader, v_1, ..., v_(k-1)}``. Then ``extra_edges`` distinct further
        edges are drawn uniformly from the remaining valid ones (no self loops, none
        into the leader, no duplicates).

        Args:
            n: Number of followers, ``>= 1``.
            seed: Seed or generator for :func:`numpy.random.default_rng`.
            extra_edges: ``0 <= extra_edges <= n*(n-1)`` (the number of free edges).

        Raises:
            TopologyError: For invalid ``n``, ``extra_edges`` or a ``None`` seed.
        """
        n = _check_followers("n (number of followers)", n)
        extra_edges = _check_count("extra_edges", extra_edges, 0)
        if extra_edges > n * (n - 1):
            raise TopologyError(
                f"random_spanning_tree: extra_edges={extra_edges} exceeds the {n * (n - 1)} "
                f"edges left after the tree for n={n}; use 0..{n * (n - 1)}"
            )
        if seed is None:
            raise TopologyError("random_spanning_tree: seed must be an int or numpy Generator")
        rng = np.random.default_rng(seed)
        order = [0] + [int(v) for v in rng.permutation(np.arange(1, n + 1))]
        tree = {(order[int(rng.integers(0, k))], order[k]) for k in range(1, n + 1)}
        free = [(j, i) for i in range(1, n + 1) for j in range(n + 1) if j != i]
        free = [e for e in free if e not in tree]
        picked = rng.choice(len(free), size=extra_edges, replace=False)
        return cls.from_edges(sorted(tree) + [free[int(p)] for p in picked], n)

    @classmethod
    def k_nearest(cls, n: int, k: int) -> Topology:
        """Nodes ``0, 1, ..., n`` on a line; each follower hears its ``k`` nearest predecessors.

        Follower ``i`` receives from nodes ``max(0, i-k) .. i-1``: followers
        ``1..k`` also hear the leader, and follower ``i <= k`` has only ``i``
        predecessors. ``k = 1`` is :meth:`chain`, ``k = n`` makes every follower
        hear every node before it.

        Raises:
            TopologyError: Unless ``n >= 1`` and ``1 <= k <= n``.
        """
        n = _check_followers("n (number of followers)", n)
        k = _check_count("k (neighbours per follower)", k, 1)
        if k > n:
            raise TopologyError(
                f"k_nearest: k={k} exceeds n={n}; use 1 <= k <= n (k = n already connects "
                "every follower to all its predecessors)"
            )
        edges = [(j, i) for i in range(1, n + 1) for j in range(max(0, i - k), i)]
        return cls.from_edges(edges, n)

    # ------------------------------------------------------------------ matrices

    @property
    def adjacency(self) -> np.ndarray:
        """Ā, shape ``(n, n)``: ``[i-1, j-1]`` = weight of edge ``(j, i)`` (eq. 6). Read-only."""
        return self._adjacency

    @property
    def degree(self) -> np.ndarray:
        """D̄ = diag(row sums of Ā), shape ``(n, n)`` (eq. 7)."""
        return self._cached("degree", lambda: np.diag(self._adjacency.sum(axis=1)))

    @property
    def laplacian(self) -> np.ndarray:
        """L̄ = D̄ - Ā, shape ``(n, n)`` (eq. 7); rows sum to zero."""
        return self._cached("laplacian", lambda: self.degree - self._adjacency)

    @property
    def leader_gains(self) -> np.ndarray:
        """b, shape ``(n,)``: ``b[i-1]`` = weight of edge ``(0, i)``, 0 if none (eq. 10)."""
        return self._b

    @property
    def leader_matrix(self) -> np.ndarray:
        """B̄ = diag(b), shape ``(n, n)`` (eq. 9)."""
        return self._cached("leader_matrix", lambda: np.diag(self._b))

    @property
    def H(self) -> np.ndarray:  # noqa: N802 - the paper's symbol
        """H = L̄ + B̄, shape ``(n, n)``: a nonsingular M-matrix."""
        return self._cached("H", lambda: self.laplacian + self.leader_matrix)

    @property
    def full_adjacency(self) -> np.ndarray:
        """Scalar form of the paper's A (eq. 5), shape ``(n+1, n+1)``; row 0 is zero."""

        def build() -> np.ndarray:
            full = np.zeros((self.n_followers + 1,) * 2)
            full[1:, 0] = self._b
            full[1:, 1:] = self._adjacency
            return full

        return self._cached("full_adjacency", build)

    def block(self, name: str, m: int) -> np.ndarray:
        """The paper's block form ``matrix ⊗ I_m`` of a named matrix.

        Args:
            name: One of ``"H"``, ``"adjacency"``, ``"degree"``, ``"full_adjacency"``
                (eq. 5, shape ``((n+1)m, (n+1)m)``), ``"laplacian"``, ``"leader_matrix"``.
            m: Joints per arm, ``>= 1``.

        Returns:
            Array of shape ``(n m, n m)`` (``((n+1) m, (n+1) m)`` for ``full_adjacency``).

        Raises:
            TopologyError: For an unknown name (the valid ones are listed) or ``m < 1``.
        """
        _v.choice(name, "matrix name", _BLOCK_NAMES, error=TopologyError)
        m = _check_count("m", m, 1)
        return np.kron(getattr(self, name), np.eye(m))

    # ------------------------------------------------------------------ graph queries

    @property
    def listens_to_leader(self) -> np.ndarray:
        """Boolean mask, shape ``(n,)``: ``[i-1]`` is True iff follower ``i`` hears the leader."""
        return self._cached("listens", lambda: self._b > 0)

    @property
    def hop_distances(self) -> np.ndarray:
        """Hop distance from the leader, shape ``(n,)``: ``[i-1]`` for follower ``i`` (BFS)."""
        return self._dist[1:]

    def depth(self) -> int:
        """Largest hop distance from the leader to a follower (BFS); ``chain(n)`` has ``n``."""
        return int(self._dist.max())

    def _check_follower(self, i: int) -> int:
        try:
            return _v.integer(i, "follower", 1, self.n_followers, error=TopologyError)
        except TopologyError:
            raise TopologyError(
                f"follower {i!r} does not exist; followers are 1..{self.n_followers} "
                "(the leader, node 0, is described by listens_to_leader)"
            ) from None

    def in_neighbors(self, i: int) -> tuple[int, ...]:
        """Followers that follower ``i`` receives from (1-based ids, leader excluded).

        Whether ``i`` also hears the leader is ``listens_to_leader[i-1]``.
        """
        i = self._check_follower(i)
        return tuple(int(j) + 1 for j in np.flatnonzero(self._adjacency[i - 1]))

    def out_neighbors(self, i: int) -> tuple[int, ...]:
        """Followers that receive from follower ``i`` (1-based ids).

        These are the followers whose errors enter ``i``'s adaptive update through
        ``Hᵀ`` (see the paper notes on the transpose).
        """
        i = self._check_follower(i)
        return tuple(int(j) + 1 for j in np.flatnonzero(self._adjacency[:, i - 1]))

    # ------------------------------------------------------------------ numerics

    def H_lu(self) -> tuple[np.ndarray, np.ndarray]:  # noqa: N802 - the paper's symbol
        """Cached :func:`scipy.linalg.lu_factor` of ``H`` (read-only arrays)."""

        def build() -> tuple[np.ndarray, np.ndarray]:
            import scipy.linalg  # here, not at import time: `import mrms` stays light

            lu, piv = scipy.linalg.lu_factor(self.H)
            return _readonly(lu), _readonly(piv)

        return self._cached("H_lu", build)

    def solve_H(self, rhs: Any) -> np.ndarray:  # noqa: N802 - the paper's symbol
        """Solve ``H X = rhs`` for ``rhs`` of shape ``(n,)`` or ``(n, k)``.

        Raises:
            DimensionError: If ``rhs`` does not have ``n`` rows.
        """
        import scipy.linalg

        return scipy.linalg.lu_solve(self.H_lu(), self._check_rhs(rhs), trans=0)

    def solve_H_transpose(self, rhs: Any) -> np.ndarray:  # noqa: N802 - the paper's symbol
        """Solve ``Hᵀ X = rhs`` for ``rhs`` of shape ``(n,)`` or ``(n, k)``.

        Raises:
            DimensionError: If ``rhs`` does not have ``n`` rows.
        """
        import scipy.linalg

        return scipy.linalg.lu_solve(self.H_lu(), self._check_rhs(rhs), trans=1)

    def _check_rhs(self, rhs: Any) -> np.ndarray:
        rhs = np.asarray(rhs, dtype=float)
        if rhs.ndim not in (1, 2) or rhs.shape[0] != self.n_followers:
            raise DimensionError(
                f"rhs must have shape ({self.n_followers},) or ({self.n_followers}, k) "
                f"(one row per follower), got {rhs.shape}"
            )
        return rhs

    def _cached(self, key: str, build: Any) -> Any:
        if key not in self._cache:
            value = build()
            if isinstance(value, np.ndarray):
                _readonly(value)
            self._cache[key] = value
        return self._cache[key]

    # ------------------------------------------------------------------ io / dunder

    def to_dict(self) -> dict[str, Any]:
        """JSON/TOML-friendly form ``{"n_followers": n, "edges": [[j, i, w], ...]}``."""
        return {"n_followers": self.n_followers, "edges": [[j, i, w] for j, i, w in self.edges]}

    def __repr__(self) -> str:
        if all(w == 1.0 for _, _, w in self.edges):
            edges = [(j, i) for j, i, _ in self.edges]
        else:
            edges = list(self.edges)  # type: ignore[arg-type]
        return f"Topology.from_edges({edges}, n_followers={self.n_followers})"

    # ------------------------------------------------------------------ drawing

    def draw(self, ax: Axes | None = None, *, layout: str = "layered") -> Figure:
        """Draw the graph: nodes (leader "L" in red), arrows ``j -> i``, weights if not all 1.

        Uses :class:`matplotlib.figure.Figure` directly when ``ax`` is ``None`` (no
        pyplot state, works headless). The node markers are one scatter collection
        with gid ``"topology-nodes"`` (``n + 1`` points, leader first).

        Args:
            ax: Axes to draw into; a new figure is made if ``None``.
            layout: ``"layered"`` (x = hop distance from the leader) or ``"circular"``.

        Returns:
            The figure holding the axes.

        Raises:
            TopologyError: For an unknown layout (the valid ones are listed).
        """
        return draw_topology(self, ax, layout=layout)
