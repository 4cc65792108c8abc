"""Whether a position command is obstacle-free by ground truth (scoring only).

A command passes when, on its points (already spaced at most a fraction of a millimetre
apart, and resampled denser here), no body penetrates another and the oracle's state is the
command's own state all the way, except that the first points may still be in the state it
was entered from and the last ones already in the state it leads to (the ends lie on those
states' boundaries).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class CheckResult:
    obstacle_free: bool
    penetration: float  # deepest overlap [m]
    wrong_state_fraction: float  # of the points before the end
    states_seen: tuple[int, ...]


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

    ``tail``: the fraction of the path at each end that may be in ``incoming`` (first) or
    ``outgoing`` (last) instead.
    """
    D = resample(np.asarray(X, dtype=float))
    depth = float(task.oracle.penetration_many(D).max()) if len(D) else 0.0
    ids = np.array([task.oracle.state_id(task.oracle.active_contacts(x)) for x in D])
    n_tail = max(1, int(np.ceil(tail * len(D))))
    head, body, end = ids[:n_tail], ids[n_tail:-n_tail], ids[-n_tail:]
    wrong = float(np.mean(body != state)) if len(body) else 0.0
    ok_end = bool(np.all((end == state) | (end == outgoing)) and np.all((head == state) | (head == incoming)))
    seen = tuple(dict.fromkeys(int(i) for i in ids))
    return CheckResult(depth == 0.0 and wrong == 0.0 and ok_end, depth, wrong, seen)
