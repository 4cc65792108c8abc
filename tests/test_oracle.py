"""The contact-state oracle at hand-computed configurations, along scripted paths, and its ids.

Configurations are ``[y, z, θ, δ]`` in m, m, rad, m (task frame of ``models/spindle_task.yaml``:
left support inner face at z = +75 mm, right at z = -75 mm, rebate mouths at y = 15..41 mm).
"""


import numpy as np
import pytest

from pbd_drake.task.contacts import phi, true_parameters
from pbd_drake.task.oracle import FREE_STATE, GOAL_STATE, corner_rule

# Each: configuration, expected contacts, and why (worked out from the vertex table of
# `pbd-drake task`; the spindle body spans z_B = ±67.5 mm, y_B = ±11 mm; the head tip is at
# z_B = 112.5 - δ mm, y_B = ±9 mm).
HAND_COMPUTED = {
    # spindle 50 mm in front of both supports
    "free": ([-0.05, 0.0, 0.0, 0.0], set()),
    # head centred at y = 26 mm in the left rebate, tip back corner a on the sloping bottom
    # (bottom height at y = 35 mm: 87.5 - 1.431 * (35 - 13.686) / 27.314 = 86.3834 mm),
    # tip front corner b 0.94 mm above it; body end 2.5 mm clear of the right inner face
    "hve a-11": ([0.026, -0.005, 0.0, -0.005 + 0.1125 - 0.0863834], {"a-11"}),
    # head front side (y = 15 mm) against the left rebate's front edge j = (15, 75) mm; the
    # front wall leans away, so the tip corner b stays 0.74 mm clear; tip 5.5 mm above bottom
    "hev j-2": ([0.024, -0.005, 0.0, 0.0255], {"j-2"}),
    # body end in the right rebate, back corner h on the sloping bottom (-83.8158 mm at
    # y = 39 mm), front corner g 1.15 mm above it and 0.76 mm behind the front wall
    "bve h-22": ([0.028, -0.0163158, 0.0, 0.015], {"h-22"}),
    # right support's front-inner corner q = (0, -75) mm on the body's end face, spindle
    # turned 0.06 rad so the end face's back corner h clears the lip face by 0.66 mm; head
    # fully compressed so its tip (69 mm) is clear of the left support
    "bev q-7": ([0.0, -0.0073783, 0.06, 0.036], {"q-7"}),
    # head tip face at z = 75 mm straddling the left rebate's front edge j: tip corner b on
    # the lip face (9) and vertex j on the tip face (1)
    "hve+hev b-9, j-1": ([0.014, -0.005, 0.0, 0.0325], {"b-9", "j-1"}),
}


@pytest.mark.parametrize("name", list(HAND_COMPUTED))
def test_hand_computed_contacts(task, name):
    x, expected = HAND_COMPUTED[name]
    reading = task.oracle.read(np.array(x))
    assert set(reading.contacts) == expected
    assert reading.penetration == 0.0
    assert reading.in_range


def test_each_thesis_type_is_seen(task):
    types = {task.oracle.type_of(c) for _, expected in HAND_COMPUTED.values() for c in expected}
    assert types >= {"hev", "hve", "bev", "bve"}


def test_free_and_goal_have_fixed_ids(task):
    o = task.oracle
    assert o.read(np.array(HAND_COMPUTED["free"][0])).state == FREE_STATE == 2
    goal = o.read(task.x_goal)
    assert goal.state == GOAL_STATE == 1
    assert len(goal.contacts) == 4 and set(goal.contacts) == set(task.goal.contacts)
    assert task.goal.dof == 0
    assert o.dof(goal.contacts) == 0
    assert goal.penetration == 0.0


def test_goal_contacts_are_one_of_each_end(task):
    types = sorted(task.oracle.type_of(c) for c in task.goal.contacts)
    assert types == ["bve", "bve", "hev", "hve"]


