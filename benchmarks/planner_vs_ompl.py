"""Benchmark: our C-surface roadmap planner (thesis §4.3) against OMPL's constrained planners.

For each position command on the presets' paths (and the avoided route's) of a skill learned from
the bundled demonstrations, three planners get the same problem:

- the surface: the state's learned C-surface ``c_γ`` (the learned ``φ_k(x) = 0``, and ``δ = 0``
  where no head contact compresses the spring), in the metric coordinates ``(y, z, ρθ, δ)`` of
  :mod:`pbd_drake.task.metric`, so that every planner's path length is the C-space metric;
- the ends: our command's start and end (demonstrated configurations where the process entered
  the state and where it left it);
- validity (:class:`Validity`): the learned bounded region (§4.3.4's sign patterns of the known
  boundaries, :class:`pbd_drake.learning.bounded_region.BoundedRegion`), within the planner's
  ``corridor`` of some demonstrated configuration (the likely-free area the roadmap's region
  points are kept in), the ``eps`` clearance waived for the boundaries of the two states the
  command joins (it starts on one and ends on the other, as our search's clearance test waives
  them); and within ``eps`` of the state's own demonstrated points everything is valid (free by
  the process monitor's word: our planner's line checks do not test there either).

The planners: ours (the roadmap ``K`` of the state, built as ``learn`` builds it, then its
least-cost search; its time is the roadmap's and the search's), and OMPL's RRT* and PRM* on a
``ProjectedStateSpace`` (Newton projection onto the surface, geodesic steps of ``--delta``), each
given the same wall time as ours for that command (times ``--time-factor``). Each path is scored
against the shortest valid path on the surface between the ends (:func:`reference_length`: a
dense k-nearest graph of ``--reference-points`` valid surface points per state, every arc checked
every ``--delta``, Dijkstra, and the path made taut by shortcuts; an approximation from above, a
few per cent long in the 3-D states), and by ground truth (:func:`pbd_drake.evaluation.command_check.
check_command`, the check ``learn --json`` reports as ``obstacle_free``).

Prints one row per command (length relative to the reference, planning time, obstacle-free by
truth) and the totals. ``--json FILE`` also writes the rows (``format = "pbd_drake.planner_vs_ompl"``).
Needs OMPL's Python bindings: ``pip install -e '.[bench]'`` (``ompl`` from PyPI).

    python benchmarks/planner_vs_ompl.py [--seed 0] [--time-factor 1] [--reference-points 20000]
                                         [--delta 0.0005] [--json FILE]

About two minutes on a 2-core machine (the learning, a few seconds per command).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import asdict, dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import cKDTree

FORMAT = "pbd_drake.planner_vs_ompl"
SCHEMA_VERSION = 1
PLANNERS = ("RRTstar", "PRMstar")


class Validity:
    """The validity every planner gets for one command (module docstring), in metric coordinates.

    ``surface``: the state's :class:`StateSurface`; ``region``: its :class:`BoundedRegion`;
    ``seen`` ``(n, 4)``: every demonstrated configuration (plain coordinates); ``corridor`` [m]
    (metric; 0: no corridor); ``trusted`` ``(m, 4)``: the state's own demonstrated points on
    the surface (its interior segments; plain), valid within the largest ``eps`` of them;
    ``joined``: the labels of the two states the command joins.
    """

    def __init__(self, surface, region, seen, corridor: float, trusted: np.ndarray, joined=()):
        self.surface, self.region, self.corridor = surface, region, corridor
        self.tree = cKDTree(surface.metric(seen)) if corridor > 0 else None
        self.trusted = cKDTree(surface.metric(trusted)) if len(trusted) else None
        self.radius = float(region.eps.max()) if len(region.labels) else 0.0
        self.joined = np.array([lab in set(joined) for lab in region.labels], dtype=bool)
        self.calls = 0

    def __call__(self, M: np.ndarray) -> np.ndarray:
        """Whether each configuration ``M`` ``(N, 4)`` (metric, on the surface) is valid, ``(N,)``."""
        M = np.atleast_2d(M)
        self.calls += len(M)
        waive = np.broadcast_to(self.joined, (len(M), len(self.joined)))
        ok = self.region.contains(self.surface.from_metric(M), waive)
        if self.tree is not None and ok.any():
            i = np.flatnonzero(ok)
            ok[i] = self.tree.query(M[i], distance_upper_bound=self.corridor)[0] <= self.corridor
        if self.trusted is not None and self.radius > 0 and not ok.all():
            i = np.flatnonzero(~ok)
            ok[i] = self.trusted.query(M[i], distance_upper_bound=self.radius)[0] < self.radius
        return ok


def _segments_valid(surface, valid: Validity, A: np.ndarray, B: np.ndarray, delta: float) -> np.ndarray:
    """Whether each straight arc ``A[i]``–``B[i]`` (metric) stays valid, its points every ``delta``
    projected onto the surface, ``(N,)``."""
    n = np.maximum(np.ceil(np.linalg.norm(B - A, axis=1) / delta).astype(int) - 1, 0)
    if not n.any():
        return np.ones(len(A), dtype=bool)
    from pbd_drake.learning.bounded_region import line_samples

    line, s = line_samples(n)
    P = A[line] * (1 - s)[:, None] + B[line] * s[:, None]
    P = surface.metric(surface.project(surface.from_metric(P)))
    out = np.ones(len(A), dtype=bool)
    out[np.unique(line[~valid(P)])] = False
    return out


@dataclass
class ReferenceGraph:
    """A dense graph of valid points on one state's surface (metric coordinates)."""

    M: np.ndarray  # (n, 4) nodes
    arcs: tuple[np.ndarray, np.ndarray, np.ndarray]  # (u, v, length) of the valid arcs


