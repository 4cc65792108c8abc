"""Position commands (thesis §4.3) on toy C-surfaces whose geometry is known."""

import itertools

import numpy as np
import pytest

from pbd_drake.learning import bounded_region as br
from pbd_drake.learning import position_commands as pc
from pbd_drake.learning.lift_off import lift_direction
from pbd_drake.learning.cspace import CSpaceModel, LearnedConstraint
from pbd_drake.learning.paths import Span
from pbd_drake.learning.roadmap import _near_pairs as near_pairs
from pbd_drake.learning.segments import Segment, trimmed_across
from pbd_drake.learning.state_surface import StateSurface
from pbd_drake.task.contacts import CSurfaceParams
from pbd_drake.task.metric import weights

RHO = 0.09
Z0, Y_LO, Y_HI = 0.0, 0.0, 0.04  # the plane z = Z0 between the walls y = Y_LO and y = Y_HI
NOISE = 2e-4


def _constraint(label, e, f, b, c=0.0, d=0.0):
    # body vertex (c, d) on an edge with normal (e, f), offset b: φ = e·y + f·z + … − b
    return LearnedConstraint(label, CSurfaceParams("bve", b, c, d, e, f), rmse=NOISE, samples=100, conditioning=1.0)


@pytest.fixture
def toy():
    """States: free (2); on the plane (10); on the plane against the low wall (11) or the high
    wall (12). The body origin is the contact vertex, so φ does not depend on θ."""
    cons = {
        "bve-1": _constraint("bve-1", 0.0, 1.0, Z0),        # z = Z0
        "bve-2": _constraint("bve-2", 1.0, 0.0, Y_LO),      # y = Y_LO
        "bve-3": _constraint("bve-3", -1.0, 0.0, -Y_HI),    # y = Y_HI
    }
    model = CSpaceModel(cons, {2: [], 10: ["bve-1"], 11: ["bve-1", "bve-2"], 12: ["bve-1", "bve-3"]},
                        free_state=2, goal_state=12, characteristic_length=RHO)
    rng = np.random.default_rng(5)

    def span(name, index, state, prev, nxt, X):
        X = np.asarray(X, dtype=float)
        X = X + rng.normal(0, NOISE, X.shape) * [1, 1, 0.01, 0]
        return Span(name, index, state, prev, nxt, X, np.zeros((len(X), 3)), np.arange(len(X)) / 120.0)

    def line(a, b, n):
        s = np.linspace(0, 1, n)[:, None]
        return np.asarray(a) * (1 - s) + np.asarray(b) * s

    demos = []
    for k, (th0, th1) in enumerate(((0.0, 0.1), (0.05, -0.05))):
        name = f"T{k}"
        # slide along the low wall, then cross the plane with a detour, then along the high wall
        wall_lo = line([Y_LO, Z0, th0 - 0.1, 0], [Y_LO, Z0, th0, 0], 60)
        a, b = [Y_LO, Z0, th0, 0], [Y_HI, Z0, th1, 0]
        detour = [0.5 * (Y_LO + Y_HI), Z0, 0.5 * (th0 + th1) + 0.25, 0]
        cross = np.vstack([line(a, detour, 80), line(detour, b, 80)[1:]])
        wall_hi = line([Y_HI, Z0, th1, 0], [Y_HI, Z0, th1 + 0.1, 0], 60)
        demos.append([span(name, 0, 11, None, 10, wall_lo), span(name, 1, 10, 11, 12, cross),
                      span(name, 2, 12, 10, None, wall_hi)])
    return model, demos


def _plan(model, demos, state, incoming, outgoing, **kw):
    params = pc.PositionParameters(**kw)
    roadmap = pc.build_roadmap(model, state, pc.spans_by_state(demos), params, np.random.default_rng(0))
    return roadmap, pc.plan_position_command(roadmap, incoming, outgoing, params)


