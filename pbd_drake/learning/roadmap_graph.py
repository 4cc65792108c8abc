"""The graph ``K`` of a state's roadmap (thesis §4.3.6) as arrays of arcs.

A roadmap holds up to a few million arcs; built and searched as a networkx graph, adding
and listing them took a third of Chapter 4's time. :class:`ArcGraph` keeps them as NumPy
arrays in the order they were added, with networkx's meaning (an undirected simple graph:
an arc added again replaces the earlier one's weight), and hands scipy's compiled graph
routines (``scipy.sparse.csgraph``) their sparse matrix.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components, dijkstra


class ArcGraph:
    """An undirected weighted graph on nodes ``0 … nodes − 1``, arcs as arrays.

    Parameters
    ----------
    nodes : int
        Number of nodes.
    """

    def __init__(self, nodes: int):
        self._nodes = int(nodes)
        self._pieces: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self._arcs: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def add(self, a, b, weight) -> None:
        """Add the arcs ``a[i]``–``b[i]`` (node indices, shape ``(P,)``) of weights ``weight``
        ``(P,)`` (metric length [m]), after every arc added so far."""
        a, b = np.asarray(a, dtype=np.int64).ravel(), np.asarray(b, dtype=np.int64).ravel()
        w = np.broadcast_to(np.asarray(weight, dtype=float), a.shape)
        if len(a) != len(b):
            raise ValueError(f"{len(a)} arc starts against {len(b)} ends")
        if len(a) and (min(a.min(), b.min()) < 0 or max(a.max(), b.max()) >= self._nodes):
            raise ValueError(f"an arc's node is outside 0 … {self._nodes - 1}")
        if len(a):
            self._pieces.append((a, b, np.array(w)))
            self._arcs = None

    def arcs(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(u, v, weight)`` of every distinct arc, ``u < v``, each with the weight it was last
        added with, in the order each was first added (shape ``(arcs,)`` each)."""
        if self._arcs is None:
            if not self._pieces:
                empty = np.zeros(0, dtype=np.int64)
                self._arcs = (empty, empty.copy(), np.zeros(0))
            else:
                a = np.concatenate([p[0] for p in self._pieces])
                b = np.concatenate([p[1] for p in self._pieces])
                w = np.concatenate([p[2] for p in self._pieces])
                u, v = np.minimum(a, b), np.maximum(a, b)
                key = u * self._nodes + v
                _, first = np.unique(key, return_index=True)
                _, last_reversed = np.unique(key[::-1], return_index=True)
                last = len(key) - 1 - last_reversed        # the same sorted keys, last occurrence
                order = np.argsort(first, kind="stable")
                self._arcs = (u[first[order]], v[first[order]], w[last[order]])
                self._pieces = [self._arcs]
        return self._arcs

    def number_of_nodes(self) -> int:
        return self._nodes

    def number_of_edges(self) -> int:
        return len(self.arcs()[0])

    @property
    def edges(self) -> list[tuple[int, int]]:
        """The distinct arcs as ``(u, v)`` node pairs, ``u < v``."""
        u, v, _ = self.arcs()
        return list(zip(u.tolist(), v.tolist(), strict=True))

    def matrix(self, weight: np.ndarray | None = None) -> csr_matrix:
        """The symmetric-by-meaning sparse matrix (upper triangle) of the arcs' weights, or of
        ``weight`` ``(arcs,)`` in :meth:`arcs`' order. Zero weights stay arcs (coincident nodes)."""
        u, v, w = self.arcs()
        return csr_matrix((w if weight is None else weight, (u, v)), shape=(self._nodes, self._nodes))

    def shortest_from(self, sources, weight: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Dijkstra from each of ``sources``: distances ``(len(sources), nodes)`` (``inf`` where
        unreachable) and predecessors (−9999 for none)."""
        return dijkstra(self.matrix(weight), directed=False, indices=list(sources), return_predecessors=True)

    def components(self) -> list[np.ndarray]:
        """The connected components, each an array of its nodes in increasing order; ordered by
        their smallest node."""
        if self._nodes == 0:
            return []
        _, label = connected_components(self.matrix(), directed=False)
        order = np.argsort(label, kind="stable")
        bounds = np.flatnonzero(np.diff(label[order])) + 1
        groups = np.split(order, bounds)
        return sorted(groups, key=lambda g: int(g[0]))
