"""How far a configuration lies from where each learned constraint was felt: the distance to the
nearest of that constraint's support points, for the process monitor's extent feature
(:func:`.process_monitor.features`)."""

from __future__ import annotations

import numpy as np

#: Up to this many samples, :func:`nearest_support` measures by brute force over every support
#: point at once instead of one KD-tree query per constraint: online, a sample at a time, a
#: query's call costs more than the few thousand distances, which come out the same to the bit.
FEW_SAMPLES = 8

#: Per KD-tree table and list of labels: their support points stacked (:func:`_stacked`).
_STACKED: dict[tuple, tuple] = {}


def _stacked(trees: dict, labels: tuple) -> tuple:
    """``(points (P, 4), starts (L,), owner (P,))``: the support points of ``labels`` (in that
    order) stacked, where each label's begin, and whose each point is; once per table and labels."""
    key = (id(trees), labels)
    entry = _STACKED.get(key)
    if entry is None or entry[0] is not trees:
        sizes = [len(trees[lab].data) for lab in labels]
        entry = (trees, np.vstack([trees[lab].data for lab in labels]), np.cumsum([0] + sizes)[:-1],
                 np.repeat(np.arange(len(labels)), sizes))
        if len(_STACKED) > 4096:
            _STACKED.clear()
        _STACKED[key] = entry
    return entry[1:]


def nearest_support(trees: dict, labels, Xw: np.ndarray, offsets: np.ndarray | None = None) -> np.ndarray:
    """Distances ``(N, len(labels))`` [m, metric] from each row of ``Xw`` ``(N, 4)`` (metric-scaled
    configurations) to the nearest point of ``trees[label]`` (a KD-tree of that constraint's
    support points), a column per label. ``offsets`` ``(len(labels), 4)``: each label's support
    moved by that much (the configuration taken that much back); ``None``: none moved."""
    labels = tuple(labels)
    if not labels:
        return np.zeros((len(Xw), 0))
    if len(Xw) > FEW_SAMPLES:
        return np.column_stack([trees[lab].query(Xw if offsets is None else Xw - offsets[i])[0]
                                for i, lab in enumerate(labels)])
    points, starts, owner = _stacked(trees, labels)
    at = np.broadcast_to(Xw[:, None, :], (len(Xw), len(points), 4))
    if offsets is not None:
        at = at - offsets[owner]
    # the square root of the least square distance: the least distance to the bit (a root is monotone)
    return np.sqrt(np.minimum.reduceat(((points - at) ** 2).sum(axis=2), starts, axis=1))   # (N, labels)
