"""Communication topology G(V, E, A) of the swarm (paper §3).

Convention (paper §3): ``A[m, n] = a_mn > 0`` means that UAV ``m`` *receives* information from UAV
``n``. The degree ``d_m`` is the sum of row ``m`` of ``A`` (in-degree), ``D = diag(d)`` and the
Laplacian is ``L = D − A``. Information flows from ``n`` to ``m`` when ``a_mn > 0``; a node is a
*spanning-tree root* when its information reaches every other node, directly or through others.
For an undirected graph (``A`` symmetric) "has a spanning tree" is the same as "connected".

Edge lists (YAML/dict data) use ``[m, n]`` or ``[m, n, weight]`` entries meaning ``a_mn = weight``
("m hears n"); for an undirected graph ``a_nm`` is set as well. Weights default to 1.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.sparse.csgraph import shortest_path


def _validate_adjacency(adjacency: Any, n: int | None, key: str) -> np.ndarray:
    try:
        a = np.array(adjacency, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{key}: must be a numeric n×n matrix ({exc})") from None
    if a.ndim != 2 or a.shape[0] != a.shape[1]:
        raise ValueError(f"{key}: must be a square n×n matrix, got shape {a.shape}")
    if n is not None and a.shape[0] != n:
        raise ValueError(f"{key}: size {a.shape[0]} does not match n = {n}")
    if a.shape[0] < 1:
        raise ValueError(f"{key}: needs at least one node")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{key}: weights must be finite")
    if np.any(a < 0):
        raise ValueError(f"{key}: weights must be non-negative")
    if np.any(np.diag(a) != 0):
        raise ValueError(f"{key}: diagonal must be zero (no self-loops)")
    return a


@dataclass(frozen=True)
class Graph:
    """Weighted communication graph; ``adjacency[m, n] = a_mn`` (m hears n)."""

    adjacency: np.ndarray
    directed: bool

    def __post_init__(self) -> None:
        a = _validate_adjacency(self.adjacency, None, "adjacency")
        if not self.directed and not np.allclose(a, a.T, rtol=0.0, atol=1e-12):
            raise ValueError("adjacency: must be symmetric for an undirected graph")
        a.setflags(write=False)
        object.__setattr__(self, "adjacency", a)

    # --- construction -------------------------------------------------------------------------
    @classmethod
    def from_adjacency(cls, adjacency: Any, directed: bool | None = None, key: str = "adjacency") -> Graph:
        """Graph from an n×n matrix; ``directed=None`` infers it (asymmetric → directed)."""
        a = _validate_adjacency(adjacency, None, key)
        if directed is None:
            directed = not np.array_equal(a, a.T)
        if not directed and not np.allclose(a, a.T, rtol=0.0, atol=1e-12):
            raise ValueError(f"{key}: must be symmetric for an undirected graph")
        return cls(a, bool(directed))

    @classmethod
    def from_edges(cls, n: int, edges: Sequence[Sequence[float]], directed: bool = False, key: str = "edges") -> Graph:
        """Graph from ``[m, n]`` / ``[m, n, weight]`` entries (a_mn = weight, default 1)."""
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
            raise ValueError(f"{key}: n must be a positive integer, got {n!r}")
        if isinstance(edges, str | bytes) or not isinstance(edges, Sequence):
            raise ValueError(f"{key}: must be a list of [m, n] or [m, n, weight] entries")
        a = np.zeros((n, n))
        for i, edge in enumerate(edges):
            where = f"{key}[{i}]"
            if isinstance(edge, str | bytes) or not isinstance(edge, Sequence) or len(edge) not in (2, 3):
                raise ValueError(f"{where}: must be [m, n] or [m, n, weight], got {edge!r}")
            m, k = edge[0], edge[1]
            for idx in (m, k):
                if isinstance(idx, bool) or not isinstance(idx, int | np.integer) or not 0 <= idx < n:
                    raise ValueError(f"{where}: node index {idx!r} must be an integer in 0..{n - 1}")
            if m == k:
                raise ValueError(f"{where}: self-loop {m}-{k} is not allowed (zero diagonal)")
            w = edge[2] if len(edge) == 3 else 1.0
            if isinstance(w, bool) or not isinstance(w, int | float) or not np.isfinite(w) or w <= 0:
                raise ValueError(f"{where}: weight must be a positive finite number, got {w!r}")
            a[int(m), int(k)] = float(w)
            if not directed:
                a[int(k), int(m)] = float(w)
        return cls(a, directed)

    @classmethod
    def from_dict(cls, data: Any, n: int | None = None, key: str = "graph") -> Graph:
        """Graph from ``{directed: bool, edges: [...]}`` or ``{directed: bool, adjacency: [[...]]}``."""
        if not isinstance(data, Mapping):
            raise ValueError(f"{key}: must be a mapping with 'edges' or 'adjacency'")
        unknown = set(data) - {"directed", "edges", "adjacency", "n"}
        if unknown:
            raise ValueError(f"{key}: unknown key(s) {sorted(unknown)}; allowed: directed, edges, adjacency, n")
        directed = data.get("directed", False)
        if not isinstance(directed, bool):
            raise ValueError(f"{key}.directed: must be true or false, got {directed!r}")
        size = data.get("n", n)
        if n is not None and size != n:
            raise ValueError(f"{key}.n: {size!r} does not match n = {n}")
        if ("edges" in data) == ("adjacency" in data):
            raise ValueError(f"{key}: give exactly one of 'edges' or 'adjacency'")
        if "adjacency" in data:
            a = _validate_adjacency(data["adjacency"], size, f"{key}.adjacency")
            if not directed and not np.allclose(a, a.T, rtol=0.0, atol=1e-12):
                raise ValueError(f"{key}.adjacency: must be symmetric when directed is false")
            return cls(a, directed)
        if size is None:
            raise ValueError(f"{key}.n: required with an edge list")
        return cls.from_edges(size, data["edges"], directed, key=f"{key}.edges")

    # --- matrices -----------------------------------------------------------------------------
    @property
    def n(self) -> int:
        """Number of nodes."""
        return int(self.adjacency.shape[0])

    @property
    def degree(self) -> np.ndarray:
        """(n,) in-degrees d_m = Σ_n a_mn."""
        return self.adjacency.sum(axis=1)

    @property
    def degree_matrix(self) -> np.ndarray:
        """(n, n) D = diag(d)."""
        return np.diag(self.degree)

    @property
    def laplacian(self) -> np.ndarray:
        """(n, n) L = D − A."""
        return self.degree_matrix - self.adjacency

    def laplacian_eigenvalues(self) -> np.ndarray:
        """Eigenvalues of L: real ascending (undirected), complex sorted by (real, imag) (directed)."""
        if not self.directed:
            return np.linalg.eigvalsh(self.laplacian)
        ev = np.linalg.eigvals(self.laplacian)
        return ev[np.lexsort((ev.imag, ev.real))]

    def edges(self) -> list[tuple[int, int, float]]:
        """``(m, n, a_mn)`` for each edge; undirected edges listed once with m < n."""
        a = np.triu(self.adjacency) if not self.directed else self.adjacency
        ms, ns = np.nonzero(a)
        return [(int(m), int(k), float(a[m, k])) for m, k in zip(ms, ns, strict=True)]

    def neighbours(self, m: int) -> np.ndarray:
        """Indices n with a_mn > 0 (the nodes m hears)."""
        return np.flatnonzero(self.adjacency[m] > 0)

    # --- connectivity -------------------------------------------------------------------------
    def reachability(self) -> np.ndarray:
        """(n, n) bool, ``R[i, j]``: information of node i reaches node j (i == j included)."""
        flow = np.ascontiguousarray(self.adjacency.T > 0, dtype=float)  # flow[n, m] = 1 when m hears n
        return np.isfinite(shortest_path(flow, directed=True, unweighted=True))

    def spanning_tree_roots(self) -> np.ndarray:
        """Nodes whose information reaches all nodes (roots of a directed spanning tree)."""
        return np.flatnonzero(self.reachability().all(axis=1))

    @property
    def has_spanning_tree(self) -> bool:
        """True when at least one node reaches all others."""
        return self.spanning_tree_roots().size > 0

    @property
    def is_connected(self) -> bool:
        """Undirected: connected. Directed: has a spanning tree (what consensus needs)."""
        return self.has_spanning_tree


def path_graph(n: int) -> Graph:
    """Undirected path 0–1–…–(n−1), unit weights; eigenvalues 2 − 2cos(πk/n)."""
    return Graph.from_edges(n, [(i, i + 1) for i in range(n - 1)])


def ring_graph(n: int) -> Graph:
    """Undirected ring (n ≥ 3), unit weights; eigenvalues 2 − 2cos(2πk/n)."""
    if n < 3:
        raise ValueError(f"ring: n must be ≥ 3, got {n}")
    return Graph.from_edges(n, [(i, (i + 1) % n) for i in range(n)])


def star_graph(n: int, center: int = 0) -> Graph:
    """Undirected star around ``center``; eigenvalues 0, 1 (×(n−2)), n."""
    return Graph.from_edges(n, [(center, i) for i in range(n) if i != center])


def complete_graph(n: int) -> Graph:
    """Undirected complete graph; eigenvalues 0, n (×(n−1))."""
    return Graph.from_adjacency(np.ones((n, n)) - np.eye(n), directed=False)


def chain_graph(order: Sequence[int]) -> Graph:
    """Undirected chain linking consecutive nodes of ``order`` (a permutation of 0..n−1)."""
    n = len(order)
    if sorted(order) != list(range(n)):
        raise ValueError(f"chain order must be a permutation of 0..{n - 1}, got {list(order)}")
    return Graph.from_edges(n, [(int(order[i]), int(order[i + 1])) for i in range(n - 1)])