def reference_graph(surface, valid: Validity, lo: np.ndarray, hi: np.ndarray, near: np.ndarray, radius: float,
                    points: int, delta: float, rng: np.random.Generator, neighbours: int = 12) -> ReferenceGraph:
    """``points`` samples projected onto the surface, the valid ones inside the box ``lo``–``hi``
    (metric) kept, each joined to its ``neighbours`` nearest by arcs that stay valid (checked every
    ``delta``). Half the samples are uniform in the box, half uniform in balls of ``radius``
    (metric) around the configurations ``near`` ``(n, 4)`` (metric): the valid set is a thin
    neighbourhood of the demonstrations, which uniform samples of a 3-D surface rarely hit."""
    half = points // 2
    ball = rng.normal(size=(points - half, 4))
    ball *= (radius * rng.random(len(ball)) ** 0.25 / np.linalg.norm(ball, axis=1))[:, None]
    S = np.vstack([rng.uniform(lo, hi, size=(half, 4)), near[rng.integers(len(near), size=len(ball))] + ball])
    pts = surface.metric(surface.project(surface.from_metric(S)))
    pts = pts[np.all((lo <= pts) & (pts <= hi), axis=1)]
    pts = pts[valid(pts)]
    return ReferenceGraph(pts, _knn_arcs(surface, valid, pts, pts, neighbours, delta, offset=0))


def _knn_arcs(surface, valid, M, Q, neighbours, delta, offset):
    """Valid arcs from each of ``Q`` to its nearest ``neighbours`` among ``M`` (indices of ``Q``
    shifted by ``offset``)."""
    if len(M) == 0 or len(Q) == 0:
        return np.zeros(0, int), np.zeros(0, int), np.zeros(0)
    k = min(neighbours + 1, len(M))
    d, j = cKDTree(M).query(Q, k=k)
    d, j = np.atleast_2d(d), np.atleast_2d(j)
    u = np.repeat(np.arange(len(Q)), k) + offset
    v, w = j.ravel(), d.ravel()
    keep = w > 0
    u, v, w = u[keep], v[keep], w[keep]
    ok = _segments_valid(surface, valid, Q[u - offset], M[v], delta)
    return u[ok], v[ok], w[ok]


def reference_length(graph: ReferenceGraph, surface, valid: Validity, start_m, goal_m, delta: float) -> float:
    """The shortest path's length [m] (metric) from ``start_m`` to ``goal_m`` over ``graph`` with
    the two ends joined to it, made taut (:func:`_shortcut`); ``inf``: not connected."""
    n = len(graph.M)
    ends = np.vstack([start_m, goal_m])
    u0, v0, w0 = graph.arcs
    u1, v1, w1 = _knn_arcs(surface, valid, graph.M, ends, 24, delta, offset=n)
    nodes = np.vstack([graph.M, ends])
    G = coo_matrix((np.r_[w0, w1], (np.r_[u0, u1], np.r_[v0, v1])), shape=(n + 2, n + 2)).tocsr()
    distance, predecessor = dijkstra(G, directed=False, indices=n, return_predecessors=True)
    if not np.isfinite(distance[n + 1]):
        return float("inf")
    path = [n + 1]
    while path[-1] != n:
        path.append(int(predecessor[path[-1]]))
    P = _shortcut(surface, valid, nodes[path[::-1]], delta)
    return float(np.linalg.norm(np.diff(P, axis=0), axis=1).sum())


