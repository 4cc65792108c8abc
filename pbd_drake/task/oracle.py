"""The contact-state oracle: ground truth, and the thesis's perfect process monitor.

From a configuration ``x = [y, z, θ, δ]`` it finds the active vertex–edge contacts, flags
penetration, names the contact state by a stable integer id, and turns a sampled path into
the thesis's PM triples ``[state, gl, ct]`` (§3.3).

Contact rule (documented tolerance ``tol = oracle.contact_tolerance`` of the geometry file):
a vertex ``V`` touches edge ``E`` when its signed distance ``φ`` from ``E``'s line lies in
``[-tol, tol]`` and its foot on that line falls within the segment. At a convex corner of
the edge's body a vertex can touch only one of the two edges meeting there: the one it is
less deep behind (so sliding past a corner never reports a phantom contact).

State ids: ``1`` is the goal formation, ``2`` the free state (no contact), as in the thesis.
Every other contact set ``S`` gets ``3 + rank(S)``, where ``rank`` orders non-empty sets by
size, then colexicographically by the canonical contact order of
:func:`.contacts.candidate_contacts` (thesis types first). The id depends on the set
alone, never on history, and :meth:`ContactOracle.contacts_of_state` inverts it.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from math import comb

import numpy as np

from . import polygon as pg
from .contacts import ContactPair, candidate_contacts
from .geometry import MOVING_BODIES, SUPPORTS, TaskGeometry

GOAL_STATE = 1
FREE_STATE = 2


@dataclass(frozen=True)
class Triple:
    """One PM report: the new state, a gain (``+1``) or loss (``-1``), the constraint type.

    ``sample`` is the index of the first sample in the new state; ``contact`` names the
    vertex–edge pair gained or lost (ground truth: the thesis's PM reports only the type).
    """

    sample: int
    state: int
    gl: int
    ct: str
    contact: str


@dataclass(frozen=True)
class Reading:
    """What the oracle sees at one configuration.

    Attributes
    ----------
    contacts : frozenset of str
        Active contact labels.
    state : int
        The contact state's id.
    penetration : float, [m]
        Deepest overlap between a moving body and a support (0 when none).
    in_range : bool
        Whether ``δ`` lies in ``[0, δmax]`` (within the tolerance).
    """

    contacts: frozenset[str]
    state: int
    penetration: float
    in_range: bool

    @property
    def penetrating(self) -> bool:
        return self.penetration > 0.0


def corner_rule(rows, convex, k_edges: int) -> set[int]:
    """The convex-corner rule for one vertex's hits ``rows`` ``[(edge, s, pair)]`` on one polygon of
    ``k_edges`` edges (``convex``: which of its vertices are convex): of two hit edges meeting at a
    convex corner, the one the vertex lies further outside of (larger ``s``) is dropped. Returns
    the pairs kept."""
    keep = {k for _, _, k in rows}
    for ei, si, k in rows:
        for ej, sj, _ in rows:
            corner = (ei + 1) % k_edges if ej == (ei + 1) % k_edges else (ei if ej == (ei - 1) % k_edges else None)
            if corner is not None and convex[corner] and sj > si:
                keep.discard(k)
    return keep


class ContactOracle:
    """Ground-truth contact states of a task geometry.

    Parameters
    ----------
    geometry : TaskGeometry
    goal_contacts : iterable of str, optional
        The goal formation (defaults to the geometry file's ``goal.contacts``).
    """

    def __init__(self, geometry: TaskGeometry, goal_contacts=None):
        self.geometry = geometry
        self.tolerance = geometry.contact_tolerance
        self.pairs: tuple[ContactPair, ...] = candidate_contacts(geometry)
        self.index = {p.label: i for i, p in enumerate(self.pairs)}
        self.by_label = {p.label: p for p in self.pairs}
        self.goal = frozenset(goal_contacts if goal_contacts is not None else geometry.goal_contacts)
        unknown = sorted(self.goal - set(self.index))
        if unknown:
            raise ValueError(f"goal contacts {unknown} are not vertex-edge pairs of this task")
        self._prepare()

    # ----- precomputation -----------------------------------------------------------
    def _prepare(self):
        g = self.geometry
        # For each (vertex body, edge body): arrays of vertex indices and edge indices.
        self._groups = []
        groups: dict[tuple[str, str], list[tuple[int, int, int]]] = {}
        for k, p in enumerate(self.pairs):
            vb, vi = g.vertex_owner(p.vertex)
            eb, ei = g.edge_owner(p.edge)
            groups.setdefault((vb, eb), []).append((k, vi, ei))
        for (vb, eb), rows in groups.items():
            arr = np.array(rows)
            poly = g.polygons[eb].vertices
            convex = pg.convex_vertices(poly)
            self._groups.append((vb, eb, arr[:, 0], arr[:, 1], arr[:, 2], convex, len(poly)))
        # every group's rows at once, as rows of the bodies' placed vertices stacked in BODY_ORDER:
        # each pair's vertex, its edge's two ends, its group
        self._bodies = list(g.polygons)
        starts = dict(zip(self._bodies, np.cumsum([0] + [len(g.polygons[b].vertices) for b in self._bodies]),
                          strict=False))
        self._rows_v = np.concatenate([starts[vb] + vis for vb, _, _, vis, _, _, _ in self._groups])
        self._rows_p = np.concatenate([starts[eb] + eis for _, eb, _, _, eis, _, _ in self._groups])
        self._rows_q = np.concatenate([starts[eb] + (eis + 1) % n for _, eb, _, _, eis, _, n in self._groups])
        self._row_group = np.concatenate([np.full(len(ks), i) for i, (_, _, ks, *_) in enumerate(self._groups)])
        self._row_pair = np.concatenate([ks for _, _, ks, *_ in self._groups])
        self._row_vertex = np.concatenate([vis for _, _, _, vis, _, _, _ in self._groups])
        self._row_edge = np.concatenate([eis for _, _, _, _, eis, _, _ in self._groups])
        self._static = {b: g.placed(b, np.zeros(4)) for b in SUPPORTS}   # the supports do not move

    # ----- single configurations ----------------------------------------------------
    def active_contacts(self, x, tolerance: float | None = None) -> frozenset[str]:
        """Labels of the vertex–edge contacts active at ``x`` (shape ``(4,)``).

        ``tolerance`` [m] overrides the geometry file's contact tolerance. Every candidate pair
        is measured at once (the same arithmetic, row for row, as one group of pairs at a time).
        """
        g = self.geometry
        tol = self.tolerance if tolerance is None else tolerance
        placed = np.concatenate([self._static[b] if b in self._static else g.placed(b, x) for b in self._bodies])
        V, P, Q = placed[self._rows_v], placed[self._rows_p], placed[self._rows_q]
        D = Q - P
        L = np.linalg.norm(D, axis=1)
        T = D / L[:, None]
        N = np.column_stack([T[:, 1], -T[:, 0]])
        rel = V - P
        s = np.einsum("ij,ij->i", N, rel)
        u = np.einsum("ij,ij->i", T, rel)
        hit = np.flatnonzero((np.abs(s) <= tol) & (u >= 0.0) & (u <= L))
        active: list[int] = []
        # Convex-corner rule: a vertex touching both edges at a convex corner keeps one.
        chosen: dict[tuple[int, int], list] = {}
        for r in hit:
            chosen.setdefault((int(self._row_group[r]), int(self._row_vertex[r])), []).append(
                (int(self._row_edge[r]), float(s[r]), int(self._row_pair[r])))
        for (group, _), rows in chosen.items():
            active.extend(corner_rule(rows, self._groups[group][5], self._groups[group][6]))
        return frozenset(self.pairs[k].label for k in active)

    def penetration(self, x) -> float:
        """Deepest overlap [m] of a moving body into a support, beyond ``tol``; 0 if none.

        Depth is measured from the vertices of either polygon that lie inside the other;
        crossing outlines with no vertex inside either (not possible for the task's
        shapes, but checked) count as ``tol`` deep.
        """
        placed = self.geometry.placed_all(x)
        depth = 0.0
        for m in MOVING_BODIES:
            A = placed[m]
            for s in SUPPORTS:
                B = placed[s]
                any_inside = False
                for P, Q in ((A, B), (B, A)):
                    inside = pg.points_inside(P, Q)
                    if inside.any():
                        any_inside = True
                        depth = max(depth, float(pg.distance_to_boundary(P[inside], Q).max()))
                if not any_inside and _outlines_cross_properly(A, B):
                    depth = max(depth, 2 * self.tolerance)
        return depth if depth > self.tolerance else 0.0

    def penetration_many(self, X) -> np.ndarray:
        """:meth:`penetration` of many configurations at once, ``(N, 4)`` → ``(N,)`` [m].

        Vectorised over the configurations (the supports are fixed, so each moving body's
        vertices are tested against a support in the task frame and the support's vertices
        against the body in its own frame). Outlines crossing with no vertex inside either
        polygon are not detected here; the task's shapes cannot cross that way without a vertex
        inside (the tests compare this with :meth:`penetration`).
        """
        X = np.atleast_2d(np.asarray(X, dtype=float))
        g = self.geometry
        n = len(X)
        th, dl = X[:, 2], X[:, 3]
        c, s = np.cos(th), np.sin(th)
        depth = np.zeros(n)
        for m in MOVING_BODIES:
            local = g.polygons[m].vertices
            py, pz = X[:, 0].copy(), X[:, 1].copy()
            if m == "head":  # the head frame sits δ back along the spindle axis
                py += dl * s
                pz -= dl * c
            # (N, k, 2) world vertices of the moving body
            wy = c[:, None] * local[None, :, 0] - s[:, None] * local[None, :, 1] + py[:, None]
            wz = s[:, None] * local[None, :, 0] + c[:, None] * local[None, :, 1] + pz[:, None]
            A = np.stack([wy, wz], axis=2)
            for sup in SUPPORTS:
                B = g.polygons[sup].vertices
                depth = np.maximum(depth, _deepest_inside(A, B))
                ry = B[None, :, 0] - py[:, None]
                rz = B[None, :, 1] - pz[:, None]
                q = np.stack([c[:, None] * ry + s[:, None] * rz, -s[:, None] * ry + c[:, None] * rz], axis=2)
                depth = np.maximum(depth, _deepest_inside(q, local))
        return np.where(depth > self.tolerance, depth, 0.0)

    def read(self, x) -> Reading:
        """Everything the oracle knows about configuration ``x``."""
        contacts = self.active_contacts(x)
        delta = float(np.asarray(x)[3])
        in_range = -self.tolerance <= delta <= self.geometry.max_compression + self.tolerance
        return Reading(contacts, self.state_id(contacts), self.penetration(x), in_range)

    # ----- state ids ----------------------------------------------------------------
    def state_id(self, contacts) -> int:
        """Stable id of a contact set (see the module docstring)."""
        contacts = frozenset(contacts)
        if not contacts:
            return FREE_STATE
        if contacts == self.goal:
            return GOAL_STATE
        try:
            idx = sorted(self.index[c] for c in contacts)
        except KeyError as exc:
            raise ValueError(f"unknown contact {exc.args[0]!r}") from None
        n, k = len(self.pairs), len(idx)
        offset = sum(comb(n, j) for j in range(1, k))
        colex = sum(comb(c, i + 1) for i, c in enumerate(idx))
        return 3 + offset + colex

    def contacts_of_state(self, state: int) -> frozenset[str]:
        """Inverse of :meth:`state_id`."""
        if state == FREE_STATE:
            return frozenset()
        if state == GOAL_STATE:
            return self.goal
        if state < 3:
            raise ValueError(f"no contact state has id {state}")
        n = len(self.pairs)
        r = state - 3
        k = 1
        while r >= comb(n, k):
            r -= comb(n, k)
            k += 1
            if k > n:
                raise ValueError(f"no contact state has id {state}")
        idx = []
        for i in range(k, 0, -1):
            c = i - 1
            while comb(c + 1, i) <= r:
                c += 1
            idx.append(c)
            r -= comb(c, i)
        return frozenset(self.pairs[c].label for c in idx)

    def type_of(self, label: str) -> str:
        return self.by_label[label].type

    def dof(self, contacts) -> int:
        """``n − |Ω|`` (THESIS-NOTES: the DOF of a state, n = 4)."""
        return 4 - len(frozenset(contacts))

    # ----- paths --------------------------------------------------------------------
    def label_path(self, X, debounce: int = 1) -> tuple[list[frozenset[str]], list[Triple]]:
        """Contact sets along a sampled path and the PM triples of its state changes.

        Parameters
        ----------
        X : array, shape (N, 4), [m, m, rad, m]
            Configurations in time order.
        debounce : int
            A new contact set is reported only once it has held for this many consecutive
            samples (1: every change); it is then dated from its first sample.

        Returns
        -------
        sets : list of frozenset, length N
            The reported contacts at each sample.
        triples : list of Triple
            One per single-constraint change. When several contacts change between two
            reported sets, the losses come first, then the gains, each in canonical contact
            order, through the intermediate states.
        """
        X = np.atleast_2d(np.asarray(X, dtype=float))
        raw = [self.active_contacts(x) for x in X]
        sets = debounced(raw, debounce)
        return sets, self.triples_of(sets)

    def triples_of(self, sets) -> list[Triple]:
        """PM triples of the changes along a sequence of reported contact sets."""
        triples: list[Triple] = []
        for i in range(1, len(sets)):
            triples.extend(self.change(sets[i - 1], sets[i], i))
        return triples

    def change(self, prev, cur, sample: int) -> list[Triple]:
        """The single-constraint triples that take contact set ``prev`` to ``cur``."""
        prev, cur = frozenset(prev), frozenset(cur)
        out: list[Triple] = []
        state = set(prev)
        for label in sorted(prev - cur, key=self.index.__getitem__):
            state.discard(label)
            out.append(Triple(sample, self.state_id(state), -1, self.type_of(label), label))
        for label in sorted(cur - prev, key=self.index.__getitem__):
            state.add(label)
            out.append(Triple(sample, self.state_id(state), +1, self.type_of(label), label))
        return out

    def state_sequence(self, X) -> list[int]:
        """The visited state ids along ``X``, starting with the first sample's state."""
        sets, triples = self.label_path(X)
        return [self.state_id(sets[0])] + [t.state for t in triples]


class Debouncer:
    """Incremental debouncing of contact sets: a new set counts once it has held ``hold`` samples.

    :meth:`push` takes one sample's raw set and returns the reported set, plus the index of
    the sample the new set began at when the report has just changed (else ``None``).
    """

    def __init__(self, first: frozenset[str], hold: int):
        self.hold = max(1, int(hold))
        self.reported = frozenset(first)
        self._candidate: frozenset[str] | None = None
        self._start = 0
        self._run = 0
        self._index = 0

    def __deepcopy__(self, memo) -> Debouncer:
        """A shallow copy: every attribute is immutable (counts and frozen sets) and :meth:`push`
        rebinds them; the rig's live monitor is copied with its state at every update."""
        return copy.copy(self)

    def push(self, raw: frozenset[str]) -> tuple[frozenset[str], int | None]:
        self._index += 1
        raw = frozenset(raw)
        if raw == self.reported:
            self._candidate, self._run = None, 0
            return self.reported, None
        if raw == self._candidate:
            self._run += 1
        else:
            self._candidate, self._start, self._run = raw, self._index, 1
        if self._run >= self.hold:
            self.reported, self._candidate, self._run = self._candidate, None, 0
            return self.reported, self._start
        return self.reported, None


def debounced(raw, hold: int) -> list[frozenset[str]]:
    """Per-sample reported sets from raw ones (see :class:`Debouncer`), changes back-dated."""
    raw = list(raw)
    if not raw:
        return []
    d = Debouncer(raw[0], hold)
    out = [d.reported]
    for i in range(1, len(raw)):
        reported, start = d.push(raw[i])
        if start is not None:
            out[start:] = [reported] * (i - start)
        out.append(reported)
    return out


def _deepest_inside(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Per configuration, the deepest of its ``points`` ``(N, k, 2)`` inside ``poly`` [m] (0 if none)."""
    if len(points) == 0:
        return np.zeros(0)
    pts = points.reshape(-1, 2)
    inside = pg.points_inside(pts, poly)
    d = np.zeros(len(pts))
    if inside.any():
        d[inside] = pg.distance_to_boundary(pts[inside], poly)
    return d.reshape(len(points), -1).max(axis=1)


def _outlines_cross_properly(A: np.ndarray, B: np.ndarray) -> bool:
    """Whether two outlines cross transversally (not just touch)."""
    for i in range(len(A)):
        p1, p2 = A[i], A[(i + 1) % len(A)]
        for j in range(len(B)):
            q1, q2 = B[j], B[(j + 1) % len(B)]
            d1 = _cross(p2 - p1, q1 - p1)
            d2 = _cross(p2 - p1, q2 - p1)
            d3 = _cross(q2 - q1, p1 - q1)
            d4 = _cross(q2 - q1, p2 - q1)
            if d1 * d2 < 0 and d3 * d4 < 0:
                return True
    return False


def _cross(a, b) -> float:
    return float(a[0] * b[1] - a[1] * b[0])
