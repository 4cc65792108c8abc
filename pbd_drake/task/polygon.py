"""Plain 2-D polygon geometry: orientation, simplicity, containment, distances, convex pieces.

Points are rows ``[u, v]`` of arrays of shape ``(k, 2)``; for the task these are the
horizontal-plane coordinates ``[y, z]`` in metres. A polygon is its vertex array in order,
closed implicitly (edge ``i`` runs from vertex ``i`` to vertex ``i + 1 mod k``).
Counter-clockwise means positive signed area with ``u`` as abscissa and ``v`` as ordinate.
"""

from __future__ import annotations

import numpy as np


def signed_area(poly: np.ndarray) -> float:
    """Shoelace signed area, ``> 0`` for a counter-clockwise polygon. Shape ``(k, 2)`` in, m² out."""
    u, v = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.dot(u, np.roll(v, -1)) - np.dot(np.roll(u, -1), v))


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def segments_cross(p1, p2, q1, q2, eps: float = 1e-12) -> bool:
    """Whether closed segments ``p1p2`` and ``q1q2`` share a point (touching counts)."""
    p1, p2, q1, q2 = (np.asarray(a, dtype=float) for a in (p1, p2, q1, q2))
    d1 = _cross(p2 - p1, q1 - p1)
    d2 = _cross(p2 - p1, q2 - p1)
    d3 = _cross(q2 - q1, p1 - q1)
    d4 = _cross(q2 - q1, p2 - q1)
    if ((d1 > eps and d2 < -eps) or (d1 < -eps and d2 > eps)) and (
        (d3 > eps and d4 < -eps) or (d3 < -eps and d4 > eps)
    ):
        return True

    def on_segment(a, b, c, d):  # c lies on segment ab, given cross d ~ 0
        return abs(d) <= eps and min(a[0], b[0]) - eps <= c[0] <= max(a[0], b[0]) + eps and (
            min(a[1], b[1]) - eps <= c[1] <= max(a[1], b[1]) + eps
        )

    return (
        on_segment(p1, p2, q1, d1)
        or on_segment(p1, p2, q2, d2)
        or on_segment(q1, q2, p1, d3)
        or on_segment(q1, q2, p2, d4)
    )


def simplicity_problem(poly: np.ndarray) -> str | None:
    """Why ``poly`` is not a simple polygon, or ``None`` if it is.

    Simple: at least three distinct vertices, non-zero area, and no two edges meet
    except consecutive edges at their shared vertex. The first offending pair, in the order
    ``(i, j)``, ``i < j``, is named.

    Only pairs whose bounding boxes overlap (with the tolerance) are tested exactly, found by
    a sweep along ``u``: about ``O(k log k)`` for a task's outlines, instead of the ``O(k²)``
    of testing every pair (``benchmarks/polygon_simplicity.py`` times both), with the same answer.
    """
    poly = np.asarray(poly, dtype=float)
    k = len(poly)
    if k < 3:
        return f"a polygon needs at least 3 vertices, got {k}"
    # vertices i < j coincide when np.allclose(poly[i], poly[j], atol=1e-12) (rtol 1e-5 of poly[j])
    reach = 1e-12 + 1e-5 * np.abs(poly).max(axis=0)
    for i, j in _overlapping_pairs(poly, poly, reach * (1 + 1e-9)):
        if np.allclose(poly[i], poly[j], atol=1e-12):
            return f"vertices {i} and {j} coincide"
    if abs(signed_area(poly)) < 1e-12:
        return "the polygon has zero area"
    nxt = np.roll(poly, -1, axis=0)
    lo, hi = np.minimum(poly, nxt), np.maximum(poly, nxt)
    margin = 1e-12 + 1e-9 * np.abs(poly).max(axis=0)  # beyond segments_cross's eps, and rounding
    for i, j in _overlapping_pairs(lo, hi, margin):
        if j == i + 1 or (i == 0 and j == k - 1):
            continue  # neighbouring edges share a vertex
        if segments_cross(poly[i], poly[(i + 1) % k], poly[j], poly[(j + 1) % k]):
            return f"edges {i} and {j} (0-based, from the listed vertex) intersect"
    return None


def _overlapping_pairs(lo: np.ndarray, hi: np.ndarray, margin: np.ndarray) -> list[tuple[int, int]]:
    """Every ``(i, j)``, ``i < j``, whose boxes ``[lo, hi]`` overlap once grown by ``margin``, sorted.

    A sweep along the first coordinate: the boxes sorted by ``lo[:, 0]``; each one is compared,
    vectorised, with the later ones that start before it ends.
    """
    order = np.argsort(lo[:, 0], kind="stable")
    lo_s, hi_s = lo[order], hi[order]
    ends = np.searchsorted(lo_s[:, 0], hi_s[:, 0] + 2 * margin[0], side="right")
    pairs = []
    for a in range(len(order)):
        b = np.arange(a + 1, max(ends[a], a + 1))
        if not len(b):
            continue
        b = b[(lo_s[b, 1] <= hi_s[a, 1] + 2 * margin[1]) & (lo_s[a, 1] <= hi_s[b, 1] + 2 * margin[1])
              & (lo_s[b, 0] <= hi_s[a, 0] + 2 * margin[0])]
        i, j = order[a], order[b]
        pairs.extend(zip(np.minimum(i, j).tolist(), np.maximum(i, j).tolist(), strict=True))
    pairs.sort()
    return pairs


