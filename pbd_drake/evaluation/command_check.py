"""Whether a position command is obstacle-free by ground truth (scoring only).

A command is *obstacle-free* when, on its points (already spaced at most a fraction of a
millimetre apart, and resampled denser here), it makes no contact but its state's own until
the state it leads to is reached, and penetrates nothing: no point is inside a support both as it is and pressed
onto its state's true C-surface. The first points may still be in the state it was entered from (the start lies on
that boundary); once the next state is reached the event has happened, so the rest of the
path (never executed: the controller switches commands on the event) is not scored. A command
whose start is already in the next state is a pass through its state (the two contact changes
closer than the oracle's tolerance): the event fires on entry, and only the start is scored.

Why pressed, and why a missing contact of its own state is no obstacle: the hybrid
controller commands position only along the learned C-surface and force across it, so a
point a few tenths of a millimetre off the true surface (a learned surface's error, within
its RMSE) is pressed onto it, neither driven into the support nor lifted off the contact.
A vertex within :data:`CORNER_RADIUS` of a convex corner touches both edges there, and the
oracle names one of them on a hair; either names the contact.

The points as they are, positions alone and every state exact, are scored too
(:attr:`CheckResult.strict_free`), and how far they lie off the true surface
(:attr:`CheckResult.off_surface`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..task import metric
from ..task import polygon as pg
from ..task.contacts import phi, phi_gradient, true_parameters


@dataclass(frozen=True)
class CheckResult:
    """A command's score (module docstring); the last two fields are of the points as they are."""

    obstacle_free: bool
    penetration: float  # deepest overlap [m]
    wrong_state_fraction: float  # of the points scored
    states_seen: tuple[int, ...]  # up to the event
    #: states other than the intended one on the scored points: (state, fraction of them)
    other_states: tuple[tuple[int, float], ...] = ()
    #: the same verdict of the points as they are (positions alone, nothing pressed onto a surface)
    strict_free: bool | None = None
    #: farthest a point lies off its state's true C-surface [m] (largest ``|φ|`` of its contacts)
    off_surface: float = 0.0


def resample(X: np.ndarray, factor: int = 4) -> np.ndarray:
    """``factor`` points per segment of the polyline ``X`` ``(N, 4)``."""
    if len(X) < 2:
        return X
    s = np.linspace(0, 1, factor, endpoint=False)[:, None]
    inner = (X[:-1, None, :] * (1 - s[None]) + X[1:, None, :] * s[None]).reshape(-1, 4)
    return np.vstack([inner, X[-1:]])


