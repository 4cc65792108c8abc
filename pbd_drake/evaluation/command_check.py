"""Whether a position command is obstacle-free by ground truth (scoring only).

A command passes when, on its points (already spaced at most a fraction of a millimetre
apart, and resampled denser here), no body penetrates another and the oracle's state stays
the command's own state until the state it leads to is reached: the first points may still
be in the state it was entered from (the start lies on that boundary), and once the next
state is reached the event has happened, so the rest of the path (never executed: the
controller switches commands on the event) is not scored.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class CheckResult:
    obstacle_free: bool
    penetration: float  # deepest overlap [m]
    wrong_state_fraction: float  # of the points scored
    states_seen: tuple[int, ...]  # up to the event
    #: states other than the intended one on the scored points: (state, fraction of them)
    other_states: tuple[tuple[int, float], ...] = ()


def resample(X: np.ndarray, factor: int = 4) -> np.ndarray:
    """``factor`` points per segment of the polyline ``X`` ``(N, 4)``."""
    if len(X) < 2:
        return X
    s = np.linspace(0, 1, factor, endpoint=False)[:, None]
    inner = (X[:-1, None, :] * (1 - s[None]) + X[1:, None, :] * s[None]).reshape(-1, 4)
    return np.vstack([inner, X[-1:]])


def check_command(task, X: np.ndarray, state: int, incoming: int | None, outgoing: int | None,
                  tail: float = 0.05) -> CheckResult:
    """Score a command path ``X`` ``(N, 4)`` in ``state`` from ``incoming`` toward ``outgoing``.

    ``tail``: the fraction of the path at its start that may be in ``incoming`` instead (and,
    if ``outgoing`` is never reached, at its end, which lies on that boundary).
    """
    D = resample(np.asarray(X, dtype=float))
    ids = np.array([task.oracle.state_id(task.oracle.active_contacts(x)) for x in D])
    n_tail = max(1, int(np.ceil(tail * len(D))))
    reached = np.flatnonzero(ids[1:] == outgoing) + 1 if outgoing is not None else np.array([], dtype=int)
    stop = int(reached[0]) if len(reached) else len(D)   # the event: scoring ends here
    head = ids[:min(n_tail, stop)]
    body = ids[min(n_tail, stop):stop]
    if not len(reached):                                 # never reached: the end may lie on its boundary
        body = body[:-n_tail] if len(body) > n_tail else body[:0]
    depth = float(task.oracle.penetration_many(D[:stop + 1]).max()) if len(D) else 0.0
    wrong = float(np.mean(body != state)) if len(body) else 0.0
    if len(D) == 1:  # the pass through a state visited for no sample (Span.instant): on its next boundary
        ok_head = bool(ids[0] in (state, outgoing))
    else:
        ok_head = bool(np.all((head == state) | (head == incoming)) and ids[0] != outgoing)
    seen = tuple(dict.fromkeys(int(i) for i in ids[:stop + 1]))
    scored = np.concatenate([head[(head != state) & (head != incoming)], body[body != state]])
    n_scored = max(len(head) + len(body), 1)
    others = tuple((int(s), float(np.sum(scored == s) / n_scored)) for s in dict.fromkeys(scored.tolist()))
    return CheckResult(bool(depth == 0.0 and wrong == 0.0 and ok_head), depth, wrong, seen, others)