def test_planar_surface_path_is_on_it_inside_and_near_the_straight_line(toy):
    model, demos = toy
    roadmap, cmd = _plan(model, demos, 10, 11, 12)
    assert cmd.demonstrated
    X = cmd.X
    np.testing.assert_allclose(X[:, 1], Z0, atol=1e-12)          # exactly on the plane
    assert np.all(X[:, 3] == 0.0)                                 # no head contact: δ at rest
    inner = X[1:-1]
    assert np.all(inner[:, 0] > Y_LO) and np.all(inner[:, 0] < Y_HI)  # inside the walls
    np.testing.assert_allclose([X[0, 0], X[-1, 0]], [Y_LO, Y_HI], atol=1e-12)  # ends on them
    straight = np.linalg.norm((X[-1] - X[0]) * weights(RHO))
    assert cmd.length <= 1.15 * straight
    assert cmd.length < 0.8 * cmd.demonstrated_length             # the detour is gone
    assert len(roadmap.regions) >= 2 and len(roadmap.region.patterns) == 1


def test_same_seed_same_command(toy):
    model, demos = toy
    _, a = _plan(model, demos, 10, 11, 12)
    _, b = _plan(model, demos, 10, 11, 12)
    np.testing.assert_array_equal(a.X, b.X)


def test_one_dimensional_surface(toy):
    model, demos = toy
    # the low wall's state is a line on the plane (θ free): its command runs along it
    _, cmd = _plan(model, demos, 11, None, 10)
    np.testing.assert_allclose(cmd.X[:, :2], np.tile([Y_LO, Z0], (len(cmd.X), 1)), atol=1e-12)
    th = cmd.X[:, 2]
    assert np.ptp(th) > 0.05 and cmd.length <= 1.2 * abs(th[-1] - th[0]) * RHO + 1e-4


def test_free_state(toy):
    model, demos = toy
    # a free-space visit between two plane visits, with an excursion
    rng = np.random.default_rng(9)
    s = np.linspace(0, 1, 120)[:, None]
    up = np.array([0.01, Z0, 0.0, 0]) * (1 - s) + np.array([0.03, Z0, 0.0, 0]) * s
    up[:, 1] = Z0 + 0.01 * np.sin(np.pi * s[:, 0])  # lifted 10 mm off the plane and back
    X = up + rng.normal(0, NOISE, up.shape) * [1, 1, 0, 0]
    free = Span("F", 0, 2, 10, 10, X, np.zeros((len(X), 3)), np.arange(len(X)) / 120.0)
    plane = Span("F", 1, 10, 2, 2, np.tile([0.02, Z0, 0, 0], (40, 1)) + rng.normal(0, NOISE, (40, 4)) * [1, 0, 0, 0],
                 np.zeros((40, 3)), np.arange(40) / 120.0)
    _, cmd = _plan(model, demos + [[free, plane]], 2, 10, 10)
    assert cmd.demonstrated and np.all(cmd.X[:, 3] == 0.0)
    assert cmd.length < cmd.demonstrated_length


def test_a_pair_no_demonstration_supports_is_refused(toy):
    model, demos = toy
    with pytest.raises(pc.CommandError, match="state 10.*12.*11"):
        _plan(model, demos, 10, 12, 11)


def test_the_search_keeps_clear_of_where_other_contacts_were_met(toy):
    model, demos = toy
    # a fourth state on the plane: some other contact (a surface 5 mm above the plane, so its
    # learned boundary is far) that a demonstration met across the middle of the straight route
    cons = dict(model.constraints)
    cons["bve-4"] = _constraint("bve-4", 0.0, 1.0, Z0 + 0.005)
    model = CSpaceModel(cons, {**model.states, 13: ["bve-1", "bve-4"]}, free_state=2, goal_state=12,
                        characteristic_length=RHO)
    g = np.random.default_rng(3)
    touched = np.column_stack([g.uniform(0.015, 0.025, 200), np.full(200, Z0), g.uniform(-0.12, 0.15, 200),
                               np.zeros(200)])
    bump = Span("B", 0, 13, 10, 10, touched, np.zeros((200, 3)), np.arange(200) / 120.0)
    demos = demos + [[bump]]

    def nearest(points):
        return float(np.min(np.linalg.norm((points[:, None, :] - touched[None]) * weights(RHO), axis=2)))

    _, plain = _plan(model, demos, 10, 11, 12)                        # the default: the thesis's rule
    _, clear = _plan(model, demos, 10, 11, 12, clearance_penalty=10.0)
    # the thesis's least length runs through where the other contact was met; with the
    # clearance, no via point comes within 1 mm of it (the spline between two may cut closer)
    assert nearest(plain.via) < 0.001 <= nearest(clear.via)
    assert clear.length > plain.length


