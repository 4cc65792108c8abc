"""Plain polygon helpers."""

import numpy as np
import pytest

from pbd_drake.task import polygon as pg


def test_convex_decomposition_covers_each_task_polygon(task):
    rng = np.random.default_rng(4)
    for name, lp in task.geometry.polygons.items():
        poly = lp.vertices
        pieces = pg.convex_decomposition(poly)
        assert all(pg.signed_area(p) > 0 for p in pieces)
        assert sum(pg.signed_area(p) for p in pieces) == pytest.approx(pg.signed_area(poly), rel=1e-12)
        for p in pieces:
            assert np.all(pg.convex_vertices(p)), f"{name}: a piece is not convex"
        lo, hi = poly.min(axis=0), poly.max(axis=0)
        pts = rng.uniform(lo, hi, size=(400, 2))
        inside = pg.points_inside(pts, poly)
        in_piece = np.any([pg.points_inside(pts, p) for p in pieces], axis=0)
        on_seams = np.min([pg.distance_to_boundary(pts, p) for p in pieces], axis=0) < 1e-9
        assert np.all((inside == in_piece) | on_seams), name
    assert len(pg.convex_decomposition(task.geometry.polygons["left_support"].vertices)) <= 4


def test_simplicity():
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    assert pg.simplicity_problem(square) is None
    bowtie = np.array([[0, 0], [2, 1], [2, 0], [0, 2]], float)
    assert "intersect" in pg.simplicity_problem(bowtie)
    assert "at least 3" in pg.simplicity_problem(square[:2])
    assert "coincide" in pg.simplicity_problem(np.array([[0, 0], [1, 0], [1, 0], [0, 1]], float))
    assert pg.signed_area(square) == 1.0 and pg.signed_area(square[::-1]) == -1.0
