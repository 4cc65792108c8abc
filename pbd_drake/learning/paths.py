"""The demonstrations as paths through states (plain data for Chapter 4).

A demonstration is a sequence of states, each with the pose and wrench samples measured while
the process was in it. Chapter 4 works on these segments: a state's *interior segments* are
its own spans, its *boundary segments* the spans of states whose constraint sets contain its
own (§4.3.3, §4.3.5).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import datasets


@dataclass(frozen=True)
class Span:
    """One visit of a demonstration to a state.

    Attributes
    ----------
    demo : str
        Demonstration name.
    index : int
        Position of the visit in the demonstration's state sequence (0: the start, free).
    state : int
        State id.
    previous, next : int or None
        The states before and after (``None`` at the demonstration's ends).
    X : ndarray, shape (N, 4)
        Measured configurations ``[y, z, θ, δ]`` [m, m, rad, m].
    W : ndarray, shape (N, 3)
        Measured wrench ``[Fy, Fz, T]`` [N, N, N m] at the same samples.
    t : ndarray, shape (N,)
        Sample times [s].
    instant : bool
        The visit lasted no sample: two contact changes fell on one sample (e.g. a face
        landing flat, both its vertices at once). ``X``, ``W`` and ``t`` then hold the one
        sample where it happened (the first of the state after it), so that Chapter 4 can
        command the pass through it; its length is 0.
    """

    demo: str
    index: int
    state: int
    previous: int | None
    next: int | None
    X: np.ndarray
    W: np.ndarray
    t: np.ndarray
    instant: bool = False


def demonstration_spans(recordings, state_ids) -> list[list[Span]]:
    """Every recording's visits, ``[demo][visit]``.

    ``state_ids[p][r]`` is the id of the ``r``-th state of recording ``p`` (from the
    identification's numbering, so that it matches the learned model's states).
    """
    out = []
    for rec, ids in zip(recordings, state_ids, strict=True):
        visits = []
        bounds = datasets.spans(rec)
        for r, (start, end) in enumerate(bounds):
            instant = end == start and start < len(rec.t)
            if instant:
                end = start + 1
            visits.append(Span(
                demo=rec.metadata.name, index=r, state=int(ids[r]),
                previous=int(ids[r - 1]) if r > 0 else None,
                next=int(ids[r + 1]) if r + 1 < len(bounds) else None,
                X=rec.pose[start:end], W=rec.wrench[start:end], t=rec.t[start:end], instant=instant))
        out.append(visits)
    return out
