"""The discrete event controller weighing the monitor's report against the forces (beyond the thesis):
a felt load to leave or regain the free state, new contacts felt on their supports, parallel
contacts sharing a load, part of the next event, alternates, events and held states felt before
the monitor sees them, commands moving with the supports they make, and the stopped goal."""


import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from pbd_drake.learning.command_set import CommandSet
from pbd_drake.learning.identification import label_type
from pbd_drake.systems.controller_config import ControllerConfig
from pbd_drake.systems.controller_state import Mode
from pbd_drake.systems.discrete_event_controller import DiscreteEventController
from pbd_drake.systems.timed_command import TimedCommand
from pbd_drake.task.contact_type import ContactType
from pbd_drake.task.contacts import support_of_type

from hds_fixtures import RATE, make_dec


def side_of(label: str) -> str:
    """``"left"`` or ``"right"``: the support of learned constraint ``label``."""
    return ContactType.of_label(label).support.removesuffix("_support")


def test_dec_leaves_the_free_state_only_on_a_felt_load_and_returns_only_without_one(two_commands):
    """With ``contact_load`` and the measured wrench: a contact state the monitor reports out of the
    free state is taken only while the force shows a load (else the process is still free: no
    event, no unexpected state), and the free state reported in contact only while none shows."""
    model, learned, a, b = two_commands
    commands = CommandSet({(2, None, 916): a, (916, 2, 36634): b, (36634, 916, 1): b}, {},
                          learned.position_parameters, learned.force_parameters, learned.seed)
    sets = {2: [], **model.states}
    dec = DiscreteEventController(commands, model.characteristic_length,
                                  ControllerConfig.thesis(contact_load=0.5, unexpected_hold_s=0.1), rate=RATE,
                                  constraint_sets=sets)
    simulator = Simulator(dec)
    context = simulator.get_mutable_context()
    dec.GetInputPort("desired_path").FixValue(context, (2, 916, 36634, 1))
    dec.GetInputPort("contact_state").FixValue(context, [2.0])
    dec.GetInputPort("measured_pose").FixValue(context, a.position.X[0])
    dec.GetInputPort("measured_wrench").FixValue(context, [0.05, -0.05, 0.0])
    simulator.Initialize()
    simulator.AdvanceTo(0.1)
    off = next(k for k, v in sorted(model.states.items()) if v and k not in (916, 36634, 1))
    for reported in (916.0, float(off)):                     # the next state, then one off the path
        dec.GetInputPort("contact_state").FixValue(context, [reported])
        simulator.AdvanceTo(context.get_time() + 0.3)        # no load: neither the event nor unexpected
        assert dec.progress(context).index == 0 and dec.outcome(context) is None
    dec.GetInputPort("contact_state").FixValue(context, [916.0])
    dec.GetInputPort("measured_wrench").FixValue(context, [0.0, 1.2, 0.0])   # the contact felt
    simulator.AdvanceTo(context.get_time() + 0.05)
    assert dec.progress(context).index == 1
    dec.GetInputPort("contact_state").FixValue(context, [36634.0])
    simulator.AdvanceTo(context.get_time() + 0.05)
    assert dec.progress(context).index == 2
    dec.GetInputPort("contact_state").FixValue(context, [2.0])               # free, with a load: belied
    simulator.AdvanceTo(context.get_time() + 0.3)
    assert dec.progress(context).index == 2 and dec.progress(context).fallbacks == 0
    dec.GetInputPort("measured_wrench").FixValue(context, [0.05, 0.0, 0.0])  # and without: back to free
    simulator.AdvanceTo(context.get_time() + 0.3)
    assert dec.progress(context).index == 0 and dec.progress(context).fallbacks == 1