def _shortcut(surface, valid: Validity, P: np.ndarray, delta: float) -> np.ndarray:
    """The polyline ``P`` ``(n, 4)`` (metric) made taut: from each kept point, straight on to the
    farthest later point the straight arc to which stays valid (a graph path zigzags between its
    samples; this takes out most of that excess, so the reference is near the surface's shortest)."""
    kept, i = [0], 0
    while i < len(P) - 1:
        later = np.arange(i + 1, len(P))
        ok = _segments_valid(surface, valid, np.repeat(P[i:i + 1], len(later), axis=0), P[later], delta)
        i = int(later[np.flatnonzero(ok).max()]) if ok.any() else i + 1
        kept.append(i)
    return P[kept]


def ompl_path(name: str, surface, valid: Validity, lo, hi, start_m, goal_m, seconds: float,
              delta: float) -> tuple[np.ndarray | None, float]:
    """OMPL's planner ``name`` on the surface (metric coordinates) for ``seconds``: its path
    ``(N, 4)`` (plain coordinates, interpolated every ``delta``; ``None``: no exact solution)
    and the wall time it took [s]."""
    from ompl import base as ob
    from ompl import geometric as og
    labels, scale, pin = surface.labels, surface.scale, surface.pin_delta
    model, state = surface.model, surface.state

    class Surface(ob.Constraint):
        def __init__(self):
            super().__init__(4, len(labels) + int(pin))

        def function(self, m, out):
            x = np.asarray(m, dtype=float)[None] / scale
            values = list(model.phi(state, x)[0]) + ([x[0, 3]] if pin else [])
            for i, f in enumerate(values):
                out[i] = f

        def jacobian(self, m, out):
            x = np.asarray(m, dtype=float)[None] / scale
            rows = list(model.gradients(state, x)[0] / scale) + ([np.eye(4)[3]] if pin else [])
            for i, g in enumerate(rows):
                out[i, :] = g

    ambient = ob.RealVectorStateSpace(4)
    bounds = ob.RealVectorBounds(4)
    for i in range(4):
        bounds.setLow(i, float(lo[i]))
        bounds.setHigh(i, float(hi[i]))
    ambient.setBounds(bounds)
    constraint = Surface()
    constraint.setTolerance(1e-7)
    space = ob.ProjectedStateSpace(ambient, constraint)
    info = ob.ConstrainedSpaceInformation(space)
    space.setDelta(delta)       # before setup: OMPL's default step (0.05) exceeds these millimetre boxes
    space.setup()
    setup = og.SimpleSetup(info)
    setup.setStateValidityChecker(lambda s: bool(valid(np.array([s[i] for i in range(4)]))[0]))
    ends = [space.allocState(), space.allocState()]
    ends[0].copy([float(v) for v in start_m])
    ends[1].copy([float(v) for v in goal_m])
    setup.setStartAndGoalStates(ends[0], ends[1])
    setup.setPlanner(getattr(og, name)(info))
    setup.setup()
    t0 = time.perf_counter()
    status = setup.solve(seconds)
    wall = time.perf_counter() - t0
    if str(status) != "Exact solution":
        return None, wall
    path = setup.getSolutionPath()
    path.interpolate()
    M = np.array([[path.getState(k)[i] for i in range(4)] for k in range(path.getStateCount())])
    return surface.from_metric(M), wall