def test_clear_ends_pass_over_a_start_already_at_the_next_boundary(toy):
    model, demos = toy
    rng = np.random.default_rng(4)

    def visit(name, y0):
        # put down on the plane from free space at y0, slid to the high wall, lifted off there
        n = 60
        X = np.column_stack([np.linspace(y0, Y_HI, n), np.full(n, Z0), np.zeros(n), np.zeros(n)])
        X[:, 0] += rng.normal(0, NOISE / 4, n)
        free = np.tile([y0, Z0 + 0.01, 0, 0], (10, 1))
        return [Span(name, 0, 2, None, 10, free, np.zeros((10, 3)), np.arange(10) / 120.0),
                Span(name, 1, 10, 2, 12, X, np.zeros((n, 3)), np.arange(n) / 120.0)]

    near, far = Y_HI - 0.0002, Y_HI - 0.01   # within eps (3 x 0.2 mm) of the high wall, and clear of it
    demos = demos + [visit("N", near), visit("C", far)]
    _, plain = _plan(model, demos, 10, 2, 12)
    _, clear = _plan(model, demos, 10, 2, 12, clear_ends=True)
    # the thesis's least length starts where the event to 12 is all but made; the clear start
    # is the other demonstration's
    assert plain.sources == ["N"] and abs(plain.X[0, 0] - near) < 1e-3
    assert clear.sources == ["C"] and abs(clear.X[0, 0] - far) < 1e-3
    assert clear.demonstrated and plain.demonstrated
    # with every candidate start near the boundary, the rule changes nothing
    _, only_near = _plan(model, demos[:-1], 10, 2, 12, clear_ends=True)
    assert only_near.sources == ["N"]


def test_lift_direction_leaves_the_contact_toward_where_the_next_state_was_demonstrated(toy):
    model, demos = toy
    by = pc.spans_by_state(demos)
    x = np.array([Y_HI, Z0, 0.1, 0.0])                       # on the high wall
    # leaving the wall (12) for the plane (10): away from the wall (−y, where the plane's
    # samples lie), along the plane (no z: the plane's contact stays), unit metric length
    lift = lift_direction(model, 12, 10, x, by)
    np.testing.assert_allclose(lift, [-1.0, 0.0, 0.0], atol=1e-9)
    # an event that makes a contact, or the end of a demonstration, leaves none: no lift
    assert not np.any(lift_direction(model, 10, 12, x, by))
    assert not np.any(lift_direction(model, 12, None, x, by))
    # the side comes from the demonstrations: with the plane demonstrated beyond the wall
    # instead, the lift goes the other way
    mirrored = {10: [Span(s.demo, s.index, 10, s.previous, s.next, s.X * [-1, 1, 1, 1] + [2 * Y_HI, 0, 0, 0],
                          s.W, s.t) for s in by[10]]}
    np.testing.assert_allclose(lift_direction(model, 12, 10, x, {**by, **mirrored}), [1.0, 0.0, 0.0], atol=1e-9)


def _wall_region(seen_points=None):
    """The free state's region beside one known wall ``y = 0`` (free side y > 0), with the wall's
    contact felt at ``seen_points`` (or nowhere)."""
    from scipy.spatial import cKDTree

    cons = {"bve-2": _constraint("bve-2", 1.0, 0.0, 0.0)}
    model = CSpaceModel(cons, {2: [], 11: ["bve-2"]}, free_state=2, goal_state=11, characteristic_length=RHO)
    eps = np.array([3 * NOISE])
    # demonstrated free points on both sides of the infinite learned line: both sides are "valid"
    patterns = np.array([[1], [-1]])
    seen = {} if seen_points is None else {"bve-2": cKDTree(np.asarray(seen_points) * weights(RHO))}
    return model, br.BoundedRegion(model, ["bve-2"], eps, patterns, seen, seen_radius=0.01)


