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


def nearest_support(trees: dict, labels, Xw: np.ndarray, offsets: dict | None = None) -> dict:
    """Label → distance ``(N,)`` [m, metric] from each row of ``Xw`` ``(N, 4)`` (metric-scaled
    configurations) to the nearest point of ``trees[label]`` (a KD-tree of that constraint's
    support points), for each of ``labels``. ``offsets``: label → ``(4,)``, the support moved by
    that much (the configuration taken that much back)."""
    offsets = offsets or {}
    if len(Xw) > FEW_SAMPLES:
        return {lab: trees[lab].query(Xw - offsets[lab] if lab in offsets else Xw)[0] for lab in labels}
    labels = tuple(labels)
    if not labels:
        return {}
    points, starts, owner = _stacked(trees, labels)
    at = np.broadcast_to(Xw[:, None, :], (len(Xw), len(points), 4))
    if offsets:
        at = at - np.array([offsets.get(lab, np.zeros(4)) for lab in labels])[owner]
    nearest = np.minimum.reduceat(np.sqrt(((points - at) ** 2).sum(axis=2)), starts, axis=1)   # (N, labels)
    return {lab: nearest[:, i] for i, lab in enumerate(labels)}