def points_inside(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Boolean mask of points strictly inside ``poly`` (even–odd rule). ``(m, 2)`` → ``(m,)``."""
    pts = np.atleast_2d(points)
    inside = np.zeros(len(pts), dtype=bool)
    a = poly
    b = np.roll(poly, -1, axis=0)
    for (ua, va), (ub, vb) in zip(a, b, strict=True):
        crosses = (va > pts[:, 1]) != (vb > pts[:, 1])
        with np.errstate(divide="ignore", invalid="ignore"):
            u_at = ua + (pts[:, 1] - va) * (ub - ua) / (vb - va)
        inside ^= crosses & (pts[:, 0] < u_at)
    return inside


def distance_to_segments(points: np.ndarray, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """Euclidean distance from each point to each segment. ``(m, 2), (s, 2), (s, 2)`` → ``(m, s)``."""
    pts = np.atleast_2d(points)[:, None, :]
    d = ends - starts
    length2 = np.maximum(np.sum(d * d, axis=1), 1e-30)
    t = np.clip(np.sum((pts - starts) * d, axis=2) / length2, 0.0, 1.0)
    closest = starts + t[..., None] * d
    return np.linalg.norm(pts - closest, axis=2)


def distance_to_boundary(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Distance from each point to the polygon's boundary. ``(m, 2)`` → ``(m,)``."""
    return distance_to_segments(points, poly, np.roll(poly, -1, axis=0)).min(axis=1)


def outward_normals(poly: np.ndarray) -> np.ndarray:
    """Unit outward normal of each edge of a counter-clockwise polygon. ``(k, 2)`` → ``(k, 2)``."""
    d = np.roll(poly, -1, axis=0) - poly
    t = d / np.linalg.norm(d, axis=1, keepdims=True)
    return np.column_stack([t[:, 1], -t[:, 0]])


def convex_vertices(poly: np.ndarray) -> np.ndarray:
    """Mask of the convex vertices (interior angle below 180°) of a counter-clockwise polygon."""
    prev = poly - np.roll(poly, 1, axis=0)
    nxt = np.roll(poly, -1, axis=0) - poly
    return _cross(prev, nxt) > 0


def _is_convex(poly: np.ndarray) -> bool:
    return bool(np.all(convex_vertices(poly) | (np.abs(_cross(poly - np.roll(poly, 1, axis=0),
                                                              np.roll(poly, -1, axis=0) - poly)) < 1e-15)))


def convex_decomposition(poly: np.ndarray) -> list[np.ndarray]:
    """Split a simple counter-clockwise polygon into convex counter-clockwise pieces.

    Ear-clipping triangulation followed by Hertel–Mehlhorn merging (remove a diagonal
    whenever the union of its two pieces stays convex). At most four times the optimal
    number of pieces; exact for the rectangles-with-a-notch of the task.
    """
    k = len(poly)
    idx = list(range(k))
    triangles: list[list[int]] = []
    guard = 0
    while len(idx) > 3:
        guard += 1
        if guard > 10 * k * k:
            raise ValueError("ear clipping did not converge; is the polygon simple and CCW?")
        for pos in range(len(idx)):
            i0, i1, i2 = idx[pos - 1], idx[pos], idx[(pos + 1) % len(idx)]
            a, b, c = poly[i0], poly[i1], poly[i2]
            if _cross(b - a, c - b) <= 1e-15:
                continue  # reflex or flat: not an ear
            others = [j for j in idx if j not in (i0, i1, i2)]
            tri = np.array([a, b, c])
            if others and _points_in_triangle(poly[others], tri).any():
                continue
            triangles.append([i0, i1, i2])
            idx.pop(pos)
            break
    triangles.append(idx)

    pieces = [list(t) for t in triangles]
    merged = True
    while merged:
        merged = False
        for p in range(len(pieces)):
            for q in range(p + 1, len(pieces)):
                union = _merge_on_shared_edge(pieces[p], pieces[q])
                if union is not None and _is_convex(poly[union]):
                    pieces[p] = union
                    pieces.pop(q)
                    merged = True
                    break
            if merged:
                break
    return [poly[piece] for piece in pieces]


def _points_in_triangle(pts: np.ndarray, tri: np.ndarray) -> np.ndarray:
    a, b, c = tri
    d1 = _cross(b - a, pts - a)
    d2 = _cross(c - b, pts - b)
    d3 = _cross(a - c, pts - c)
    return (d1 >= -1e-15) & (d2 >= -1e-15) & (d3 >= -1e-15)


def _merge_on_shared_edge(p: list[int], q: list[int]) -> list[int] | None:
    """Union of two CCW index cycles that share exactly one edge, or None."""
    for i in range(len(p)):
        a, b = p[i], p[(i + 1) % len(p)]
        for j in range(len(q)):
            if q[j] == b and q[(j + 1) % len(q)] == a:
                # walk p from b around to a, then q from a around to b (exclusive ends)
                p_rot = p[i + 1:] + p[: i + 1]          # starts at b, ends at a
                q_rot = q[j + 1:] + q[: j + 1]          # starts at a, ends at b
                return p_rot + q_rot[1:-1]
    return None