def test_a_boundary_is_one_sided_near_where_its_contact_was_felt():
    behind, ahead, far_behind = [-0.002, 0.0, 0.0, 0.0], [0.002, 0.0, 0.0, 0.0], [-0.002, 0.05, 0.0, 0.0]
    _, blind = _wall_region()
    assert blind.contains(np.array([behind, ahead, far_behind])).tolist() == [True, True, True]
    _, felt = _wall_region(seen_points=[[0.0, 0.0, 0.0, 0.0], [0.0, 0.003, 0.0, 0.0]])
    # beside the felt contact only its free side is free; 50 mm away the line is not known
    assert felt.contains(np.array([behind, ahead, far_behind])).tolist() == [False, True, True]


def test_lines_are_checked_densely_enough_not_to_jump_a_thin_obstacle():
    model, region = _wall_region(seen_points=[[0.0, z, 0.0, 0.0] for z in np.linspace(-0.01, 0.01, 21)])
    surface = StateSurface(model, 2)
    # a 40 mm line across the felt wall: 4 points miss the 2 mm band behind it, 1 mm spacing does not
    A, B = np.array([[0.012, -0.01, 0.0, 0.0]]), np.array([[-0.0005, 0.03, 0.0, 0.0]])
    region.patterns = np.array([[1], [-1]])
    assert br.lines_are_free(surface, region, A, B, checks=4).tolist() == [True]
    assert br.lines_are_free(surface, region, A, B, checks=4, step=0.001).tolist() == [False]


def test_a_demonstrated_end_near_a_boundary_may_leave_it():
    model, region = _wall_region(seen_points=[[0.0, 0.0, 0.0, 0.0]])
    surface = StateSurface(model, 2)
    A = np.array([[0.0003, 0.0, 0.0, 0.0]])          # demonstrated, within eps of the wall (just left it)
    B = np.array([[0.0006, 0.01, 0.0, 0.0]])         # and on along it, leaving it slowly
    assert br.lines_are_free(surface, region, A, B, checks=4, step=0.001).tolist() == [False]
    assert br.lines_are_free(surface, region, A, B, checks=4, step=0.001, skip=np.array([3 * NOISE])).tolist() \
        == [True]


def test_a_line_between_two_demonstrated_points_may_leave_a_boundary_at_either_end():
    model, region = _wall_region()
    region.patterns = np.array([[1]])               # only the free side, y > 0
    surface = StateSurface(model, 2)
    A = np.array([[0.002, 0.0, 0.0, 0.0]])          # demonstrated, clear of the wall
    B = np.array([[0.0003, 0.01, 0.0, 0.0]])        # demonstrated, within eps of it (about to touch)
    skip = np.array([3 * NOISE])
    assert br.lines_are_free(surface, region, A, B, 4, 0.001, skip).tolist() == [False]
    assert br.lines_are_free(surface, region, A, B, 4, 0.001, skip, both_ends=True).tolist() == [True]
    # but a line between them through the wall is not free whatever its ends
    C = np.array([[0.002, 0.02, 0.0, 0.0]])
    through = np.array([[-0.004, 0.01, 0.0, 0.0]])
    assert br.lines_are_free(surface, region, A, through, 4, 0.001, skip, both_ends=True).tolist() == [False]
    assert br.lines_are_free(surface, region, A, C, 4, 0.001, skip, both_ends=True).tolist() == [True]


