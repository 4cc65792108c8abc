"""The shortest-path reference of benchmarks/planner_vs_ompl.py (no OMPL needed): on a plane with
a square obstacle its length is the true shortest path's, and its shortcuts never cross the obstacle."""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))   # not a package

import planner_vs_ompl as bench  # noqa: E402


class Plane:
    """The (y, z) plane of the configuration space (θ = δ = 0), metric coordinates as they are."""

    def metric(self, X):
        return np.atleast_2d(X)

    def from_metric(self, M):
        return np.atleast_2d(M)

    def project(self, X):
        P = np.array(np.atleast_2d(X), dtype=float)
        P[:, 2:] = 0.0
        return P


def outside_square(M):
    """Valid: outside the square 0.4 ≤ y ≤ 0.6, −0.2 ≤ z ≤ 0.2."""
    M = np.atleast_2d(M)
    return ~((np.abs(M[:, 0] - 0.5) <= 0.1) & (np.abs(M[:, 1]) <= 0.2))


def test_the_reference_goes_round_an_obstacle_by_the_shortest_way():
    plane, lo, hi = Plane(), np.array([-0.1, -0.5, -0.01, -0.01]), np.array([1.1, 0.5, 0.01, 0.01])
    graph = bench.reference_graph(plane, outside_square, lo, hi, np.zeros((1, 4)), 0.05, 4000, 0.005,
                                  np.random.default_rng(0))
    assert len(graph.M) > 3000 and outside_square(graph.M).all()
    start, goal = np.zeros(4), np.array([1.0, 0.0, 0.0, 0.0])
    length = bench.reference_length(graph, plane, outside_square, start, goal, 0.005)
    shortest = 2 * np.hypot(0.4, 0.2) + 0.2                 # to a corner, along the side, to the goal
    assert shortest <= length + 1e-9 and length <= 1.01 * shortest
    # with nothing in the way: the straight line
    free = bench.reference_graph(plane, lambda M: np.ones(len(np.atleast_2d(M)), dtype=bool), lo, hi,
                                 np.zeros((1, 4)), 0.05, 2000, 0.005, np.random.default_rng(1))
    straight = bench.reference_length(free, plane, lambda M: np.ones(len(np.atleast_2d(M)), dtype=bool),
                                      start, goal, 0.005)
    assert abs(straight - 1.0) < 1e-9


def test_shortcuts_keep_to_the_valid_set():
    plane = Plane()
    detour = np.array([[0, 0, 0, 0], [0.3, 0.3, 0, 0], [0.7, 0.3, 0, 0], [1, 0, 0, 0]], dtype=float)
    taut = bench._shortcut(plane, outside_square, detour, 0.005)
    assert len(taut) == 4                                   # no straight line past the square
    assert bench._segments_valid(plane, outside_square, taut[:-1], taut[1:], 0.005).all()
    line = np.linspace([0, 0.5, 0, 0], [1, 0.5, 0, 0], 11)   # beside the square: one straight arc
    assert len(bench._shortcut(plane, outside_square, line, 0.005)) == 2
