"""Each constraint's data set (thesis §3.5.1): the samples of every state where it is present.

A demonstration's ``r``-th state spans the samples from its triple's sample up to the next
triple's. A constraint's data set concatenates those spans for every state where its label
is present, less ``trim`` samples at each end of each span (near a state change the
contact is only just made or broken). Around every gain and decidable loss of the
constraint, the mean motion across the state change (from a window before it to a window
after) is kept: approaching a contact decreases ``φ``, leaving it increases ``φ``, which
fixes the sign of the fitted normal.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .identification import Identification

#: Samples dropped at each end of a state's span.
DEFAULT_TRIM = 3
#: Samples in each window before and after a state change, for its motion.
MOTION_WINDOW = 6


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
    motions : ndarray, shape (M, 3, 4)
        Per gain or loss: the configuration at the change, the mean motion across it
        (after minus before), and ``[+1 (gain) or −1 (loss), 0, 0, 0]``.
    states : list of (str, int)
        ``(demonstration, state id)`` of every span that contributed, in order.
    source : ndarray of int, shape (N, 2)
        ``(recording index, sample index)`` of each row of ``X``.
    contacts : list of tuple of str
        The labels of every state span that contributed rows (this constraint's among them).
    span : ndarray of int, shape (N,)
        Each row's span, an index into ``contacts``: the constraints in contact with it.
    """

    label: str
    X: np.ndarray
    W: np.ndarray
    motions: np.ndarray
    states: list[tuple[str, int]]
    source: np.ndarray
    contacts: list = field(default_factory=list)
    span: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))


def spans(recording) -> list[tuple[int, int]]:
    """``[start, end)`` sample span of each state of a recording, free state first."""
    starts = [0] + [int(s) for s in recording.triple_samples]
    ends = starts[1:] + [len(recording.t)]
    return list(zip(starts, ends, strict=True))


def build(identification: Identification, recordings, trim: int = DEFAULT_TRIM) -> dict[str, DataSet]:
    """Data sets of every merged label, from ``recordings`` in the identification's order."""
    numbered = identification.numbered
    sets = identification.sets()
    canonical = identification.canonical
    chunks: dict[str, list[np.ndarray]] = {}
    sources: dict[str, list[np.ndarray]] = {}
    wrenches: dict[str, list[np.ndarray]] = {}
    motions: dict[str, list[np.ndarray]] = {}
    contacts: dict[str, list[tuple[str, ...]]] = {}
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
                    sources.setdefault(label, []).append(np.column_stack([np.full(hi - lo, p), np.arange(lo, hi)]))
                    wrenches.setdefault(label, []).append(rec.wrench[lo:hi])
                    contacts.setdefault(label, []).append(tuple(sorted(sets[p][r])))
            for events, sign in ((numbered.gained, 1.0), (numbered.lost, -1.0)):
                label = events.get((p, r))
                if label is None or r == 0:
                    continue
                a, b = start - 2 * MOTION_WINDOW, start + MOTION_WINDOW
                if a < 0 or b > len(pose):
                    continue
                before = pose[a:start - MOTION_WINDOW].mean(axis=0)
                after = pose[start:b].mean(axis=0)
                motions.setdefault(canonical[label], []).append(
                    np.array([pose[start], after - before, [sign, 0.0, 0.0, 0.0]]))
    out = {}
    for label in identification.constraints():
        X = np.vstack(chunks[label]) if label in chunks else np.zeros((0, 4))
        W = np.vstack(wrenches[label]) if label in wrenches else np.zeros((0, 3))
        M = np.array(motions[label]) if label in motions else np.zeros((0, 3, 4))
        src = np.vstack(sources[label]) if label in sources else np.zeros((0, 2), dtype=int)
        spans_of = contacts.get(label, [])
        span = (np.concatenate([np.full(len(c), i) for i, c in enumerate(chunks[label])]).astype(int)
                if spans_of else np.zeros(0, dtype=int))
        out[label] = DataSet(label, X, W, M, where.get(label, []), src.astype(int), spans_of, span)
    return out
