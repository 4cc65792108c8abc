"""Each constraint's data set (thesis §3.5.1): the samples of every state where it is present.

A demonstration's ``r``-th state spans the samples from its triple's sample up to the next
triple's. A constraint's data set concatenates those spans for every state where its label
is present, less ``trim`` samples at each end of each span (near a state change the
contact is only just made or broken). The measured wrench comes along: pressed into a
contact, the spindle pushes against the surface's gradient, which fixes the sign of the
fitted normal. Samples just before each gain of the constraint lie on its free side and
serve when too little force was measured.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .identification import Identification

#: Samples dropped at each end of a state's span.
DEFAULT_TRIM = 3
#: Free-side samples: from this many to ``FREE_SIDE_GAP`` samples before a gain.
FREE_SIDE_REACH = 15
FREE_SIDE_GAP = 3


@dataclass
class DataSet:
    """Samples of one constraint.

    Attributes
    ----------
    label : str
    X : ndarray, shape (N, 4)
        Measured configurations on the constraint's C-surface.
    W : ndarray, shape (N, 3)
        The measured wrench ``[Fy, Fz, T]`` at the same samples (what the spindle presses
        into the supports).
    free_side : ndarray, shape (M, 4)
        Measured configurations just before the constraint was gained.
    states : list of (str, int)
        ``(demonstration, state id)`` of every span that contributed, in order.
    """

    label: str
    X: np.ndarray
    W: np.ndarray
    free_side: np.ndarray
    states: list[tuple[str, int]]


def spans(recording) -> list[tuple[int, int]]:
    """``[start, end)`` sample span of each state of a recording, free state first."""
    starts = [0] + [int(s) for s in recording.triple_samples]
    ends = starts[1:] + [len(recording.t)]
    return list(zip(starts, ends))


def build(identification: Identification, recordings, trim: int = DEFAULT_TRIM) -> dict[str, DataSet]:
    """Data sets of every merged label, from ``recordings`` in the identification's order."""
    numbered = identification.numbered
    sets = identification.sets()
    canonical = identification.canonical
    chunks: dict[str, list[np.ndarray]] = {}
    wrenches: dict[str, list[np.ndarray]] = {}
    free: dict[str, list[np.ndarray]] = {}
    where: dict[str, list[tuple[str, int]]] = {}
    for p, rec in enumerate(recordings):
        name = numbered.demos[p].name
        pose = rec.pose
        for r, (start, end) in enumerate(spans(rec)):
            lo, hi = start + trim, end - trim
            for label in sets[p][r]:
                where.setdefault(label, []).append((name, numbered.states[p][r]))
                if hi > lo:
                    chunks.setdefault(label, []).append(pose[lo:hi])
                    wrenches.setdefault(label, []).append(rec.wrench[lo:hi])
            gained = numbered.gained.get((p, r))
            if gained is not None and r > 0:
                prev_start = spans(rec)[r - 1][0]
                a, b = max(prev_start, start - FREE_SIDE_REACH), start - FREE_SIDE_GAP
                if b > a:
                    free.setdefault(canonical[gained], []).append(pose[a:b])
    out = {}
    for label in identification.constraints():
        X = np.vstack(chunks[label]) if label in chunks else np.zeros((0, 4))
        W = np.vstack(wrenches[label]) if label in wrenches else np.zeros((0, 3))
        F = np.vstack(free[label]) if label in free else np.zeros((0, 4))
        out[label] = DataSet(label, X, W, F, where.get(label, []))
    return out
