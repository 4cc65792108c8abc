"""Scoring a position command against the true geometry."""

import numpy as np

from pbd_drake.evaluation.command_check import check_command, resample
from pbd_drake.evaluation.coverage import place_on_surface


def _single_contact_path(task, label="a-11"):
    pair = task.oracle.by_label[label]
    state = task.oracle.state_id(frozenset({label}))
    for th in np.linspace(-0.5, 0.5, 21):  # find an orientation with a clear run along the edge
        X = place_on_surface(task.geometry, pair, np.linspace(0.0195, 0.0235, 40), np.full(40, th), np.full(40, 0.02))
        ids = [task.oracle.state_id(task.oracle.active_contacts(x)) for x in X]
        if all(i == state for i in ids) and task.oracle.penetration_many(X).max() == 0:
            return X, state
    raise AssertionError("no clear run found")


def test_a_path_on_the_true_surface_is_obstacle_free(task):
    X, state = _single_contact_path(task)
    r = check_command(task, X, state, None, 2)
    assert r.obstacle_free and r.penetration == 0 and r.wrong_state_fraction == 0 and r.states_seen == (state,)


def test_a_path_pushed_into_its_own_contact_is_pressed_back_but_strictly_not_free(task):
    X, state = _single_contact_path(task)
    Y = X.copy()
    Y[:, 1] += 0.001  # 1 mm toward the left support: into its rebate bottom, across the contact
    r = check_command(task, Y, state, None, 2)
    assert r.strict_free is False          # as positions, the points are inside the support
    assert r.obstacle_free and r.penetration == 0  # on the true surface (force control) they are clear
    assert 0.0005 < r.off_surface <= 0.00101


def test_a_path_that_slides_on_into_the_support_is_not(task):
    pair = task.oracle.by_label["a-11"]
    state = task.oracle.state_id(frozenset({"a-11"}))
    u = np.linspace(0.021, 0.032, 45)   # on the true surface at θ = 0: clear up to 27 mm, then into the lip
    X = place_on_surface(task.geometry, pair, u, np.zeros(45), np.full(45, 0.02))
    r = check_command(task, X, state, None, 999)
    assert not r.obstacle_free and not r.strict_free and r.penetration > 0.0005 and r.off_surface < 1e-9


def test_resample_keeps_the_ends_and_fills_between():
    X = np.array([[0, 0, 0, 0], [1, 0, 0, 0.0]])
    R = resample(X, 4)
    assert len(R) == 5 and np.allclose(R[0], X[0]) and np.allclose(R[-1], X[-1])
    assert np.allclose(np.diff(R[:, 0]), 0.25)


def test_scoring_stops_at_the_event(task):
    X, state = _single_contact_path(task)
    ids = [task.oracle.state_id(task.oracle.active_contacts(x)) for x in X]
    assert set(ids) == {state}
    free = task.oracle.state_id(frozenset())
    Y = X.copy()
    Y[-10:, 1] -= 0.003             # the last quarter lifts off: the next state (free) is reached early
    Z = np.vstack([Y, Y[-1:] + [0, 0.004, 0, 0]])  # ...and then the path would push into the support
    # the lift is a move across the contact, which position control does not execute (the event
    # comes from the command's lift direction), so these are verdicts of the points as they are
    r = check_command(task, Z, state, None, free)
    assert r.strict_free is True and isinstance(r.obstacle_free, bool)  # plain bools: JSON-ready
    r = check_command(task, Z, state, None, 999)     # toward another state, the same path fails
    assert not r.strict_free
    # already at the next state at its start (the head drawn 3 mm in, off the contact): a pass through
    # the state, the event fires on entry and what follows is never executed (here: 3 mm into a support)
    P = np.vstack([X[-6:] + [0, 0, 0, 0.003], X[-1:] + [0, 0.003, 0, 0]])
    assert task.oracle.penetration_many(P[:-1]).max() == 0 and task.oracle.penetration_many(P[-1:])[0] > 0.002
    r = check_command(task, P, state, None, free)
    assert r.strict_free is True and r.penetration == 0
    r = check_command(task, P, state, None, 999)  # toward another state the start is a stray
    assert r.strict_free is False


def test_a_path_that_strays_names_the_state_and_the_contacts(task):
    from pbd_drake.evaluation.command_tables import obstacle_verdict, other_state

    pair = task.oracle.by_label["a-11"]
    state = task.oracle.state_id(frozenset({"a-11"}))
    theta = np.full(40, 0.05)
    theta[15:25] = -0.05                           # turns in the middle: the head touches b-11 too
    X = place_on_surface(task.geometry, pair, np.linspace(0.021, 0.026, 40), theta, np.full(40, 0.02))
    both = task.oracle.state_id(frozenset({"a-11", "b-11"}))
    r = check_command(task, X, state, None, 999)
    assert not r.obstacle_free and r.wrong_state_fraction > 0
    assert [s for s, _ in r.other_states] == [both] and 0 < r.other_states[0][1] < 1
    o = other_state(task, state, both, r.other_states[0][1])
    assert o["extra_contacts"] == ["b-11"] and o["missing_contacts"] == []
    row = {"obstacle_free": False, "penetration": 0.0, "wrong_state_fraction": r.wrong_state_fraction,
           "other_states": [o], "state": state, "incoming": None, "start_state": r.states_seen[0]}
    assert f"{both} (+b-11)" in obstacle_verdict(row)