def test_crossing_arcs_between_demonstrations_are_checked_like_every_arc():
    """Two demonstrations slide on the plane z = 0 (state 10) on either side of a known
    boundary, the wall y = 20 mm of state 13. With mcd_d large (one sample of a demonstration
    that jumps, e.g. where the head's spring relaxes, sets it) the thesis's D joins them by
    arcs across that wall; checked like every arc of K, none is added."""
    cons = {"bve-1": _constraint("bve-1", 0.0, 1.0, Z0), "bve-4": _constraint("bve-4", 1.0, 0.0, 0.02)}
    model = CSpaceModel(cons, {2: [], 10: ["bve-1"], 13: ["bve-1", "bve-4"]}, free_state=2, goal_state=13,
                        characteristic_length=RHO)
    n = 60
    th = np.linspace(-0.1, 0.1, n)

    def span(name, y):
        X = np.column_stack([np.full(n, y), np.full(n, Z0), th, np.zeros(n)])
        return Span(name, 0, 10, None, 2, X, np.zeros((n, 3)), np.arange(n) / 120.0)

    by = {10: [span("T0", 0.012), span("T1", 0.028)]}

    def crossing_arcs(step):
        rm = pc.build_roadmap(model, 10, by, pc.PositionParameters(line_check_step=step, mcd_d=0.03),
                              np.random.default_rng(0))
        seg = rm.segment_of
        return [(a, b) for a, b in rm.graph.edges if seg[a] >= 0 and seg[b] >= 0 and seg[a] != seg[b]]

    assert len(crossing_arcs(0.0)) > 100     # the thesis's D, unchecked: across the wall everywhere
    assert crossing_arcs(0.001) == []


def test_the_roadmap_joins_each_node_to_its_nearest_region_points():
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(1)
    M = rng.uniform(0, 1, (60, 4))
    region = np.arange(60) >= 20                     # 20 interior points, 40 region points
    every = near_pairs(cKDTree(M), M, region, 0.5, 0)
    near = near_pairs(cKDTree(M), M, region, 0.5, 3)
    assert len(near) < len(every)
    assert all(region[a] or region[b] for a, b in near)                 # never interior-interior
    assert {tuple(p) for p in near} <= {tuple(p) for p in every}        # within the radius
    for i in range(60):                                                 # each node has its 3 nearest
        d = np.linalg.norm(M[region] - M[i], axis=1)
        want = {int(j) for j in np.flatnonzero(region)[np.argsort(d)] if j != i and
                np.linalg.norm(M[j] - M[i]) < 0.5}
        got = {int(b if a == i else a) for a, b in near if i in (a, b)}
        assert set(sorted(want, key=lambda j: np.linalg.norm(M[j] - M[i]))[:3]) <= got


def test_a_visit_of_no_duration_is_commanded_as_its_one_point(toy):
    """Put down on the plane exactly at the high wall: state 10 lasted no sample between the
    free state and the wall (two contacts made at one sample). Its command is that point."""
    from pbd_drake.learning.force_commands import force_command
    from pbd_drake.systems.timed_command import TimedCommand

    model, demos = toy
    x = np.array([[Y_HI, Z0, 0.02, 0.0]])
    free = np.tile([Y_HI - 0.005, Z0 + 0.01, 0.02, 0.0], (10, 1))
    demos = demos + [[Span("I", 0, 2, None, 10, free, np.zeros((10, 3)), np.arange(10) / 120.0),
                      Span("I", 1, 10, 2, 12, x, np.zeros((1, 3)), np.zeros(1), instant=True)]]
    roadmap, cmd = _plan(model, demos, 10, 2, 12, clear_ends=True)
    assert cmd.demonstrated and cmd.sources == ["I"] and len(cmd.X) == 1 and cmd.length == 0.0
    np.testing.assert_allclose(cmd.X[0, :2], x[0, :2], atol=1e-9)
    force = force_command(model, roadmap, cmd)
    assert force.F.shape == (1, 3) and np.all(np.isfinite(force.F))
    from pbd_drake.learning.command_set import Command
    timed = TimedCommand.of(Command(cmd, force), RHO)
    np.testing.assert_allclose(timed.at(0.0)[:3], cmd.X[0, :3])
    np.testing.assert_allclose(timed.at(1.0)[:3], cmd.X[0, :3])   # held: nothing to play out
    # the pass serves its own two events only: not a way out for a visit entered from elsewhere
    roadmap, other = _plan(model, demos, 10, 11, 12, clear_ends=True)
    instant = [i for i, s in enumerate(roadmap.interior) if s.span.instant]
    assert "I" not in other.sources and len(instant) == 1
    ends = {roadmap.offsets[i] + len(roadmap.interior[i].X) - 1 for i in instant}
    assert not ends & set(int(n) for n in np.flatnonzero((roadmap.points == other.X[-1]).all(axis=1)))