def test_penetration_is_flagged(task):
    # body end pushed 22.5 mm into the right support behind its rebate
    deep = task.oracle.read(np.array([0.06, -0.03, 0.0, 0.0]))
    assert deep.penetration > 0.01   # its deepest vertex is 16 mm from the nearest support face
    # a 1 mm push of the goal into the right rebate bottom
    x = task.x_goal + np.array([0.0, -0.001, 0.0, 0.0])
    assert task.oracle.penetration(x) == pytest.approx(0.001, abs=2e-4)
    # contact within tolerance is not penetration
    x = task.x_goal + np.array([0.0, -0.0001, 0.0, 0.0])
    assert task.oracle.penetration(x) == 0.0


def test_both_ends_in_rebates_need_compression(task):
    """With δ = 0 no configuration puts both ends past the inner faces without penetrating."""
    g, o = task.geometry, task.oracle
    rng = np.random.default_rng(0)
    left_face = g.polygons["left_support"].vertices[:, 1].min()
    right_face = g.polygons["right_support"].vertices[:, 1].max()
    feasible_at_zero = 0
    checked = 0
    for _ in range(4000):
        y = rng.uniform(0.010, 0.046)
        theta = rng.uniform(-0.15, 0.15)
        z = rng.uniform(-0.04, 0.01)
        x = np.array([y, z, theta, 0.0])
        placed = g.placed_all(x)
        head_tip = placed["head"][:, 1].max()
        body_end = placed["body"][:, 1].min()
        if head_tip > left_face and body_end < right_face:
            checked += 1
            if o.penetration(x) == 0.0:
                feasible_at_zero += 1
    assert checked > 500
    assert feasible_at_zero == 0
    # ...whereas the goal, with both ends in, is feasible with δ > 0
    assert task.x_goal[3] > 0.005 and o.penetration(task.x_goal) == 0.0


def test_scripted_path_triples(task):
    o = task.oracle
    x_h22 = np.array(HAND_COMPUTED["bve h-22"][0])
    down = np.linspace(x_h22 + [0, 0.003, 0, 0], x_h22 + [0, -0.0001, 0, 0], 40)   # gain h-22
    forward = np.linspace(down[-1], down[-1] + [-0.0008, 0, 0, 0], 20)               # gain g-23
    path = np.vstack([down, forward[1:], down[:1]])                                   # jump back: lose both at once
    sets, triples = o.label_path(path)
    assert not sets[0] and sets[-1] == frozenset()
    s_h = o.state_id({"h-22"})
    s_hg = o.state_id({"h-22", "g-23"})
    got = [(t.state, t.gl, t.ct, t.contact) for t in triples]
    assert got == [
        (s_h, +1, "bve", "h-22"),
        (s_hg, +1, "bve", "g-23"),
        (s_h, -1, "bve", "g-23"),      # two losses in one step: canonical order (g before h)
        (FREE_STATE, -1, "bve", "h-22"),
    ]
    assert triples[-1].sample == triples[-2].sample == len(path) - 1
    assert o.state_sequence(path) == [FREE_STATE, s_h, s_hg, s_h, FREE_STATE]


def test_state_ids_are_stable_and_invertible(task):
    o = task.oracle
    rng = np.random.default_rng(1)
    labels = [p.label for p in o.pairs]
    seen = {}
    for k in (1, 2, 3, 4):
        for _ in range(200):
            s = frozenset(rng.choice(labels, size=k, replace=False))
            sid = o.state_id(s)
            assert o.contacts_of_state(sid) == s
            assert seen.setdefault(sid, s) == s
    assert o.state_id(set(reversed(sorted(task.goal.contacts)))) == GOAL_STATE
    assert o.contacts_of_state(FREE_STATE) == frozenset()
    # singletons in canonical order get consecutive ids from 3
    assert [o.state_id({lab}) for lab in labels[:3]] == [3, 4, 5]
    with pytest.raises(ValueError, match="unknown contact"):
        o.state_id({"zz-99"})


def test_phi_vanishes_where_oracle_sees_contact(task):
    """True C-surface parameters: φ = 0 (within the tolerance) wherever the contact is active."""
    g, o = task.geometry, task.oracle
    configs = [np.array(x) for x, _ in HAND_COMPUTED.values()] + [task.x_goal]
    n_checked = 0
    for x in configs:
        for label in o.active_contacts(x):
            params = true_parameters(g, o.by_label[label])
            assert abs(phi(params, x)[0]) <= g.contact_tolerance
            n_checked += 1
    assert n_checked == 10
    for label in task.goal.contacts:
        assert abs(phi(true_parameters(g, o.by_label[label]), task.x_goal)[0]) < 1e-9