def test_dec_takes_an_event_only_once_its_new_contact_is_felt_on_its_support(two_commands):
    """With ``confirm_load`` and the supports' own sensors: an event the monitor reports is taken
    only once each contact it gains has carried load along its learned normal by its support's
    sensor for the event hold (a lip reported a millimetre short of the head pushes on nothing);
    meanwhile the command plays on, and the run neither ends nor falls back."""
    from pbd_drake.task.contacts import phi_gradient

    model, _, a, _ = two_commands
    dec, simulator, context = make_dec(two_commands, constraint_sets=model.states, cspace=model,
                                       confirm_load=0.3, event_hold_s=0.05)
    x = a.position.X[0]
    gained = sorted(set(model.states[36634]) - set(model.states[916]))
    assert len(gained) == 1
    n = phi_gradient(model.constraints[gained[0]].params, np.atleast_2d(x))[0][:2]
    n = n / np.linalg.norm(n)
    side = "left" if model.constraints[gained[0]].params.type.startswith("h") else "right"
    other = "right" if side == "left" else "left"
    dec.GetInputPort(f"{other}_wrench").FixValue(context, [0.0, 0.0, 0.0])
    dec.GetInputPort(f"{side}_wrench").FixValue(context, [0.01, -0.01, 0.0])   # nothing pushes yet
    dec.GetInputPort("contact_state").FixValue(context, [36634.0])
    simulator.AdvanceTo(0.5)
    assert dec.progress(context).index == 0 and dec.outcome(context) is None
    # the support's reaction on the spindle along the new contact's normal: the sensor reads its negation
    dec.GetInputPort(f"{side}_wrench").FixValue(context, [*(-1.0 * n), 0.0])
    simulator.AdvanceTo(context.get_time() + 0.03)
    assert dec.progress(context).index == 0          # felt, but not yet for the event hold
    simulator.AdvanceTo(context.get_time() + 0.05)
    assert dec.progress(context).index == 1


def test_parallel_contacts_share_their_supports_load(two_commands):
    """Two contacts of one support along (nearly) one normal carry the pair's load each; contacts at
    an angle split it by least squares."""
    from pbd_drake.systems.support_registration import carried_loads
    from pbd_drake.task.contacts import phi_gradient

    model, _, a, _ = two_commands
    x = np.atleast_2d(a.position.X[0])
    labels = sorted(model.constraints)
    normal = {lab: phi_gradient(model.constraints[lab].params, x)[0][:2] for lab in labels}
    normal = {lab: n / np.linalg.norm(n) for lab, n in normal.items()}
    side = {lab: ContactType.of_label(lab).support
            for lab in labels}
    pairs = [(p, q) for p in labels for q in labels if p < q and side[p] == side[q]]
    parallel = next((p, q) for p, q in pairs if normal[p] @ normal[q] > np.cos(np.radians(2.0)))
    angled = next((p, q) for p, q in pairs if abs(normal[p] @ normal[q]) < 0.5)
    for (p, q), load in ((parallel, 2.0 * normal[parallel[0]]),
                         (angled, 1.5 * normal[angled[0]] + 0.7 * normal[angled[1]])):
        loads = np.zeros((2, 3))
        loads[0 if side[p] == "left_support" else 1, :2] = -load
        carried = carried_loads(model, [p, q], x[0], loads)
        if (p, q) == parallel:
            assert carried[p] == pytest.approx(carried[q]) and carried[p] == pytest.approx(2.0, rel=0.01)
        else:
            assert carried[p] == pytest.approx(1.5, abs=1e-9) and carried[q] == pytest.approx(0.7, abs=1e-9)


def test_dec_holds_a_state_that_makes_part_of_the_next_event(two_commands):
    """In 1203 (the body's back corner on the right rebate's bottom) toward 36634 (and its front
    corner on the wall), the monitor reporting 916 (the front corner on the wall, the back corner
    seen off the bottom) is part of the next event made: with ``confirm_load`` the process counts
    as still in 1203 and the command plays on; without it, 916 is an unexpected state."""
    from pbd_drake.task.contacts import phi_gradient

    model, _, a, _ = two_commands
    assert set(model.states[916]) < set(model.states[36634]) and not set(model.states[916]) <= set(model.states[1203])
    gained = sorted(set(model.states[916]) - set(model.states[1203]))
    x = a.position.X[0]
    n = phi_gradient(model.constraints[gained[0]].params, np.atleast_2d(x))[0][:2]
    push = [*(-2.0 * n / np.linalg.norm(n)), 0.0]
    outcomes = {}
    for confirm in (0.3, 0.0):
        dec, simulator, context = make_dec(two_commands, commands={(1203, None, 36634): "a", (36634, 1203, 1): "b"},
                                           path=(1203, 36634, 1), constraint_sets=model.states, cspace=model,
                                           confirm_load=confirm, unexpected_hold_s=0.1)
        dec.GetInputPort("left_wrench").FixValue(context, [0.0, 0.0, 0.0])
        dec.GetInputPort("right_wrench").FixValue(context, push)
        dec.GetInputPort("contact_state").FixValue(context, [916.0])
        simulator.AdvanceTo(0.5)
        outcomes[confirm] = (dec.progress(context).index, dec.outcome(context))
    assert outcomes[0.3] == (0, None)
    assert outcomes[0.0][1].startswith("unexpected state 916 in state 1203")