@dataclass
class Row:
    """One command's scores: path lengths [mm] (metric; ``None``: no path), planning times [s],
    obstacle-free by ground truth (``None``: no path)."""

    state: int
    incoming: int | None
    outgoing: int
    dimension: int
    reference_mm: float  # the shortest valid path (inf: the reference graph does not connect the ends)
    ours_mm: float
    ours_s: float
    ours_free: bool
    ours_valid: float  # share of our path's points valid by the same checker
    rrt_mm: float | None
    rrt_s: float
    rrt_free: bool | None
    prm_mm: float | None
    prm_s: float
    prm_free: bool | None

    def relative(self, planner: str) -> float | None:
        """``planner``'s (``ours``, ``rrt``, ``prm``) length over the shortest (``None``: no path or
        no reference)."""
        v = getattr(self, f"{planner}_mm")
        return None if v is None or not np.isfinite(self.reference_mm) else v / self.reference_mm


def _box(surface, points: np.ndarray, margin: float) -> tuple[np.ndarray, np.ndarray]:
    """Metric box around ``points`` (plain) grown by ``margin`` [m]; δ's side held to the
    spring's range where it is pinned."""
    M = surface.metric(points)
    lo, hi = M.min(axis=0) - margin, M.max(axis=0) + margin
    if surface.pin_delta:         # the constraint holds δ at 0; the box only needs to hold it
        lo[3], hi[3] = -margin, margin
    return lo, hi


def _length_mm(X, surface) -> float | None:
    from pbd_drake.task.metric import path_length

    return None if X is None else path_length(surface.metric(X), None) * 1e3


def benchmark(args) -> list[Row]:
    """Every command's :class:`Row`."""
    from pbd_drake.demonstration.recording import load_recordings
    from pbd_drake.evaluation.command_check import check_command
    from pbd_drake.learning.automaton import path_commands
    from pbd_drake.learning.pipeline import learn_skill
    from pbd_drake.learning.position_commands import CommandError, build_roadmap, plan_position_command
    from pbd_drake.learning.position_commands import spans_by_state as by_state
    from pbd_drake.task import load_task

    from ompl import util as ou

    ou.setLogLevel(ou.LOG_ERROR)
    ou.RNG.setSeed(args.seed + 1)     # once, before any sampling (OMPL takes no seed 0)
    task = load_task()
    print("learning from the bundled demonstrations ...", flush=True)
    learning = learn_skill(load_recordings(), characteristic_length=task.geometry.characteristic_length,
                           seed=args.seed, cross_validate=False, parallel=False)
    skill, spans = learning.skill, by_state(learning.spans)
    params = skill.commands.position_parameters
    seen = np.vstack([sp.X for group in spans.values() for sp in group if len(sp.X)])
    keys = sorted({k for name in skill.routes for k in path_commands(skill.path(name).states)
                   if k in skill.commands.commands and k[0] not in skill.commands.point_states},
                  key=lambda k: (k[0], -1 if k[1] is None else k[1], k[2]))
    rows, graphs = [], {}
    for state, incoming, outgoing in keys:
        t0 = time.perf_counter()
        roadmap = build_roadmap(skill.cspace, state, spans, params, np.random.default_rng([args.seed, state]))
        try:
            ours = plan_position_command(roadmap, incoming, outgoing, params)
        except CommandError as exc:
            print(f"  state {state} {incoming} -> {outgoing}: ours failed ({exc})", flush=True)
            continue
        ours_s = time.perf_counter() - t0
        surface, X = roadmap.surface, ours.X
        lo, hi = _box(surface, roadmap.points, args.margin)
        joined = [lab for s in (incoming, outgoing) if s in skill.cspace.states for lab in skill.cspace.states[s]]
        valid = Validity(surface, roadmap.region, seen, params.corridor, roadmap.points[roadmap.segment_of >= 0],
                         joined)
        start_m, goal_m = surface.metric(X[[0, -1]])
        pair = (state, tuple(sorted(joined)))
        if pair not in graphs:    # one graph per state and waived boundaries
            near = surface.metric(seen)
            graphs[pair] = reference_graph(surface, valid, lo, hi, near[np.all((lo <= near) & (near <= hi), axis=1)],
                                           max(params.corridor, args.delta), args.reference_points, args.delta,
                                           np.random.default_rng([args.seed, state, 1]))
        ref = reference_length(graphs[pair], surface, valid, start_m, goal_m, args.delta)
        found = {}
        for name in PLANNERS:
            path, wall = ompl_path(name, surface, valid, lo, hi, start_m, goal_m, ours_s * args.time_factor,
                                   args.delta)
            free = None if path is None else check_command(task, path, state, incoming, outgoing).obstacle_free
            found[name] = (_length_mm(path, surface), wall, free)
        row = Row(state, incoming, outgoing, surface.dimension, ref * 1e3, _length_mm(X, surface), ours_s,
                  check_command(task, X, state, incoming, outgoing).obstacle_free,
                  float(valid(surface.metric(X)).mean()), *found["RRTstar"], *found["PRMstar"])
        rows.append(row)
        print(_format(row), flush=True)
    return rows