def true_surface_phi(task, labels, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``φ`` ``(N, k)`` [m] and ``∇φ`` ``(N, k, 4)`` of the true C-surfaces of contacts ``labels``."""
    params = [true_parameters(task.geometry, task.oracle.by_label[lab]) for lab in labels]
    if not params:
        return np.zeros((len(X), 0)), np.zeros((len(X), 0, 4))
    return (np.column_stack([phi(p, X) for p in params]),
            np.stack([phi_gradient(p, X) for p in params], axis=1))


def onto_true_surface(task, labels, X: np.ndarray, iterations: int = 8) -> np.ndarray:
    """``X`` ``(N, 4)`` moved the least (in ``(y, z, ρθ, δ)``, ρ the geometry's characteristic
    length) onto the true C-surface of contacts ``labels`` (a state's): where force control
    presses it. Gauss–Newton on the constraints; no contacts leave ``X`` as it is."""
    labels = sorted(labels)
    Y = np.array(X, dtype=float)
    if not labels:
        return Y
    w2 = metric.weights(task.geometry.characteristic_length) ** -2  # inverse metric
    for _ in range(iterations):
        F, J = true_surface_phi(task, labels, Y)
        JW = J * w2[None, None, :]
        A = np.einsum("nki,nli->nkl", JW, J) + 1e-15 * np.eye(len(labels))
        Y = Y - np.einsum("nki,nk->ni", JW, np.linalg.solve(A, F[..., None])[..., 0])
        if np.abs(F).max() < 1e-9:
            break
    return Y


def check_command(task, X: np.ndarray, state: int, incoming: int | None, outgoing: int | None,
                  tail: float = 0.05) -> CheckResult:
    """Score a command path ``X`` ``(N, 4)`` in ``state`` from ``incoming`` toward ``outgoing``
    (module docstring).

    ``tail``: the fraction of the path at its start that may be in ``incoming`` instead (and,
    if ``outgoing`` is never reached, at its end, which lies on that boundary).
    """
    D = resample(np.asarray(X, dtype=float))
    labels = sorted(_contacts(task, state) or ())
    off = float(np.abs(true_surface_phi(task, labels, D)[0]).max()) if labels and len(D) else 0.0
    strict = _score(task, D, D, state, incoming, outgoing, tail, relaxed=False)
    pressed = onto_true_surface(task, labels, D) if labels else D
    ok = _score(task, D, pressed, state, incoming, outgoing, tail, relaxed=True)
    return dataclasses.replace(ok, strict_free=strict.obstacle_free, off_surface=off)


#: A vertex this close [m] to a convex corner of an edge polygon touches both of its edges: which of
#: the two the oracle names (its convex-corner rule) turns on a hair, so either names the contact.
CORNER_RADIUS = 0.001


def _contacts(task, state: int | None) -> frozenset[str] | None:
    """The true contacts of ``state``; ``None`` for no state or one this geometry cannot have."""
    if state is None:
        return None
    try:
        return task.oracle.contacts_of_state(state)
    except ValueError:
        return None


def _corner_twin(task, label: str, other: str, x) -> bool:
    """Whether contacts ``label`` and ``other`` are one vertex at one convex corner of two
    adjacent edges, the vertex within :data:`CORNER_RADIUS` of it, at configuration ``x``."""
    a, b = task.oracle.by_label[label], task.oracle.by_label[other]
    if a.vertex != b.vertex or a.edge_body != b.edge_body:
        return False
    g = task.geometry
    (_, ei), (_, fi) = g.edge_owner(a.edge), g.edge_owner(b.edge)
    poly = g.polygons[a.edge_body].vertices
    n = len(poly)
    if (ei - fi) % n not in (1, n - 1):
        return False
    corner = ei if (fi + 1) % n == ei else fi   # edge k runs from vertex k to vertex k + 1
    if not pg.convex_vertices(poly)[corner]:
        return False
    _, vi = g.vertex_owner(a.vertex)
    return bool(np.linalg.norm(g.placed(a.vertex_body, x)[vi] - g.placed(a.edge_body, x)[corner]) <= CORNER_RADIUS)


def _state_of(task, x, targets: list[tuple[int, frozenset[str]]], relaxed: bool) -> int:
    """The oracle's state at ``x``; ``relaxed``: read as the first of ``targets`` whose contacts
    it makes no other than (contacts of the target missing allowed, a vertex named on the other
    edge of the corner it sits at allowed, :func:`_corner_twin`)."""
    C = task.oracle.active_contacts(x)
    if relaxed:
        for t, S in targets:
            if all(a in S or any(_corner_twin(task, a, b, x) for b in S) for a in C):
                return t
    return task.oracle.state_id(C)


def _score(task, D: np.ndarray, pressed: np.ndarray, state: int, incoming: int | None, outgoing: int | None,
           tail: float, relaxed: bool) -> CheckResult:
    """The verdict on the points ``D``'s contacts and penetration; ``pressed``, the same points on
    the true surface (or ``D`` itself): a point penetrates if it does both as it is and pressed
    (pressing removes a depth across its own contact and may add one of another, which the
    contact would stop); ``relaxed`` as :func:`_state_of`."""
    targets = [(t, S) for t in (state, incoming, outgoing) if (S := _contacts(task, t)) is not None]
    ids = np.array([_state_of(task, x, targets, relaxed) for x in D])
    n_tail = max(1, int(np.ceil(tail * len(D))))
    reached = np.flatnonzero(ids == outgoing) if outgoing is not None else np.array([], dtype=int)
    stop = int(reached[0]) if len(reached) else len(D)   # the event: scoring ends here
    head = ids[:min(n_tail, stop)]
    body = ids[min(n_tail, stop):stop]
    if not len(reached):                                 # never reached: the end may lie on its boundary
        body = body[:-n_tail] if len(body) > n_tail else body[:0]
    depth = task.oracle.penetration_many(D[:stop + 1]) if len(D) else np.zeros(1)
    if pressed is not D:  # deep only if the point is so both as it is and pressed onto its surface
        depth = np.minimum(depth, task.oracle.penetration_many(pressed[:stop + 1]))
    depth = float(depth.max())
    wrong = float(np.mean(body != state)) if len(body) else 0.0
    # a start already in the state it leads to is a pass through the state (Span.instant, or two
    # contact changes closer than the oracle's tolerance): the event fires on entry
    ok_head = bool(np.all((head == state) | (head == incoming)))
    seen = tuple(dict.fromkeys(int(i) for i in ids[:stop + 1]))
    scored = np.concatenate([head[(head != state) & (head != incoming)], body[body != state]])
    n_scored = max(len(head) + len(body), 1)
    others = tuple((int(s), float(np.sum(scored == s) / n_scored)) for s in dict.fromkeys(scored.tolist()))
    return CheckResult(bool(depth == 0.0 and wrong == 0.0 and ok_head), depth, wrong, seen, others)