@pytest.mark.parametrize("alternate_key, expected_path, expected_index", [
    ((916, None, 36634), (916, 36634, 1), 0),    # 916 stands in for the current state, 1203
    ((916, 1203, 1), (1203, 916, 1), 1),         # for the next one, 36634
])
def test_dec_takes_an_alternate_route_the_skill_holds_a_command_for(two_commands, alternate_key, expected_path,
                                                                  expected_index):
    """With ``alternates``, an off-path state whose new contact is felt and for which the skill
    holds a command toward the path's next state (or, entered from the current state, toward
    the state after it) takes that state's place on the path, and its command plays from the
    measured pose; not felt, or without ``alternates``, it does not."""
    from pbd_drake.task.contacts import phi_gradient

    model, _, a, _ = two_commands
    gained = sorted(set(model.states[916]) - set(model.states[1203]))
    x = a.position.X[len(a.position.X) // 2]
    n = phi_gradient(model.constraints[gained[0]].params, np.atleast_2d(x))[0][:2]
    felt = [*(-2.0 * n / np.linalg.norm(n)), 0.0]
    results = {}
    for alternates, push in ((True, felt), (True, [0.0, 0.0, 0.0]), (False, felt)):
        dec, simulator, context = make_dec(two_commands, path=(1203, 36634, 1), constraint_sets=model.states,
                                           commands={(1203, None, 36634): "b", (36634, 1203, 1): "b",
                                                     alternate_key: "a"},
                                           cspace=model, confirm_load=0.3, alternates=alternates,
                                           event_hold_s=0.05, unexpected_hold_s=0.1)
        dec.GetInputPort("left_wrench").FixValue(context, [0.0, 0.0, 0.0])
        dec.GetInputPort("right_wrench").FixValue(context, push)
        dec.GetInputPort("measured_pose").FixValue(context, x)
        dec.GetInputPort("contact_state").FixValue(context, [916.0])
        simulator.AdvanceTo(0.5)
        p = dec.progress(context)
        results[alternates, push is felt] = (dec._path(context, p), p.index, p.alternates, dec.outcome(context))
        if alternates and push is felt:
            assert p.since == pytest.approx(0.05, abs=2.0 / RATE)   # taken once reported for event_hold_s
            timed = TimedCommand.of(a, model.characteristic_length)
            # the alternate's command, joined at its point nearest the pose, went on from there
            assert np.allclose(dec.GetOutputPort("setpoint").Eval(context)[:3],
                               timed.at(p.joined + 0.01 * (0.5 - p.since))[:3], atol=1e-9)
    assert results[True, True][:3] == (expected_path, expected_index, 1)
    assert results[True, True][3] is None
    # not felt: held where it was (916 is part of 36634's contacts, so it counts as 1203)
    assert results[True, False][:3] == ((1203, 36634, 1), 0, 0)
    assert results[False, True][:3] == ((1203, 36634, 1), 0, 0)



def _push_along(model, label, x, size):
    """A support sensor's reading [Fy, Fz, T] when its reaction on the spindle is ``size`` [N] along
    learned constraint ``label``'s normal at ``x`` (the sensor reads the negation)."""
    from pbd_drake.task.contacts import phi_gradient

    n = phi_gradient(model.constraints[label].params, np.atleast_2d(x))[0][:2]
    return [*(-size * n / np.linalg.norm(n)), 0.0]


def test_dec_takes_an_event_felt_on_its_support_before_the_monitor_reports_it(two_commands):
    """With ``felt_event_s``, 916 → 36634 (the body's back corner onto the right rebate's bottom) is
    taken once its new contact has pushed its support along its learned normal for that long while
    the monitor still reports 916; a push across that normal (friction along the held wall) or one
    shorter than the hold is not the event; the goal's event is never taken by force alone."""
    model, _, a, b = two_commands
    x = a.position.X[-1]
    gained = sorted(set(model.states[36634]) - set(model.states[916]))
    side = "left" if model.constraints[gained[0]].params.type.startswith("h") else "right"
    other = "right" if side == "left" else "left"
    along = _push_along(model, gained[0], x, 2.0)
    across = [along[1], -along[0], 0.0]
    dec, simulator, context = make_dec(two_commands, constraint_sets=model.states, cspace=model, confirm_load=0.3,
                                       felt_event_s=0.25)
    dec.GetInputPort("measured_pose").FixValue(context, x)
    dec.GetInputPort(f"{other}_wrench").FixValue(context, [0.0, 0.0, 0.0])
    dec.GetInputPort(f"{side}_wrench").FixValue(context, across)
    simulator.AdvanceTo(0.5)
    assert dec.progress(context).index == 0 and dec.progress(context).felt_since is None
    dec.GetInputPort(f"{side}_wrench").FixValue(context, along)
    simulator.AdvanceTo(0.7)                                     # 0.2 s felt: not yet
    assert dec.progress(context).index == 0 and dec.progress(context).felt_since is not None
    simulator.AdvanceTo(0.8)
    p = dec.progress(context)
    assert p.index == 1 and dec.command_key(context) == (36634, 916, 1) and dec.outcome(context) is None
    assert p.visited[-1] == 916                                  # the monitor's word is kept as it was
    # the goal's contact pushes its support, the monitor still reports 916: no goal by force
    goal_new = sorted(set(model.states[1]) - set(model.states[36634]))
    goal_side = "left" if model.constraints[goal_new[0]].params.type.startswith("h") else "right"
    loads = {"left": [0.0, 0.0, 0.0], "right": [0.0, 0.0, 0.0]}
    loads[goal_side] = _push_along(model, goal_new[0], b.position.X[-1], 3.0)
    for s, w in loads.items():
        dec.GetInputPort(f"{s}_wrench").FixValue(context, w)
    simulator.AdvanceTo(1.5)
    assert dec.progress(context).index == 1 and dec.outcome(context) is None


def test_dec_holds_a_state_whose_contacts_the_monitor_misses_while_they_are_felt(two_commands):
    """With ``felt_event_s``, in 36634 the monitor reporting 1203 (36634 without the front corner on
    the right rebate's wall, off the path) is held as 36634 while that contact still pushes its
    support along its normal; once it does not, 1203 is an unexpected state."""
    model, _, _, b = two_commands
    assert set(model.states[1203]) < set(model.states[36634])
    missing = sorted(set(model.states[36634]) - set(model.states[1203]))
    gained = sorted(set(model.states[36634]) - set(model.states[916]))
    x = b.position.X[0]
    dec, simulator, context = make_dec(two_commands, constraint_sets=model.states, cspace=model, confirm_load=0.3,
                                       felt_event_s=0.25, unexpected_hold_s=0.1)
    both = np.add(_push_along(model, missing[0], x, 3.0), _push_along(model, gained[0], x, 2.0))
    dec.GetInputPort("left_wrench").FixValue(context, [0.0, 0.0, 0.0])
    dec.GetInputPort("right_wrench").FixValue(context, both)     # both the right support's contacts push
    dec.GetInputPort("measured_pose").FixValue(context, x)
    dec.GetInputPort("contact_state").FixValue(context, [36634.0])
    simulator.AdvanceTo(0.2)
    assert dec.progress(context).index == 1
    dec.GetInputPort("contact_state").FixValue(context, [1203.0])
    simulator.AdvanceTo(0.8)
    assert dec.progress(context).index == 1 and dec.outcome(context) is None
    dec.GetInputPort("right_wrench").FixValue(context, _push_along(model, gained[0], x, 2.0))   # the wall's push gone
    simulator.AdvanceTo(1.0)
    assert dec.outcome(context).startswith("unexpected state 1203 in state 36634")


def test_dec_moves_a_command_that_makes_contacts_with_their_supports_toward_its_end(two_commands):
    """With ``made_shift``, 916 → 36634's setpoint moves, from the joined point to the command's end,
    from 916's supports' mean translation (one contact on each) to that of the supports of the
    contact it makes (the right support's alone)."""
    model, _, a, _ = two_commands
    shift = np.array([0.001, -0.0004, 0.0, -0.0006, 0.0008, 0.0])
    gained = sorted(set(model.states[36634]) - set(model.states[916]))
    made = shift[0:2] if support_of_type(label_type(gained[0])) == "left_support" else shift[3:5]
    held = np.mean([shift[0:2] if support_of_type(label_type(lab)) == "left_support" else shift[3:5]
                    for lab in model.states[916]], axis=0)
    speed = 0.01
    end = TimedCommand.of(a, model.characteristic_length).length / speed
    moves = {}
    for made_shift in (False, True):
        for connected in (False, True):
            dec, simulator, context = make_dec(two_commands, speed=speed, constraint_sets=model.states,
                                               made_shift=made_shift)
            if connected:
                dec.GetInputPort("support_displacement").FixValue(context, shift)
            out = []
            for t in (1.0 / RATE, 0.5 * end, end + 0.1):
                simulator.AdvanceTo(t)
                out.append(dec.GetOutputPort("setpoint").Eval(context)[:2].copy())
            moves.setdefault(made_shift, []).append(np.array(out))
    plain, moved = moves[False]
    np.testing.assert_allclose(moved - plain, [held] * 3, atol=1e-12)      # with its state's throughout
    plain, moved = moves[True]
    d = moved - plain
    np.testing.assert_allclose(d[0], held, atol=2e-5)                     # at the joined point
    np.testing.assert_allclose(d[2], made, atol=1e-12)                    # at its end
    assert np.linalg.norm(d[1] - 0.5 * (held + made)) < 0.2 * np.linalg.norm(made - held)



def _follow(dec, simulator, context, delta, until, step=0.025):
    """The spindle following the setpoint (its compression at ``delta``) up to time ``until``: no stop."""
    t = context.get_time()
    while t < until - 1e-9:
        t = min(until, t + step)
        setpoint = dec.GetOutputPort("setpoint").Eval(context)
        dec.GetInputPort("measured_pose").FixValue(context, np.concatenate([setpoint[:3], [delta]]))
        simulator.AdvanceTo(t)


def _hold_back(dec, context, timed, rho, delta, by=0.002):
    """The spindle stopped ``by`` [m] (C-space metric) behind the setpoint along the guarded way."""
    w = np.array([1.0, 1.0, rho])
    setpoint = dec.GetOutputPort("setpoint").Eval(context)
    held_back = setpoint[:3] - by * timed.advance / np.linalg.norm(timed.advance * w)
    dec.GetInputPort("measured_pose").FixValue(context, np.concatenate([held_back, [delta]]))


def test_dec_takes_the_goal_only_once_the_spindle_is_stopped_on_its_way(two_commands):
    """With ``goal_lag``, the goal the monitor reports (its lip contact load-confirmed) is taken only
    once the guarded goal command's setpoint is that far ahead of the measured pose along the way
    it goes on: a head sliding on toward the lip drags the support as the lip's push would. With
    ``felt_event_s`` as well, the stop and the lip contact's load take the goal without the
    monitor's report."""
    model, _, _, b = two_commands
    rho = model.characteristic_length
    gained = sorted(set(model.states[36634]) - set(model.states[916]))
    goal_new = sorted(set(model.states[1]) - set(model.states[36634]))
    side = "left" if model.constraints[goal_new[0]].params.type.startswith("h") else "right"
    timed = TimedCommand.of(b, rho, guard=0.004)                # as the controller times it (no normals given)
    for report in (1.0, 36634.0):
        dec, simulator, context = make_dec(two_commands, constraint_sets=model.states, cspace=model, confirm_load=0.3,
                                           felt_event_s=0.25 if report == 36634.0 else 0.0, goal_lag=0.001,
                                           guard=0.004)
        x = b.position.X[0]
        loads = {"left": np.zeros(3), "right": np.zeros(3)}
        loads["left" if model.constraints[gained[0]].params.type.startswith("h") else "right"] += \
            _push_along(model, gained[0], x, 2.0)
        loads[side] += _push_along(model, goal_new[0], x, 2.0)
        for s, v in loads.items():
            dec.GetInputPort(f"{s}_wrench").FixValue(context, v)
        dec.GetInputPort("measured_pose").FixValue(context, x)
        dec.GetInputPort("contact_state").FixValue(context, [36634.0])
        simulator.AdvanceTo(0.1)
        assert dec.progress(context).index == 1
        dec.GetInputPort("contact_state").FixValue(context, [report])
        _follow(dec, simulator, context, x[3], 1.1)
        assert dec.outcome(context) is None
        _hold_back(dec, context, timed, rho, x[3])
        simulator.AdvanceTo(1.5)
        assert dec.outcome(context) == "goal"


@pytest.mark.parametrize("stall_events", [False, True])
def test_dec_takes_an_event_its_push_cannot_show_once_the_spindle_is_stopped_on_its_way(two_commands,
                                                                                       stall_events):
    """With ``stall_events``, an event that makes a contact whose push the supports' sensors cannot
    tell apart (two parallel contacts with one support share one push; friction tilts it past
    ``felt_angle``) is taken, as the goal is, once the guarded command's setpoint is ``goal_lag``
    ahead of the measured pose along its way and the new contact carries ``felt_load``: the
    spindle is stopped there. A spindle that follows the setpoint is not; without ``stall_events``
    neither is taken."""
    model, _, a, _ = two_commands
    rho = model.characteristic_length
    gained = sorted(set(model.states[36634]) - set(model.states[916]))
    side = side_of(gained[0])
    other = "right" if side == "left" else "left"
    x = a.position.X[0]
    along = np.array(_push_along(model, gained[0], x, 3.0)[:2])
    tilt = np.radians(50.0)                                   # past felt_angle (35°): all_push cannot tell
    c, s = np.cos(tilt), np.sin(tilt)
    tilted = [*(np.array([[c, -s], [s, c]]) @ along), 0.0]
    dec, simulator, context = make_dec(two_commands, constraint_sets=model.states, cspace=model, confirm_load=0.3,
                                       felt_event_s=0.25, goal_lag=0.001, guard=0.004, stall_events=stall_events)
    dec.GetInputPort(f"{other}_wrench").FixValue(context, [0.0, 0.0, 0.0])
    dec.GetInputPort(f"{side}_wrench").FixValue(context, tilted)
    timed = TimedCommand.of(a, rho, guard=0.004)
    _follow(dec, simulator, context, x[3], 1.0)
    assert dec.progress(context).index == 0 and dec.outcome(context) is None
    _hold_back(dec, context, timed, rho, x[3])
    simulator.AdvanceTo(1.4)
    assert dec.progress(context).index == (1 if stall_events else 0) and dec.outcome(context) is None
    assert dec.progress(context).visited[-1] == 916              # the monitor's word is kept as it was


def test_dec_tries_a_guarded_command_again_across_its_way_when_nothing_is_met(two_commands):
    """With ``search_tries``, a guarded command whose guard is played out with the spindle following
    the setpoint (nothing met: the contact is further or elsewhere than demonstrated) is tried
    again, after ``search_hold_s``, from ``search_back`` before its end, moved across its way by
    ``search_step`` times 1, then −1, 2, −2; after the last try it is held. Once the event comes,
    the found offset moves the next command too, less what the registration has estimated since of
    the support of the contact it found, along it."""
    from pbd_drake.systems.command_search import search_direction

    model, _, a, _ = two_commands
    rho = model.characteristic_length
    gained = sorted(set(model.states[36634]) - set(model.states[916]))
    support = 0 if side_of(gained[0]) == "left" else 1
    dec, simulator, context = make_dec(two_commands, constraint_sets=model.states, cspace=model, guard=0.004,
                                       goal_lag=0.001, search_tries=4, search_step=0.001, search_hold_s=0.5,
                                       search_back=0.005)
    dec.GetInputPort("support_displacement").FixValue(context, np.zeros(6))
    timed = TimedCommand.of(a, rho, guard=0.004)
    across = search_direction(timed.advance)
    x = a.position.X[0]

    def follow(until):
        _follow(dec, simulator, context, x[3], until, step=0.02)

    def follow_until(done, most=10.0):
        end = context.get_time() + most
        while not done(dec.progress(context)) and context.get_time() < end:
            follow(context.get_time() + 0.02)
        assert done(dec.progress(context))

    follow_until(lambda p: p.spent_since is not None)           # the guard played out, nothing met
    spent = dec.progress(context).spent_since
    follow(spent + 0.45)
    assert dec.progress(context).searches == 0                  # not yet for search_hold_s
    offsets = []
    for k in range(4):
        follow_until(lambda p, k=k: p.searches == k + 1)
        p = dec.progress(context)
        assert p.index == 0 and dec.outcome(context) is None and p.entry is not None
        offsets.append(np.asarray(p.offset))
    assert context.get_time() > spent + 0.5
    np.testing.assert_allclose(offsets, [f * 0.001 * across for f in (1, -1, 2, -2)], atol=1e-12)
    follow(context.get_time() + 8.0)
    assert dec.progress(context).searches == 4                  # no fifth try
    # the event: the offset goes on with the next command, less the registration's estimate since
    dec.GetInputPort("contact_state").FixValue(context, [36634.0])
    follow(context.get_time() + 0.2)
    assert dec.progress(context).index == 1
    before = dec.GetOutputPort("setpoint").Eval(context)[:2].copy()
    moved = np.zeros(6)
    moved[3 * support:3 * support + 2] = -0.0015 * across       # registered 1.5 of the 2 mm found
    dec.GetInputPort("support_displacement").FixValue(context, moved)   # read at once (the shift at the next sample)
    after = dec.GetOutputPort("setpoint").Eval(context)[:2]
    np.testing.assert_allclose(after - before, 0.0015 * across, atol=1e-12)


@pytest.mark.parametrize("search_stopped", [False, True])
def test_dec_tries_again_a_guarded_command_stopped_short_without_its_event_only_with_search_stopped(
        two_commands, search_stopped):
    """A guarded command whose guard is played out with the spindle stopped ``goal_lag`` short of
    the setpoint along its way, and no event (something else met stops it), is held there
    without ``search_stopped``; with it, it is tried again after ``search_hold_s`` as when
    nothing is met."""
    model, _, a, _ = two_commands
    rho = model.characteristic_length
    dec, simulator, context = make_dec(two_commands, constraint_sets=model.states, cspace=model, guard=0.004,
                                       goal_lag=0.001, search_tries=4, search_step=0.001, search_hold_s=0.5,
                                       search_back=0.005, search_stopped=search_stopped)
    dec.GetInputPort("support_displacement").FixValue(context, np.zeros(6))
    timed = TimedCommand.of(a, rho, guard=0.004)
    x = a.position.X[0]
    end = context.get_time() + 10.0
    while dec.progress(context).spent_since is None and context.get_time() < end:    # to the guard's end
        _follow(dec, simulator, context, x[3], context.get_time() + 0.02, step=0.02)
    assert dec.progress(context).spent_since is not None
    _hold_back(dec, context, timed, rho, x[3])                  # stopped 2 mm short: something met
    simulator.AdvanceTo(context.get_time() + 0.3)
    assert dec.progress(context).searches == 0
    simulator.AdvanceTo(context.get_time() + 0.5)
    p = dec.progress(context)
    assert p.index == 0 and dec.outcome(context) is None
    assert p.searches == (1 if search_stopped else 0)
    if search_stopped:
        np.testing.assert_allclose(p.entry, dec.GetInputPort("measured_pose").Eval(context)[:3], atol=0)


def test_dec_holds_the_goal_where_it_was_taken_for_goal_settle_s_before_the_run_ends(two_commands):
    """With ``goal_settle_s``, the goal taken is held: the setpoint stays at the pose measured when
    it was taken, with the last command's force, whatever the spindle does after, and the run
    ends as a goal once that time has passed. Without it (the thesis) the run ends at once."""
    model, _, _, b = two_commands
    x = b.position.X[-1]
    for settle in (0.0, 0.25):
        dec, simulator, context = make_dec(two_commands, goal_settle_s=settle)
        dec.GetInputPort("contact_state").FixValue(context, [36634.0])
        simulator.AdvanceTo(0.1)
        assert dec.progress(context).index == 1
        dec.GetInputPort("measured_pose").FixValue(context, x)
        dec.GetInputPort("contact_state").FixValue(context, [1.0])
        simulator.AdvanceTo(0.2)
        if settle == 0.0:
            assert dec.outcome(context) == "goal"
            continue
        p = dec.progress(context)
        assert dec.outcome(context) is None and p.mode is Mode.SETTLING
        taken = p.since
        np.testing.assert_allclose(p.held, x[:3], atol=0)
        moved = x + [0.001, -0.001, 0.01, 0.0]                  # the spindle moves on, the monitor loses the goal
        dec.GetInputPort("measured_pose").FixValue(context, moved)
        dec.GetInputPort("contact_state").FixValue(context, [36634.0])
        simulator.AdvanceTo(taken + settle - 0.02)
        assert dec.outcome(context) is None
        np.testing.assert_allclose(dec.GetOutputPort("setpoint").Eval(context), np.concatenate([x[:3], b.force.F[-1]]),
                                   atol=1e-12)
        simulator.AdvanceTo(taken + settle + 0.02)
        assert dec.outcome(context) == "goal"