def test_points_within_eps_of_a_boundary_count_on_its_free_side():
    """Every demonstrated point of the free state lies within eps of the wall: no point clears
    it, yet the free side is a valid sub-region (the measured side there is noise's)."""
    cons = {"bve-2": _constraint("bve-2", 1.0, 0.0, 0.0)}
    model = CSpaceModel(cons, {2: [], 11: ["bve-2"]}, free_state=2, goal_state=11, characteristic_length=RHO)
    rng = np.random.default_rng(3)
    X = np.column_stack([rng.uniform(-1.5 * NOISE, 1.5 * NOISE, 50), np.linspace(0, 0.02, 50), np.zeros(50),
                         np.zeros(50)])
    strict = br.bounded_region(model, 2, [11], [X], 3.0, clear_patterns_only=True)
    assert len(strict.patterns) == 0 and not strict.contains(np.array([[0.01, 0.0, 0.0, 0.0]])).any()
    region = br.bounded_region(model, 2, [11], [X], 3.0)
    assert region.patterns.tolist() == [[1]]
    assert region.contains(np.array([[0.01, 0.0, 0.0, 0.0], [-0.01, 0.0, 0.0, 0.0]])).tolist() == [True, False]
    # one point clear of the wall, behind it: the thesis's rule applies, and only that side is valid
    clear = br.bounded_region(model, 2, [11], [np.vstack([X, [[-0.01, 0.0, 0.0, 0.0]]])], 3.0)
    assert clear.patterns.tolist() == [[-1]]


def test_bridging_joins_components_by_their_shortest_free_arc_within_the_radius():
    from pbd_drake.learning.roadmap_graph import ArcGraph

    model = CSpaceModel({}, {2: []}, free_state=2, goal_state=2, characteristic_length=RHO)
    surface = StateSurface(model, 2)
    region = br.bounded_region(model, 2, [], [], 3.0)       # no boundaries: every line is free
    rng = np.random.default_rng(2)
    a = rng.uniform(0, 0.01, (20, 4)) * [1, 1, 0, 0]        # two clusters 30 mm apart along y ...
    b = a + [0.04, 0.0, 0.0, 0.0]
    far = a + [0.0, 0.5, 0.0, 0.0]                          # ... one 500 mm off ...
    loose = a + [0.02, 0.0, 0.0, 0.0]                       # ... and region points alone between them
    points = np.vstack([a, b, far, loose])
    M = surface.metric(points)
    G = ArcGraph(len(points))
    for o in (0, 20, 40, 60):                               # each cluster a chain
        G.add(np.arange(o, o + 19), np.arange(o + 1, o + 20), 1.0)
    inter = np.zeros(len(points), dtype=bool)
    inter[:60] = True                                       # the first three hold demonstrated points
    params = pc.PositionParameters(roadmap_neighbours=12, line_check_step=0.001)
    from pbd_drake.learning.roadmap_bridge import bridge_components

    added = bridge_components(G, surface, region, points, M, inter, 0.1, params)
    assert added == 1 and len(G.components()) == 3   # a+b joined; far and loose apart
    (u, v), = [e for e in G.edges if (e[0] < 20) != (e[1] < 20) and max(e) < 40]
    cross = np.linalg.norm(M[:20, None] - M[None, 20:40], axis=2)
    assert np.isclose(np.linalg.norm(M[u] - M[v]), cross.min())
    assert not any(max(e) >= 60 and min(e) < 60 for e in G.edges)   # the region-only cluster is not a terminal