def test_convex_corner_reports_one_edge(task):
    """A vertex pressed 0.1 mm into a face, sliding over the face's convex corner, keeps one edge."""
    o = task.oracle
    # head tip back corner a sliding in +y along the lip face (z = 75 mm) up to the corner j
    # (y = 15 mm), where the rebate's front wall (edge 10) begins
    delta = -0.005 + 0.1125 - 0.0751          # tip 0.1 mm into the lip face
    seen_a9 = 0
    for y_a in np.linspace(0.010, 0.0148, 50):  # the deeper edge loses the tie up to 0.1 mm from j
        x = np.array([y_a - 0.009, -0.005, 0.0, delta])
        contacts = o.active_contacts(x)
        assert "a-10" not in contacts          # within 0.3 mm of edge 10's line, but behind the corner
        seen_a9 += "a-9" in contacts
    assert seen_a9 == 50


def test_penetration_many_matches_penetration(task):
    rng = np.random.default_rng(7)
    scale = rng.uniform(0, 1, (600, 1)) ** 2  # many near the goal (touching), some far in
    X = task.x_goal + scale * rng.normal(0, [0.004, 0.004, 0.05, 0.004], (600, 4))
    X[:, 3] = np.clip(X[:, 3], 0, task.geometry.max_compression)
    one = np.array([task.oracle.penetration(x) for x in X])
    many = task.oracle.penetration_many(X)
    assert (one > 0).sum() > 100 and (one == 0).sum() > 100  # both cases exercised
    np.testing.assert_allclose(many, one, atol=1e-15)
    assert task.oracle.penetration_many(np.zeros((0, 4))).shape == (0,)


def _contacts_one_group_at_a_time(oracle, x, tolerance=None):
    """The oracle's measurement pair group by pair group (vertex body, edge body), as it was written
    first, with the same corner rule: the reference for the batched form."""
    placed = oracle.geometry.placed_all(x)
    tol = oracle.tolerance if tolerance is None else tolerance
    active = []
    for vb, eb, ks, vis, eis, convex, k_edges in oracle._groups:
        V, E = placed[vb][vis], placed[eb]
        P, Q = E[eis], E[(eis + 1) % k_edges]
        D = Q - P
        L = np.linalg.norm(D, axis=1)
        T = D / L[:, None]
        N = np.column_stack([T[:, 1], -T[:, 0]])
        s, u = np.einsum("ij,ij->i", N, V - P), np.einsum("ij,ij->i", T, V - P)
        hit = (np.abs(s) <= tol) & (u >= 0.0) & (u <= L)
        chosen = {}
        for k, vi, ei, si in zip(ks[hit], vis[hit], eis[hit], s[hit], strict=True):
            chosen.setdefault(vi, []).append((ei, si, k))
        for rows in chosen.values():
            active.extend(corner_rule(rows, convex, k_edges))
    return frozenset(oracle.pairs[k].label for k in active)


def test_all_pairs_at_once_find_what_one_group_at_a_time_finds(task):
    """The batched contact test gives the group-by-group sets on a demonstration's poses (contacts
    of every kind, corners included) and on random configurations, at the file's tolerance and a
    wider one."""
    from pbd_drake.demonstration.recording import load_recordings

    oracle = task.oracle
    poses = load_recordings()[4].pose[::3]
    rng = np.random.default_rng(0)
    shuffled = np.column_stack([rng.uniform(-0.05, 0.08, 500), rng.uniform(-0.05, 0.05, 500),
                                rng.uniform(-0.6, 0.6, 500), rng.uniform(0.0, 0.036, 500)])
    seen = set()
    for x in np.vstack([poses, shuffled]):
        for tol in (None, 1e-3):
            contacts = oracle.active_contacts(x, tol)
            assert contacts == _contacts_one_group_at_a_time(oracle, x, tol), (x, tol)
            seen |= contacts
    assert len(seen) > 10
