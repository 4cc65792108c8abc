"""Commands in states whose C-surface is one point: held there, left as demonstrated."""

import numpy as np
import pytest

from pbd_drake.learning.command_set import synthesise
from pbd_drake.learning.cspace import CSpaceModel, LearnedConstraint
from pbd_drake.learning.force_commands import ForceParameters
from pbd_drake.learning.paths import Span
from pbd_drake.learning.point_commands import plan_point_command
from pbd_drake.learning.position_commands import CommandError, spans_by_state
from pbd_drake.learning.state_surface import StateSurface
from pbd_drake.task.contacts import CSurfaceParams, phi, phi_gradient
from pbd_drake.task.metric import weights

RHO = 0.09
NOISE = 2e-4
ARM = 0.01   # the vertex of the third contact sits 10 mm along the body's x axis


def _constraint(label, e, f, b, c=0.0, d=0.0):
    return LearnedConstraint(label, CSurfaceParams("bve", b, c, d, e, f), rmse=NOISE, samples=100, conditioning=1.0)


@pytest.fixture
def wedge():
    """The body on the plane z = 0 (10), against the wall y = 0 too (11), and in 13 also with a
    second vertex, ``ARM`` along the body, on the plane: z + ARM sin θ = 0, so θ = 0. Without a
    head contact δ stays at rest, so three contacts leave 13 one configuration, (0, 0, 0, 0).
    16 holds the plane and a wall y = 2 mm reached from 13 by sliding along the plane."""
    cons = {"bve-1": _constraint("bve-1", 0.0, 1.0, 0.0),
            "bve-2": _constraint("bve-2", 1.0, 0.0, 0.0),
            "bve-4": _constraint("bve-4", 0.0, 1.0, 0.0, c=ARM),
            "bve-6": _constraint("bve-6", -1.0, 0.0, -0.002)}
    states = {2: [], 10: ["bve-1"], 11: ["bve-1", "bve-2"], 13: ["bve-1", "bve-2", "bve-4"], 16: ["bve-1", "bve-6"]}
    model = CSpaceModel(cons, states, free_state=2, goal_state=16, characteristic_length=RHO)
    rng = np.random.default_rng(4)

    def span(name, index, state, prev, nxt, X, push=(0.0, -2.0, 0.0)):
        X = np.asarray(X, dtype=float) + rng.normal(0, NOISE, (len(X), 4)) * [1, 1, 0.01, 0]
        return Span(name, index, state, prev, nxt, X, np.tile(push, (len(X), 1)), np.arange(len(X)) / 120.0)

    def line(a, b, n):
        s = np.linspace(0, 1, n)[:, None]
        return np.asarray(a) * (1 - s) + np.asarray(b) * s

    point = [0.0, 0.0, 0.0, 0.0]
    demos = [
        # along the wall to the wedge, then off the wall and the second vertex onto the plane alone
        [span("T0", 0, 11, None, 13, line([0, 0, -0.2, 0], point, 40)),
         span("T0", 1, 13, 11, 10, line(point, point, 30)),
         span("T0", 2, 10, 13, None, line([0.003, 0, 0.05, 0], [0.03, 0, 0.05, 0], 40))],
        # into the wedge again, then across to the other wall, keeping the plane
        [span("T1", 0, 11, None, 13, line([0, 0, -0.1, 0], point, 40)),
         span("T1", 1, 13, 11, 16, line(point, point, 20)),
         span("T1", 2, 16, 13, None, line([0.002, 0, -0.05, 0], [0.002, 0, -0.15, 0], 40))],
    ]
    return model, demos


def test_a_point_state_is_commanded_by_its_point_and_left_as_demonstrated(wedge):
    model, demos = wedge
    by = spans_by_state(demos)
    assert StateSurface(model, 13).dimension == 0
    p, f = plan_point_command(model, 13, 11, 10, by, ForceParameters())
    assert p.X.shape == (1, 4) and p.demonstrated and p.sources == ["T0", "T1"]
    np.testing.assert_allclose(p.X[0], 0.0, atol=1e-9)          # where the three learned surfaces meet
    np.testing.assert_allclose(f.F[0], [0.0, -2.0, 0.0], atol=1e-6)  # the demonstrated push, on the normals
    # 10 keeps only the plane: off the wall (+y) and the second vertex up (θ > 0), along the plane
    x = p.X[0]
    g = phi_gradient(model.constraints["bve-1"].params, x[None])[0]
    assert abs(g[:3] @ p.lift) < 1e-9
    assert p.lift[0] > 0 and p.lift[2] > 0
    assert phi(model.constraints["bve-2"].params, (x + 1e-3 * np.r_[p.lift, 0])[None])[0] > 0


def test_an_event_that_also_makes_a_contact_goes_where_the_demonstrations_went(wedge):
    model, demos = wedge
    p, _ = plan_point_command(model, 13, 11, 16, spans_by_state(demos), ForceParameters())
    # 16 keeps the plane and meets the far wall: toward where 16 was first seen (+y, −θ), and
    # the plane's normal taken out so that it stays closed
    assert p.lift[0] > 0 and p.lift[2] < 0
    g = phi_gradient(model.constraints["bve-1"].params, p.X)[0]
    assert abs(g[:3] @ p.lift) < 1e-9
    metric = np.linalg.norm(p.lift * weights(RHO)[:3])
    assert metric == pytest.approx(1.0)


def test_any_way_in_with_any_way_out_and_nothing_else(wedge):
    model, demos = wedge
    by = spans_by_state(demos)
    with pytest.raises(CommandError, match="state 13: no demonstration enters it from 10"):
        plan_point_command(model, 13, 10, 16, by, ForceParameters())
    with pytest.raises(CommandError, match="none leaves for 2"):
        plan_point_command(model, 13, 11, 2, by, ForceParameters())


def test_surfaces_that_meet_far_from_the_demonstrations_give_no_command(wedge):
    model, demos = wedge
    shifted = dict(model.constraints)
    c = shifted["bve-2"]
    shifted["bve-2"] = LearnedConstraint(c.label, CSurfaceParams("bve", 0.01, 0, 0, 1.0, 0.0), rmse=NOISE,
                                         samples=100, conditioning=1.0)   # the wall learned 10 mm off
    far = CSpaceModel(shifted, model.states, free_state=2, goal_state=16, characteristic_length=RHO)
    with pytest.raises(CommandError, match=r"meet (9|10)\.\d mm from where it was demonstrated"):
        plan_point_command(far, 13, 11, 10, spans_by_state(demos), ForceParameters())


def test_the_command_set_plans_point_states_and_still_lists_them(wedge):
    model, demos = wedge
    commands = synthesise(model, demos, seed=0, only={(13, 11, 10), (13, 11, 16)})
    assert commands.point_states == [13]
    assert {(13, 11, 10), (13, 11, 16)} <= set(commands.commands)
    assert len(commands.get(13, 11, 16).position.X) == 1