def test_the_roadmap_graph_keeps_one_arc_per_pair_with_its_last_weight_as_networkx_does():
    import networkx as nx

    from pbd_drake.learning.roadmap_graph import ArcGraph

    rng = np.random.default_rng(5)
    a, b = rng.integers(0, 40, 300), rng.integers(0, 40, 300)
    keep = a != b
    a, b = a[keep], b[keep]
    w = rng.uniform(0.0, 1.0, len(a))
    w[:5] = 0.0                                              # coincident nodes: zero-weight arcs stay arcs
    G, ref = ArcGraph(45), nx.Graph()                        # nodes 40-44 have no arcs
    ref.add_nodes_from(range(45))
    G.add(a[:100], b[:100], w[:100])
    G.add(a[100:], b[100:], w[100:])
    for x, y, z in zip(a.tolist(), b.tolist(), w.tolist(), strict=True):
        ref.add_edge(x, y, weight=z)
    u, v, weight = G.arcs()
    assert G.number_of_edges() == ref.number_of_edges() and (u < v).all()
    assert {(x, y): z for x, y, z in zip(u.tolist(), v.tolist(), weight.tolist(), strict=True)} == \
        {(min(x, y), max(x, y)): z for x, y, z in ref.edges(data="weight")}
    assert [set(c.tolist()) for c in G.components()] == sorted(nx.connected_components(ref), key=min)
    with pytest.raises(ValueError, match="outside"):
        G.add([0], [45], [1.0])


def test_segment_ends_across_a_boundary_the_next_state_does_not_hold_are_cut(toy):
    """A visit of the plane (10) from the low wall that ends past the high wall's line, toward the
    free state: its last points lie across a known boundary (the high wall's) that neither state
    holds, and are cut, with the span's samples alike. Toward the high wall itself they stay."""
    model, demos = toy
    surface = StateSurface(model, 10)
    X = np.column_stack([np.linspace(0.002, Y_HI + 0.002, 60), np.full(60, Z0), np.zeros(60), np.zeros(60)])
    W = np.arange(180.0).reshape(60, 3)
    spans = pc.spans_by_state(demos)
    region = br.bounded_region(model, 10, br.boundary_states(model, 10), [s.X for s in spans[10]], 3.0)
    assert region.across(X).tolist() == (X[:, 0] > Y_HI).tolist()
    assert not region.across(X, held={"bve-3"}).any()
    trees = br.seen_trees(model, 10, spans)   # the high wall's contact was felt at y = Y_HI
    assert region.across(X, trees=trees, radius=0.003).tolist() == (X[:, 0] > Y_HI).tolist()
    far = X + [0, 0, 0.3, 0]                  # turned 0.3 rad: 27 mm (metric) from where it was felt
    assert not region.across(far, trees=trees, radius=0.005).any() and region.across(far).any()
    for nxt, kept in ((2, int(np.sum(X[:, 0] <= Y_HI))), (12, 60)):
        span = Span("T", 1, 10, 11, nxt, X, W, np.arange(60) / 120.0)
        if nxt == 2:  # the start is never cut: reversed, the same points are kept whole
            back = Span("T", 1, 10, 2, 11, X[::-1], W[::-1], span.t)
            assert len(trimmed_across(Segment(back, X[::-1], surface.metric(X[::-1])), region, model).X) == 60
        seg = trimmed_across(Segment(span, X, surface.metric(X)), region, model)
        assert len(seg.X) == len(seg.M) == len(seg.span.X) == len(seg.span.W) == kept
        np.testing.assert_array_equal(seg.span.W, W[:kept])
        assert (seg.X[-1, 0] <= Y_HI) == (nxt == 2)


