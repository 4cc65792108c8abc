"""Named features of the task: what a demonstrator knows of the layout, and spindle kinematics.

The simulated demonstrator aims at sub-goals relative to these features (a rebate's mouth, its
bottom, a support's lip or front corner), never at hard-coded coordinates, so a changed
geometry file still gives sensible demonstrations. Its knowledge is rough: every feature can
be perturbed by a few millimetres per demonstration (:meth:`TaskFeatures.perturbed`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..task.geometry import TaskGeometry


@dataclass(frozen=True)
class Rebate:
    """One support's rebate and the inner face it is cut into (task frame, metres).

    Attributes
    ----------
    inner_z : float
        ``z`` of the support's inner face (the face toward the other support).
    inward : float
        ``+1`` for the left support (the rebate goes to larger ``z``), ``-1`` for the right.
    front_y : float
        ``y`` of the support's front face (nearest the demonstrator).
    mouth : (float, float)
        ``y`` of the rebate's front and back edges on the inner face.
    bottom : ndarray, shape (2, 2)
        The rebate bottom's end points ``[y, z]`` (front first).
    back_y : float
        ``y`` of the support's back face.
    """

    inner_z: float
    inward: float
    front_y: float
    mouth: tuple[float, float]
    bottom: np.ndarray
    back_y: float

    @property
    def mouth_mid(self) -> float:
        return 0.5 * (self.mouth[0] + self.mouth[1])

    @property
    def width(self) -> float:
        return self.mouth[1] - self.mouth[0]

    def bottom_z(self, y: float) -> float:
        """``z`` of the rebate bottom at ``y`` (its line, extended)."""
        (y0, z0), (y1, z1) = self.bottom
        return float(z0 + (y - y0) * (z1 - z0) / (y1 - y0))

    def depth_at(self, y: float) -> float:
        """Depth of the rebate below the inner face at ``y`` [m], positive."""
        return abs(self.bottom_z(y) - self.inner_z)


def _rebate(poly: np.ndarray, inward: float) -> Rebate:
    inner_z = float(poly[:, 1].min() if inward > 0 else poly[:, 1].max())
    on_face = np.abs(poly[:, 1] - inner_z) < 1e-9
    k = len(poly)
    best = None
    for i in range(k):  # a run of off-face vertices between two on-face ones is a notch
        if not on_face[i] or on_face[(i + 1) % k]:
            continue
        j = (i + 1) % k
        run = []
        while not on_face[j]:
            run.append(j)
            j = (j + 1) % k
        depth = max(abs(poly[r, 1] - inner_z) for r in run)
        if depth < 0.5 * abs(np.ptp(poly[:, 1])) and (best is None or depth > best[0]):
            best = (depth, i, j, run)
    if best is None:
        raise ValueError("no rebate found in the support's inner face")
    _, i, j, run = best
    ys = sorted((float(poly[i, 0]), float(poly[j, 0])))
    pts = poly[run]
    # the bottom: the run's deepest pair of consecutive vertices
    order = np.argsort(-np.abs(pts[:, 1] - inner_z))[:2]
    bottom = pts[np.sort(order)]
    bottom = bottom[np.argsort(bottom[:, 0])]
    return Rebate(inner_z=inner_z, inward=inward, front_y=float(poly[:, 0].min()), mouth=(ys[0], ys[1]),
                  bottom=bottom, back_y=float(poly[:, 0].max()))


@dataclass(frozen=True)
class TaskFeatures:
    """The named features and spindle dimensions a demonstrator works with.

    Attributes
    ----------
    left, right : Rebate
    tip : float
        ``z_B`` of the head's tip at ``δ = 0`` [m].
    end : float
        ``z_B`` of the body's far (right) end [m].
    body_half_width, head_half_width : float [m]
    max_compression : float [m]
    spring_preload, spring_stiffness : float [N, N/m]
    """

    left: Rebate
    right: Rebate
    tip: float
    end: float
    body_half_width: float
    head_half_width: float
    max_compression: float
    spring_preload: float
    spring_stiffness: float

    @classmethod
    def from_geometry(cls, g: TaskGeometry) -> "TaskFeatures":
        head, body = g.polygons["head"].vertices, g.polygons["body"].vertices
        return cls(
            left=_rebate(g.polygons["left_support"].vertices, +1.0),
            right=_rebate(g.polygons["right_support"].vertices, -1.0),
            tip=float(head[:, 1].max()), end=float(body[:, 1].min()),
            body_half_width=float(0.5 * np.ptp(body[:, 0])), head_half_width=float(0.5 * np.ptp(head[:, 0])),
            max_compression=g.max_compression, spring_preload=g.spring.preload,
            spring_stiffness=g.spring.stiffness,
        )

    def perturbed(self, rng: np.random.Generator, sigma: float) -> "TaskFeatures":
        """The same features as a person remembers them: each support shifted by ``N(0, σ²)`` [m]."""
        def shift(r: Rebate) -> Rebate:
            dy, dz = rng.normal(0.0, sigma, 2)
            return replace(r, inner_z=r.inner_z + dz, front_y=r.front_y + dy,
                           mouth=(r.mouth[0] + dy, r.mouth[1] + dy), bottom=r.bottom + [dy, dz],
                           back_y=r.back_y + dy)
        return replace(self, left=shift(self.left), right=shift(self.right))

    # ----- spindle kinematics --------------------------------------------------------
    @property
    def length(self) -> float:
        """Uncompressed spindle length, head tip to body end [m]."""
        return self.tip - self.end

    def spring_force(self, delta: float) -> float:
        """Force [N] the head spring pushes with at compression ``δ`` (0 when uncompressed)."""
        return self.spring_preload + self.spring_stiffness * delta if delta > 1e-5 else 0.0

    @staticmethod
    def axis(theta: float) -> np.ndarray:
        """Unit spindle axis ``z_B`` in the task frame, shape ``(2,)``."""
        return np.array([-np.sin(theta), np.cos(theta)])

    def from_tip(self, tip_yz, theta: float, delta: float) -> np.ndarray:
        """Configuration ``[y, z, θ, δ]`` that puts the head tip's centre at ``tip_yz``."""
        p = np.asarray(tip_yz, dtype=float) - self.axis(theta) * (self.tip - delta)
        return np.array([p[0], p[1], theta, delta])

    def from_end(self, end_yz, theta: float, delta: float) -> np.ndarray:
        """Configuration ``[y, z, θ, δ]`` that puts the body end's centre at ``end_yz``."""
        p = np.asarray(end_yz, dtype=float) - self.axis(theta) * self.end
        return np.array([p[0], p[1], theta, delta])

    def from_tip_and_end(self, tip_yz, end_yz) -> np.ndarray:
        """Configuration with the tip and end centres at the given points (sets θ and δ)."""
        tip_yz, end_yz = np.asarray(tip_yz, float), np.asarray(end_yz, float)
        d = tip_yz - end_yz
        theta = float(np.arctan2(-d[0], d[1]))
        delta = self.length - float(np.linalg.norm(d))
        return self.from_tip(tip_yz, theta, delta)

    def tip_of(self, x) -> np.ndarray:
        """Head tip centre ``[y, z]`` at configuration ``x``."""
        return np.asarray(x[:2]) + self.axis(x[2]) * (self.tip - x[3])

    def end_of(self, x) -> np.ndarray:
        """Body end centre ``[y, z]`` at configuration ``x``."""
        return np.asarray(x[:2]) + self.axis(x[2]) * self.end