def _ratio(v) -> str:
    return "  none" if v is None else f"{v:6.3f}"


def _free(v) -> str:
    return "-" if v is None else ("yes" if v else "NO")


HEADER = ("state  from -> to     dim  shortest[mm] | ours: length  time[s] free valid | RRT*: length  time free "
          "| PRM*: length  time free")


def _format(r: Row) -> str:
    return (f"{r.state:5d} {str(r.incoming):>5} -> {r.outgoing:<6d} {r.dimension:3d} {r.reference_mm:12.1f} | "
            f"{_ratio(r.relative('ours'))} {r.ours_s:8.2f} {_free(r.ours_free):>4} {r.ours_valid:5.0%} | "
            f"{_ratio(r.relative('rrt'))} {r.rrt_s:5.2f} {_free(r.rrt_free):>4} | {_ratio(r.relative('prm'))} "
            f"{r.prm_s:5.2f} "
            f"{_free(r.prm_free):>4}")


def summary(rows: list[Row]) -> list[str]:
    """The totals: paths found, total length over the total shortest (on the commands that every
    planner solved and the reference connects), within 10 % of the shortest, obstacle-free by
    ground truth, and planning time."""
    common = [r for r in rows if None not in (r.relative("ours"), r.relative("rrt"), r.relative("prm"))]
    ref = sum(r.reference_mm for r in common)
    out = [f"{len(rows)} commands; the reference connects {sum(np.isfinite(r.reference_mm) for r in rows)}; "
           f"{len(common)} solved by all three"]
    for name, key in (("ours", "ours"), ("RRT*", "rrt"), ("PRM*", "prm")):
        solved = [r for r in rows if getattr(r, f"{key}_mm") is not None]
        total = sum(getattr(r, f"{key}_mm") for r in common) / ref if ref else float("nan")
        within = sum((r.relative(key) or np.inf) <= 1.10 for r in rows)
        free = sum(bool(getattr(r, f"{key}_free")) for r in rows)
        out.append(f"{name:5s}: solved {len(solved)}/{len(rows)}; total length {total:.3f} x the shortest on the "
                   f"{len(common)} common; within 10 % of the shortest on {within}; obstacle-free by truth "
                   f"{free}/{len(rows)}; {sum(getattr(r, f'{key}_s') for r in rows):.1f} s planning in all")
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seed", type=int, default=0, help="learning's and the planners' seed (default 0)")
    parser.add_argument("--time-factor", type=float, default=1.0,
                        help="OMPL's time per command, as a multiple of ours (default 1: the same)")
    parser.add_argument("--reference-points", type=int, default=20000,
                        help="surface samples per state of the reference graph (default 20000)")
    parser.add_argument("--delta", type=float, default=0.0005,
                        help="geodesic step and arc-check spacing [m, metric] (default 0.0005, the command step)")
    parser.add_argument("--margin", type=float, default=0.005,
                        help="the planning box: the roadmap's points' box grown by this [m] (default 0.005)")
    parser.add_argument("--json", metavar="FILE", help="also write the rows as JSON")
    args = parser.parse_args()
    try:
        import ompl  # noqa: F401
    except ImportError:
        print("error: this benchmark needs OMPL's Python bindings: pip install -e '.[bench]'", file=sys.stderr)
        return 2
    rows = benchmark(args)
    print(HEADER)
    for r in rows:
        print(_format(r))
    lines = summary(rows)
    print("\n".join(lines), flush=True)
    if args.json:
        from pbd_drake.jsonfile import write_text

        write_text(args.json, json.dumps({"format": FORMAT, "schema_version": SCHEMA_VERSION, "args": vars(args),
                                          "rows": [asdict(r) for r in rows], "summary": lines}, indent=1) + "\n")
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)     # OMPL's bindings (nanobind) report their module-level objects as leaks at a normal exit


if __name__ == "__main__":
    main()