def test_the_path_between_via_points_never_swings_past_them(toy):
    """Unevenly spaced via points on the plane: a natural cubic spline overshoots the long arc's
    ends; the shape-preserving one keeps each coordinate between its two via points' values."""
    import networkx as nx

    model, _ = toy
    surface = StateSurface(model, 10)
    V = np.array([[0.000, Z0, 0.0, 0.0], [0.0005, Z0, 0.01, 0.0], [0.001, Z0, 0.0, 0.0],
                  [0.020, Z0, 0.02, 0.0], [0.0205, Z0, 0.0, 0.0]])
    roadmap = pc.Roadmap(surface, None, [], [], nx.Graph(), V, np.full(len(V), -1), [], 0.0, 0.0)
    X, origin = pc._render(roadmap, list(range(len(V))), 0.0005)
    assert (origin == -1).all() and len(X) > 40
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(surface.metric(V), axis=0), axis=1))]
    t = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(surface.metric(X), axis=0), axis=1))]
    for k in range(len(V) - 1):  # the points between each pair of via points (by arc length, roughly)
        on = (t >= s[k] - 1e-9) & (t <= s[k + 1] + 1e-9)
        lo, hi = np.minimum(V[k], V[k + 1]) - 1e-9, np.maximum(V[k], V[k + 1]) + 1e-9
        assert np.all((X[on, :3] >= lo[:3] - 2e-4) & (X[on, :3] <= hi[:3] + 2e-4)), k


def test_an_end_that_makes_a_contact_is_never_cut(toy):
    """Toward the high wall (12, a contact made) the end is the approach to it and stays, even
    where it lies across the low wall's line; toward the free state the same end is cut."""
    model, demos = toy
    surface = StateSurface(model, 10)
    spans = pc.spans_by_state(demos)
    region = br.bounded_region(model, 10, br.boundary_states(model, 10), [s.X for s in spans[10]], 3.0)
    X = np.column_stack([np.linspace(0.02, Y_LO - 0.002, 40), np.full(40, Z0), np.zeros(40), np.zeros(40)])
    assert region.across(X[-1:])[0]
    for nxt, kept in ((12, 40), (2, int(np.sum(X[:, 0] >= Y_LO)))):
        span = Span("T", 1, 10, 12, nxt, X, np.zeros((40, 3)), np.arange(40) / 120.0)
        assert len(trimmed_across(Segment(span, X, surface.metric(X)), region, model).X) == kept


def test_roadmap_shortest_paths_match_networkx_with_and_without_a_clearance_penalty():
    """The compiled Dijkstra over a roadmap's edges gives networkx's least costs and a path of that cost."""
    import networkx as nx

    from pbd_drake.learning.roadmap_graph import ArcGraph

    rng = np.random.default_rng(7)
    n = 300
    G = nx.Graph()
    G.add_nodes_from(range(n))
    for u, v in rng.integers(0, n, size=(1500, 2)):
        if u != v:
            G.add_edge(int(u), int(v), weight=float(rng.uniform(0.0, 1.0)))
    G.add_edge(0, 1, weight=0.0)                              # coincident nodes: a zero-weight edge
    arcs = ArcGraph(n)
    arcs.add(*zip(*G.edges(data="weight"), strict=True))
    roadmap = pc.Roadmap(None, None, [], [], arcs, np.zeros((n, 4)), np.full(n, -1), [], 0.0, 0.0)
    close = rng.random(n) < 0.2
    for penalised in (None, (close, 3.0)):
        def weight(u, v, d, penalised=penalised):
            factor = penalised[1] if penalised is not None and (penalised[0][u] or penalised[0][v]) else 1.0
            return d["weight"] * factor
        distance, predecessor = roadmap.shortest_from([0, 5], penalised)
        for row, src in enumerate((0, 5)):
            expected = nx.single_source_dijkstra_path_length(G, src, weight=weight)
            for dst in range(n):
                if dst not in expected:
                    assert np.isinf(distance[row, dst])
                    continue
                assert distance[row, dst] == pytest.approx(expected[dst], abs=1e-12)
                path = pc._path(predecessor[row], src, dst)
                assert path[0] == src and path[-1] == dst
                assert sum(weight(a, b, G[a][b]) for a, b in itertools.pairwise(path)) == pytest.approx(expected[dst])
    assert distance[0, 1] == 0.0                               # the zero-weight edge is an edge
