"""The C-surface ``c_γ`` of one state of a learned C-space model (thesis §4.3): projection onto
it, its tangent space, and the metric ``(y, z, ρθ, δ)`` in which Chapter 4 measures distances."""

from __future__ import annotations

import numpy as np

from ..task.contact_type import ContactType
from ..task.metric import weights
from .cspace import CSpaceModel


class StateSurface:
    """``c_γ`` of one state of a learned model: projection, tangents, the metric."""

    def __init__(self, model: CSpaceModel, state: int):
        self.model = model
        self.state = state
        self.labels = list(model.states[state])
        self.rho = model.characteristic_length
        self.scale = weights(self.rho)
        # without a head contact nothing compresses the spring: δ stays at rest
        self.pin_delta = not any(ContactType.of_label(lab).head for lab in self.labels)

    @property
    def dimension(self) -> int:
        """Dimension of ``c_γ``: 4 (3 with ``δ`` at rest) less one per constraint."""
        return (3 if self.pin_delta else 4) - len(self.labels)

    def metric(self, X) -> np.ndarray:
        """Coordinates ``(y, z, ρθ, δ)`` in which distances are Euclidean."""
        return np.atleast_2d(X) * self.scale

    def from_metric(self, M) -> np.ndarray:
        return np.atleast_2d(M) / self.scale

    def project(self, X) -> np.ndarray:
        X = np.atleast_2d(np.asarray(X, dtype=float))
        out = self.model.project_many(self.state, X) if self.labels else X.copy()
        if self.pin_delta:
            out[:, 3] = 0.0
        return out

    def tangent_basis(self, x) -> np.ndarray:
        """Orthonormal basis (metric coordinates) of the tangent space at ``x``, ``(4, d)``."""
        return self.tangent_bases(np.atleast_2d(x))[0]

    def tangent_bases(self, X) -> list[np.ndarray]:
        """:meth:`tangent_basis` at every row of ``X`` ``(N, 4)``: a list of ``N`` arrays
        ``(4, d)``, from one batched SVD of the constraints' Jacobians (``d`` is the same for
        every point unless the constraints are dependent at some)."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        free = np.ones(4, dtype=bool)
        if self.pin_delta:
            free[3] = False
        J = self.model.gradients(self.state, X) / self.scale if self.labels else np.zeros((len(X), 0, 4))
        J = np.concatenate([J, np.broadcast_to(np.eye(4)[~free], (len(X), int((~free).sum()), 4))], axis=1)
        if J.shape[1] == 0:
            return [np.eye(4)] * len(X)
        _, s, vt = np.linalg.svd(J)                       # (N, k), (N, 4, 4)
        rank = np.sum(s > 1e-12 * np.maximum(s.max(axis=1, keepdims=True), 1e-300), axis=1)
        return [vt[i, r:].T for i, r in enumerate(rank)]

