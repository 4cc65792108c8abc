"""The C-space metric (used by Chapters 4–5 for path lengths).

The distance between configurations ``x = [y, z, θ, δ]`` weights the orientation by a
characteristic length ``ρ`` (``metric.characteristic_length`` in the geometry file, by
default half the uncompressed spindle length, 0.09 m): a rotation by ``Δθ`` counts as far
as moving the spindle's ends by ``ρ Δθ``, so all four coordinates are in metres::

    d(x1, x2) = sqrt(Δy² + Δz² + (ρ Δθ)² + Δδ²)

The thesis (eq. 4.9) sums plain Euclidean steps of mixed units; weighting θ keeps path
lengths independent of the choice of angle unit.
"""

from __future__ import annotations

import numpy as np


def weights(characteristic_length: float) -> np.ndarray:
    """Per-coordinate scale ``[1, 1, ρ, 1]``, shape ``(4,)``."""
    return np.array([1.0, 1.0, characteristic_length, 1.0])


def distance(x1, x2, characteristic_length: float) -> np.ndarray:
    """C-space distance [m] between ``x1`` and ``x2`` (shapes ``(..., 4)``, broadcast)."""
    d = (np.asarray(x2, dtype=float) - np.asarray(x1, dtype=float)) * weights(characteristic_length)
    return np.linalg.norm(d, axis=-1)


def path_length(X, characteristic_length: float | None) -> float:
    """Length [m] of the polyline through configurations ``X``, shape ``(N, 4)``; with
    ``characteristic_length`` ``None``, ``X`` is already in the metric's coordinates
    ``(y, z, ρθ, δ)`` (as :meth:`pbd_drake.learning.state_surface.StateSurface.metric` gives them)."""
    X = np.atleast_2d(np.asarray(X, dtype=float))
    if len(X) < 2:
        return 0.0
    steps = X[1:] - X[:-1]
    if characteristic_length is not None:
        steps = steps * weights(characteristic_length)
    return float(np.linalg.norm(steps, axis=-1).sum())
