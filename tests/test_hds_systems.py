"""The HDS's discrete elements as LeafSystems, each alone: fixed inputs, evaluated outputs, fired events."""

from itertools import pairwise
from types import SimpleNamespace

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from pbd_drake.learning.command_set import CommandSet
from pbd_drake.learning.identification import label_type
from pbd_drake.learning.pipeline import automaton_from
from pbd_drake.learning.strategy import PRESETS, select_path
from pbd_drake.systems.timed_command import TimedCommand
from pbd_drake.systems.event_path_planner import EventPathPlanner
from pbd_drake.systems.process_monitor import ProcessMonitor, change_triple
from pbd_drake.task.contacts import support_of_type

from hds_fixtures import RATE, make_dec


def run_monitor(system, poses, wrenches):
    """Feed one sample per period; the reported state and triple after each."""
    simulator = Simulator(system)
    context = simulator.get_mutable_context()
    pose_in, wrench_in = system.GetInputPort("pose"), system.GetInputPort("wrench")
    pose_in.FixValue(context, poses[0])
    wrench_in.FixValue(context, wrenches[0])
    simulator.Initialize()
    states, triples = [], []
    for i, (x, w) in enumerate(zip(poses, wrenches, strict=True)):
        pose_in.FixValue(context, x)
        wrench_in.FixValue(context, w)
        simulator.AdvanceTo(i / RATE + 1e-9)    # fires the update at i / RATE
        states.append(int(system.GetOutputPort("contact_state").Eval(context)[0]))
        triples.append(system.GetOutputPort("triple").Eval(context)[0])
    return states, triples


def test_learned_monitor_matches_the_batch_filter(hds_learned):
    recordings, cspace, _, monitor = hds_learned
    r = recordings[5]                       # held out of the monitor's training
    n = 700
    system = ProcessMonitor.learned(cspace.model, monitor, rate=RATE)
    states, triples = run_monitor(system, r.pose[:n], r.wrench[:n])
    assert states == monitor.track(cspace.model, r.pose[:n], r.wrench[:n]).tolist()
    changes = [i for i in range(1, n) if states[i] != states[i - 1]]
    assert changes, "no change in the first samples"
    for i in changes:                       # a triple on every change, for the new state
        t = triples[i]
        assert t.state == states[i] and t.time == pytest.approx(i / RATE, abs=1e-6)
        size = {s: len(cspace.model.states[s]) for s in (states[i - 1], states[i])}
        assert t.gl == (1 if size[states[i]] > size[states[i - 1]] else -1) or size[states[i]] == size[states[i - 1]]
    assert triples[0] is None or changes[0] == 0


def test_oracle_monitor_reproduces_the_recorded_labels(hds_learned, task):
    recordings = hds_learned[0]
    r = recordings[1]
    n = 900
    system = ProcessMonitor.oracle(task.oracle, start_state=r.metadata.free_state, debounce=r.metadata.pm_debounce,
                                   rate=RATE)
    states, _ = run_monitor(system, r.true_pose[:n], r.wrench[:n])
    recorded = r.sample_states()[:n]
    dedup = lambda seq: [s for i, s in enumerate(seq) if i == 0 or s != seq[i - 1]]  # noqa: E731
    assert dedup(states) == dedup(recorded.tolist())
    assert np.mean(np.array(states) == recorded) > 0.98


def test_change_triple():
    before, after = {"hve-1": "hve"}, {"hve-1": "hve", "bve-3": "bve"}
    t = change_triple(1.5, before, after, 42)
    assert (t.time, t.state, t.gl, t.ct) == (1.5, 42, 1, "bve")
    t = change_triple(2.0, after, before, 7)
    assert (t.gl, t.ct) == (-1, "bve")


def test_event_path_planner(hds_learned):
    _, cspace, spans, _ = hds_learned
    A = automaton_from(cspace, spans)
    system = EventPathPlanner(A, PRESETS["time"])
    context = system.CreateDefaultContext()
    path = system.GetOutputPort("desired_path").Eval(context)
    assert list(path) == select_path(A, PRESETS["time"]).states and path[0] == 2 and path[-1] == 1
    system.set_weights(context, PRESETS["demonstrations"])
    assert list(system.GetOutputPort("desired_path").Eval(context)) == select_path(A, PRESETS["demonstrations"]).states


def test_a_fixed_event_path_planner_outputs_its_route(hds_learned):
    """The avoided route is imposed as the thesis imposed its delayed path; a route of events never
    demonstrated, or one not from the start to the goal, is refused."""
    _, cspace, spans, _ = hds_learned
    A = automaton_from(cspace, spans)
    route = [2, 55, 1547, 13, 258, 5, 916, 36634, 1]                    # D1's route, loops cut out
    system = EventPathPlanner.fixed(A, route)
    assert list(system.GetOutputPort("desired_path").Eval(system.CreateDefaultContext())) == route
    with pytest.raises(ValueError, match="never demonstrated"):
        EventPathPlanner.fixed(A, [2, 916, 1])
    with pytest.raises(ValueError, match="not a demonstrated path"):
        EventPathPlanner.fixed(A, [2, 13, 258])

def test_dec_plays_out_the_command_and_switches_on_events(two_commands):
    model, _, a, b = two_commands
    speed = 0.002
    dec, simulator, context = make_dec(two_commands, speed=speed)
    setpoint = dec.GetOutputPort("setpoint")
    timed_a, timed_b = TimedCommand.of(a, model.characteristic_length), TimedCommand.of(b, model.characteristic_length)
    assert np.allclose(setpoint.Eval(context), np.concatenate([a.position.X[0, :3], a.force.F[0]]))
    simulator.AdvanceTo(0.5)
    assert np.allclose(setpoint.Eval(context), timed_a.at(speed * 0.5))
    assert dec.GetOutputPort("surface_state").Eval(context)[0] == 916
    k = len(b.position.X) // 2
    dec.GetInputPort("measured_pose").FixValue(context, b.position.X[k] + [1e-5, 0, 0, 0])
    dec.GetInputPort("contact_state").FixValue(context, [36634.0])   # the event (916, 36634), met mid-way
    simulator.AdvanceTo(0.6)
    p = dec.progress(context)
    assert p.index == 1 and dec.command_key(context) == (36634, 916, 1)
    assert dec.GetOutputPort("surface_state").Eval(context)[0] == 36634
    assert p.joined == pytest.approx(timed_b.s[k])                   # joined at the nearest point
    assert np.allclose(setpoint.Eval(context), timed_b.at(timed_b.s[k] + speed * (0.6 - p.since)))
    dec.GetInputPort("contact_state").FixValue(context, [916.0])     # a brush back: not the end
    simulator.AdvanceTo(0.9)
    assert dec.outcome(context) is None and dec.progress(context).index == 1
    dec.GetInputPort("contact_state").FixValue(context, [1.0])       # the goal
    status = simulator.AdvanceTo(1.0)
    assert status.reason() == status.ReturnReason.kReachedTerminationCondition
    assert dec.outcome(context) == "goal" and dec.progress(context).visited == (916, 36634, 916, 1)


def test_dec_moves_its_commands_with_the_registered_supports(two_commands):
    """With support_displacement connected, the setpoint is the command moved by the mean
    translation of the supports its state touches (916: one contact on each); path_states says
    where the run is on its path."""
    model = two_commands[0]
    shift = np.array([0.001, -0.0004, 0.0, -0.0006, 0.0008, 0.0])
    setpoints = []
    for connected in (False, True):
        dec, simulator, context = make_dec(two_commands, speed=0.002, constraint_sets=model.states)
        if connected:
            dec.GetInputPort("support_displacement").FixValue(context, shift)
        simulator.AdvanceTo(0.1)                                   # the move is refreshed at the sample rate
        setpoints.append(dec.GetOutputPort("setpoint").Eval(context).copy())
        assert list(dec.GetOutputPort("path_states").Eval(context)) == [916, 36634]
    plain, moved = setpoints
    sides = {support_of_type(label_type(lab)) for lab in model.states[916]}
    assert sides == {"left_support", "right_support"}
    expected = np.mean([shift[0:2] if support_of_type(label_type(lab)) == "left_support" else shift[3:5]
                        for lab in model.states[916]], axis=0)
    assert np.allclose(moved[:2] - plain[:2], expected) and np.allclose(moved[2:], plain[2:])


def test_dec_lifts_off_past_the_end_of_a_command_whose_event_leaves_contacts(two_commands):
    """Past the end of a command with a lift, the setpoint goes on along it for at most the
    overrun, on the next state's surface; without a lift, or with no overrun, it is held."""
    import copy

    model, learned, a, b = two_commands
    lifted = copy.deepcopy(a)
    lifted.position.lift = np.array([0.0, 1.0, 0.0])           # straight up, 1 m per metre
    speed, overrun = 0.01, 0.002
    for command, over, expect_lift in ((lifted, overrun, True), (lifted, 0.0, False), (a, overrun, False)):
        cs = CommandSet({(916, None, 36634): command, (36634, 916, 1): b}, {}, learned.position_parameters,
                        learned.force_parameters, learned.seed)
        dec, simulator, context = make_dec(two_commands, commands=cs, speed=speed, overrun=over)
        timed = TimedCommand.of(command, model.characteristic_length, over)
        end = timed.s[-1] / speed
        simulator.AdvanceTo(end + 0.1)                       # 1 mm past the end: lifting
        P = dec.GetOutputPort("setpoint").Eval(context)
        surface = dec.GetOutputPort("surface_state").Eval(context)[0]
        if expect_lift:
            rise = speed * (context.get_time() - end)
            np.testing.assert_allclose(P[:3], command.position.X[-1, :3] + [0, rise, 0], atol=speed / RATE + 1e-9)
            assert surface == 36634                          # the contacts to be left are not held
            simulator.AdvanceTo(end + 1.0)                   # at most the overrun
            P = dec.GetOutputPort("setpoint").Eval(context)
            np.testing.assert_allclose(P[:3], command.position.X[-1, :3] + [0, overrun, 0], atol=1e-12)
        else:
            np.testing.assert_allclose(P[:3], command.position.X[-1, :3], atol=1e-12)
            assert surface == 916
        np.testing.assert_allclose(P[3:], command.force.F[-1], atol=1e-12)


def test_dec_lifts_on_slowly_past_the_overrun_with_a_lift_guard(two_commands):
    """With ``lift_guard``, a lift whose event has not happened waits at the overrun for
    ``lift_hold_s`` and then goes on along the lift at ``guard_slow`` times the speed for at most
    ``lift_guard`` more, still on the next state's surface; the event then ends it as ever."""
    import copy

    model, learned, a, b = two_commands
    lifted = copy.deepcopy(a)
    lifted.position.lift = np.array([0.0, 1.0, 0.0])
    speed, overrun, more, slow, hold = 0.01, 0.002, 0.003, 0.25, 0.5
    cs = CommandSet({(916, None, 36634): lifted, (36634, 916, 1): b}, {}, learned.position_parameters,
                    learned.force_parameters, learned.seed)
    dec, simulator, context = make_dec(two_commands, commands=cs, speed=speed, overrun=overrun, lift_guard=more,
                                       guard_slow=slow, lift_hold_s=hold)
    timed = TimedCommand.of(lifted, model.characteristic_length, overrun, slow=slow, lift_guard=more,
                            lift_wait=hold * speed)
    assert timed.lifts and timed.lift_guard == more and not timed.guarded
    at_overrun = (timed.s[-1] + overrun) / speed
    simulator.AdvanceTo(at_overrun + 0.4)                     # waiting at the overrun
    P = dec.GetOutputPort("setpoint").Eval(context)
    np.testing.assert_allclose(P[:3], lifted.position.X[-1, :3] + [0, overrun, 0], atol=1e-12)
    simulator.AdvanceTo(at_overrun + hold + 0.4)              # 0.4 s past the wait, a quarter as fast
    P = dec.GetOutputPort("setpoint").Eval(context)
    rise = overrun + slow * speed * (context.get_time() - at_overrun - hold)
    np.testing.assert_allclose(P[:3], lifted.position.X[-1, :3] + [0, rise, 0], atol=slow * speed / RATE + 1e-9)
    assert overrun < rise < overrun + more
    assert dec.GetOutputPort("surface_state").Eval(context)[0] == 36634
    simulator.AdvanceTo(at_overrun + 5.0)                     # at most the overrun and the lift guard
    P = dec.GetOutputPort("setpoint").Eval(context)
    np.testing.assert_allclose(P[:3], lifted.position.X[-1, :3] + [0, overrun + more, 0], atol=1e-12)
    dec.GetInputPort("contact_state").FixValue(context, [36634.0])   # the event: the next command plays
    simulator.AdvanceTo(context.get_time() + 0.2)
    assert dec.progress(context).index == 1


def test_a_lift_guard_needs_a_lift_and_an_overrun():
    """``TimedCommand.of`` keeps ``lift_guard`` (and its wait) only for a command that lifts with an
    overrun; ``arc`` waits at the overrun and then slows only there."""
    X = np.zeros((11, 4))
    X[:, 0] = np.linspace(0.0, 0.01, 11)
    lift = np.array([0.0, 1.0, 0.0])
    command = SimpleNamespace(position=SimpleNamespace(X=X, lift=lift), force=SimpleNamespace(F=np.zeros((11, 3))))
    timed = TimedCommand.of(command, 0.02, 0.002, slow=0.25, lift_guard=0.003, lift_wait=0.005)
    assert timed.arc(0.0, 0.011) == pytest.approx(0.011)
    assert timed.arc(0.0, 0.016) == pytest.approx(0.012)                 # waiting
    assert timed.arc(0.0, 0.021) == pytest.approx(0.012 + 0.25 * 0.004)
    np.testing.assert_allclose(timed.at(0.1)[:3], [0.01, 0.005, 0.0])
    assert TimedCommand.of(command, 0.02, 0.0, slow=0.25, lift_guard=0.003).lift_guard == 0.0
    flat = SimpleNamespace(position=SimpleNamespace(X=X, lift=np.zeros(3)), force=command.force)
    assert TimedCommand.of(flat, 0.02, 0.002, slow=0.25, lift_guard=0.003).lift_guard == 0.0


def test_dec_guards_a_command_whose_event_only_makes_contacts(two_commands):
    """916 → 36634 makes a contact and breaks none: past the command's end the setpoint goes on
    along the command's last direction, at the guard's share of the speed, for at most the
    guard, position-controlled in 916 (surface_state stays); without the learned constraint
    sets (nothing says the event makes contacts only), or with no guard, it is held."""
    model, _, a, _ = two_commands
    assert set(model.states[916]) < set(model.states[36634])
    speed, guard, slow = 0.01, 0.002, 0.5
    rho = model.characteristic_length
    timed = TimedCommand.of(a, rho, guard=guard, slow=slow)
    assert timed.guarded and np.linalg.norm(timed.advance * [1, 1, rho]) == pytest.approx(1.0)
    chord = a.position.X[-1, :3] - a.position.X[-2, :3]
    assert np.dot(timed.advance, chord) > 0.99 * np.linalg.norm(timed.advance) * np.linalg.norm(chord)
    end = timed.length / speed
    for sets, g, guarded in ((model.states, guard, True), (None, guard, False), (model.states, 0.0, False)):
        dec, simulator, context = make_dec(two_commands, speed=speed, constraint_sets=sets, guard=g,
                                           guard_slow=slow, guard_zone=0.0)
        simulator.AdvanceTo(end + 0.1)
        P = dec.GetOutputPort("setpoint").Eval(context)
        assert dec.GetOutputPort("surface_state").Eval(context)[0] == 916
        if guarded:
            past = slow * speed * (context.get_time() - end)
            np.testing.assert_allclose(P[:3], a.position.X[-1, :3] + past * timed.advance, atol=speed / RATE)
            simulator.AdvanceTo(end + 5.0)                   # at most the guard
            P = dec.GetOutputPort("setpoint").Eval(context)
            np.testing.assert_allclose(P[:3], a.position.X[-1, :3] + guard * timed.advance, atol=1e-12)
        else:
            np.testing.assert_allclose(P[:3], a.position.X[-1, :3], atol=1e-12)
        np.testing.assert_allclose(P[3:], a.force.F[-1], atol=1e-12)


def test_a_guarded_command_slows_over_its_last_stretch():
    """``TimedCommand.arc``: full speed until ``slow_zone`` before the end, then ``slow`` times as
    fast, past the end too; a command joined inside the zone is slow from where it was joined."""
    X = np.zeros((11, 4))
    X[:, 0] = np.linspace(0.0, 0.01, 11)                     # 10 mm along y
    command = SimpleNamespace(position=SimpleNamespace(X=X, lift=np.zeros(3)),
                              force=SimpleNamespace(F=np.zeros((11, 3))))
    timed = TimedCommand.of(command, 0.02, guard=0.003, slow=0.25, slow_zone=0.002)
    assert timed.arc(0.0, 0.005) == pytest.approx(0.005)
    assert timed.arc(0.0, 0.010) == pytest.approx(0.008 + 0.25 * 0.002)
    assert timed.arc(0.009, 0.004) == pytest.approx(0.009 + 0.25 * 0.004)
    np.testing.assert_allclose(timed.advance, [1.0, 0.0, 0.0])
    np.testing.assert_allclose(timed.at(0.02)[:3], [0.013, 0.0, 0.0])   # the guard's 3 mm at most
    plain = TimedCommand.of(command, 0.02)
    assert not plain.guarded and plain.arc(0.0, 0.010) == pytest.approx(0.010)


def test_dec_takes_an_event_only_once_it_has_lasted_the_event_hold(two_commands):
    """With ``event_hold_s``, a next state that the monitor reports for less than the hold is a
    flicker (the command plays on); one that lasts the hold is the event."""
    dec, simulator, context = make_dec(two_commands, event_hold_s=0.05)
    simulator.AdvanceTo(0.2)
    dec.GetInputPort("contact_state").FixValue(context, [36634.0])
    simulator.AdvanceTo(0.23)                                    # 30 ms: not yet
    dec.GetInputPort("contact_state").FixValue(context, [916.0])
    simulator.AdvanceTo(0.3)
    p = dec.progress(context)
    assert p.index == 0 and p.pending == 0 and dec.command_key(context) == (916, None, 36634)
    assert p.visited == (916, 36634, 916)                        # the monitor's reports are kept
    dec.GetInputPort("contact_state").FixValue(context, [36634.0])
    simulator.AdvanceTo(0.34)
    assert dec.progress(context).index == 0
    simulator.AdvanceTo(0.4)                                     # lasted 50 ms: the event
    p = dec.progress(context)
    assert p.index == 1 and dec.command_key(context) == (36634, 916, 1)
    assert 0.35 - 1e-9 <= p.since <= 0.36


def test_dec_approaches_the_joined_point_straight_instead_of_jumping(two_commands):
    """With ``approach``, the setpoint goes from the measured pose at the event to the next
    command's nearest point at the command speed, then along the command."""
    model, _, a, b = two_commands
    speed = 0.002
    dec, simulator, context = make_dec(two_commands, speed=speed, approach=True)
    simulator.AdvanceTo(0.2)
    k = len(b.position.X) // 2
    offset = np.array([0.0, 5e-4, 0.0, 0.0])                     # 0.5 mm off the command
    dec.GetInputPort("measured_pose").FixValue(context, b.position.X[k] + offset)
    dec.GetInputPort("contact_state").FixValue(context, [36634.0])
    simulator.AdvanceTo(0.21)
    p = dec.progress(context)
    timed_b = TimedCommand.of(b, model.characteristic_length)
    assert p.index == 1 and p.approach == pytest.approx(5e-4, rel=1e-6) and p.joined == pytest.approx(timed_b.s[k])
    setpoint = dec.GetOutputPort("setpoint")
    start = b.position.X[k, :3] + offset[:3]
    travelled = speed * (context.get_time() - p.since)
    np.testing.assert_allclose(setpoint.Eval(context)[:3], start - offset[:3] * travelled / p.approach, atol=1e-12)
    np.testing.assert_allclose(setpoint.Eval(context)[3:], b.force.F[k], atol=1e-12)
    simulator.AdvanceTo(p.since + p.approach / speed + 0.1)      # past the stretch: on the command
    np.testing.assert_allclose(setpoint.Eval(context), timed_b.at(timed_b.s[k] + speed * 0.1), atol=1e-12)
    assert np.linalg.norm(setpoint.Eval(context)[:3] - start) > 0


def test_dec_ends_on_an_unexpected_state_only_if_it_persists(two_commands):
    dec, simulator, context = make_dec(two_commands, unexpected_hold_s=0.1)
    dec.GetInputPort("contact_state").FixValue(context, [999.0])
    simulator.AdvanceTo(0.05)                                    # a flicker: not yet
    dec.GetInputPort("contact_state").FixValue(context, [916.0])
    simulator.AdvanceTo(0.2)
    assert dec.outcome(context) is None
    dec.GetInputPort("contact_state").FixValue(context, [999.0])
    status = simulator.AdvanceTo(1.0)
    assert status.reason() == status.ReturnReason.kReachedTerminationCondition
    assert dec.outcome(context).startswith("unexpected state 999 in state 916")
    assert status.FormatMessage().find("unexpected state 999") >= 0


def test_dec_holds_an_unexpected_state_longer_on_the_approach(two_commands):
    """With ``approach_hold_s``, an unexpected state in the path's first state (the approach) ends
    the run only once it has lasted that long; after the first event, ``unexpected_hold_s`` does."""
    dec, simulator, context = make_dec(two_commands, unexpected_hold_s=0.1, approach_hold_s=0.5)
    dec.GetInputPort("contact_state").FixValue(context, [999.0])
    simulator.AdvanceTo(0.3)                                     # a brush on the approach: held
    assert dec.outcome(context) is None and dec.progress(context).index == 0
    simulator.AdvanceTo(1.0)
    assert dec.outcome(context).startswith("unexpected state 999 in state 916")
    assert 0.5 - 1e-9 <= context.get_time() <= 0.52

    dec, simulator, context = make_dec(two_commands, unexpected_hold_s=0.1, approach_hold_s=0.5)
    dec.GetInputPort("contact_state").FixValue(context, [36634.0])
    simulator.AdvanceTo(0.1)
    assert dec.progress(context).index == 1                      # the first event: past the approach
    dec.GetInputPort("contact_state").FixValue(context, [999.0])
    simulator.AdvanceTo(1.0)
    assert dec.outcome(context).startswith("unexpected state 999 in state 36634")
    assert context.get_time() <= 0.25


def test_dec_times_out(two_commands):
    dec, simulator, context = make_dec(two_commands, timeout_s=0.5)
    status = simulator.AdvanceTo(2.0)
    assert status.reason() == status.ReturnReason.kReachedTerminationCondition
    assert dec.outcome(context).startswith("time-out") and context.get_time() < 0.6


def test_dec_ends_when_a_state_has_no_command(two_commands):
    dec, simulator, context = make_dec(two_commands)
    dec.GetInputPort("desired_path").FixValue(context, (916, 5, 1))  # (916, None, 5) was never learned
    status = simulator.AdvanceTo(1.0)
    assert status.reason() == status.ReturnReason.kReachedTerminationCondition
    assert dec.outcome(context) == "no command in state 916 from None to 5"


def test_dec_accepts_a_later_state_of_the_path(two_commands):
    """A state further along the path (the ones between passed within a sample) is reached, not unexpected."""
    dec, simulator, context = make_dec(two_commands, commands={(916, None, 5): "a", (36634, 5, 1): "b"},
                                       path=(916, 5, 36634, 1))
    simulator.AdvanceTo(0.05)
    dec.GetInputPort("contact_state").FixValue(context, [36634.0])   # 5 passed unseen
    simulator.AdvanceTo(0.5)
    assert dec.outcome(context) is None and dec.progress(context).index == 2
    assert dec.command_key(context) == (36634, 5, 1)


def test_dec_accepts_the_next_contacts_plus_one_but_not_for_the_goal(two_commands):
    model = two_commands[0]
    sets = {916: {"bve-4", "hve-2"}, 36634: {"bve-3", "bve-4", "hve-2"}, 1: {"bve-3", "bve-4", "hev-3", "hve-2"},
            189094: {"bev-5", "bve-4", "hve-2"}, 777: {"bve-3", "bve-4", "hev-3", "hve-2", "bev-5"}}
    dec, simulator, context = make_dec(two_commands, constraint_sets=sets)
    dec.GetInputPort("contact_state").FixValue(context, [36634.0])
    simulator.AdvanceTo(0.1)
    assert dec.progress(context).index == 1
    dec.GetInputPort("contact_state").FixValue(context, [777.0])     # the goal's contacts and one more:
    simulator.AdvanceTo(1.0)                                         # not the goal, a brush in 36634
    assert dec.outcome(context) is None and dec.progress(context).index == 1
    # from 916 (next: 36634), a state holding 36634's contacts and one more is the event
    sets[888] = sets[36634] | {"bev-5"}
    dec, simulator, context = make_dec(two_commands, constraint_sets=sets)
    dec.GetInputPort("contact_state").FixValue(context, [888.0])
    simulator.AdvanceTo(0.5)
    assert dec.outcome(context) is None and dec.progress(context).index == 1
    # a state with some of the next one's contacts but not all is not; one losing a current contact ends the run
    sets[999] = {"bve-4"}
    dec, simulator, context = make_dec(two_commands, constraint_sets=sets)
    dec.GetInputPort("contact_state").FixValue(context, [189094.0])   # 916's contacts and a brush: still 916
    simulator.AdvanceTo(0.5)
    assert dec.outcome(context) is None and dec.progress(context).index == 0
    dec.GetInputPort("contact_state").FixValue(context, [999.0])
    simulator.AdvanceTo(1.0)
    assert dec.outcome(context).startswith("unexpected state 999 in state 916")
    assert model.states[916] == ["bve-4", "hve-2"]


def test_dec_falls_back_to_an_earlier_state_of_the_path(two_commands):
    """Back in a state before the previous one: its command plays out again (σ from there); or the run ends."""
    for fall_back in (True, False):
        dec, simulator, context = make_dec(
            two_commands, commands={(916, None, 5): "a", (5, 916, 36634): "b", (36634, 5, 1): "b"},
            path=(916, 5, 36634, 1), unexpected_hold_s=0.1, fall_back=fall_back)
        for state, t in ((5.0, 0.2), (36634.0, 0.4)):
            dec.GetInputPort("contact_state").FixValue(context, [state])
            simulator.AdvanceTo(t)
        assert dec.progress(context).index == 2
        dec.GetInputPort("contact_state").FixValue(context, [916.0])      # two states back
        simulator.AdvanceTo(0.45)                                         # a flicker: nothing yet
        assert dec.progress(context).index == 2 and dec.outcome(context) is None
        simulator.AdvanceTo(0.7)
        p = dec.progress(context)
        if fall_back:
            assert p.outcome is None and p.index == 0 and p.fallbacks == 1
            assert dec.command_key(context) == (916, None, 5) and p.since == pytest.approx(0.5, abs=0.02)
        else:
            assert p.outcome.startswith("unexpected state 916 in state 36634")


def test_dec_replans_from_an_unexpected_state_when_asked(two_commands):
    """With replan, an unexpected state is handed to the planner (output replan_from); its σ from there
    becomes the rest of the path, with that state's command toward the new next state."""
    dec, simulator, context = make_dec(two_commands, commands={(916, None, 36634): "a", (36634, 916, 1): "b",
                                                               (777, 5, 1): "b"}, replan=True)
    assert dec.GetOutputPort("replan_from").Eval(context)[0] == 0
    dec.GetInputPort("contact_state").FixValue(context, [777.0])
    simulator.AdvanceTo(0.15)                                          # persisted: a new path is asked for
    assert dec.GetOutputPort("replan_from").Eval(context)[0] == 777 and dec.outcome(context) is None
    dec.GetInputPort("desired_path").FixValue(context, (777, 1))      # the planner's σ from 777
    simulator.AdvanceTo(0.2)
    p = dec.progress(context)
    assert p.path == (916, 777, 1) and p.index == 1 and p.replans == 1 and p.replan_from == 0
    assert dec.command_key(context) == (777, 916, 1)                  # entered from 916; played: (777, 5, 1)
    assert not np.isnan(dec.GetOutputPort("setpoint").Eval(context)).any()
    assert dec.GetOutputPort("surface_state").Eval(context)[0] == 777
    dec.GetInputPort("contact_state").FixValue(context, [1.0])
    simulator.AdvanceTo(0.3)
    assert dec.outcome(context) == "goal"


def test_dec_ends_when_the_planner_has_no_path_from_the_unexpected_state(two_commands):
    dec, simulator, context = make_dec(two_commands, replan=True)
    dec.GetInputPort("contact_state").FixValue(context, [777.0])
    simulator.AdvanceTo(0.15)
    dec.GetInputPort("desired_path").FixValue(context, ())            # A_D has no path from 777
    status = simulator.AdvanceTo(0.5)
    assert status.reason() == status.ReturnReason.kReachedTerminationCondition
    assert dec.outcome(context) == "unexpected state 777 in state 916 (expected 36634); no demonstrated path from it"


def test_the_planner_plans_from_the_state_it_is_given(hds_learned):
    _, cspace, spans, _ = hds_learned
    A = automaton_from(cspace, spans)
    system = EventPathPlanner(A, PRESETS["time"])
    context = system.CreateDefaultContext()
    out = system.GetOutputPort("desired_path")
    assert list(out.Eval(context)) == select_path(A, PRESETS["time"]).states          # unconnected: the start
    system.GetInputPort("from_state").FixValue(context, [55.0])
    assert list(out.Eval(context)) == select_path(A, PRESETS["time"], start=55).states and out.Eval(context)[0] == 55
    system.GetInputPort("from_state").FixValue(context, [999.0])                       # not in A_D
    assert out.Eval(context) == ()
    fixed = EventPathPlanner.fixed(A, [2, 55, 1547, 13, 258, 5, 916, 36634, 1])
    context = fixed.CreateDefaultContext()
    fixed.GetInputPort("from_state").FixValue(context, [13.0])
    assert list(fixed.GetOutputPort("desired_path").Eval(context)) == [13, 258, 5, 916, 36634, 1]
    fixed.GetInputPort("from_state").FixValue(context, [1203.0])                       # off its route
    assert fixed.GetOutputPort("desired_path").Eval(context) == ()


def test_a_replanned_path_goes_only_through_events_the_skill_has_commands_for(hds_learned):
    """With ``commanded``, the path from an unexpected state uses only those (state, next state)
    events: here the time preset's own route back to the free state is not among them, so the
    planner goes on through the lip contact's other demonstrated way in; the first path, from
    the start, is the planner's as ever. A fixed planner goes on the same way from off its route."""
    _, cspace, spans, _ = hds_learned
    A = automaton_from(cspace, spans)
    free = select_path(A, PRESETS["time"], start=55).states
    assert free[1] == 2                                         # unrestricted: back through free space
    commanded = {(u, v) for u, v in A.arcs if u != 55 or v != 2}
    system = EventPathPlanner(A, PRESETS["time"], commanded=commanded)
    context = system.CreateDefaultContext()
    out = system.GetOutputPort("desired_path")
    assert list(out.Eval(context)) == select_path(A, PRESETS["time"]).states
    system.GetInputPort("from_state").FixValue(context, [55.0])
    path = list(out.Eval(context))
    assert path[0] == 55 and path[1] != 2 and path[-1] == A.goal
    assert all(e in commanded for e in pairwise(path))
    assert path == select_path(A, PRESETS["time"], start=55, arcs=commanded).states
    fixed = EventPathPlanner.fixed(A, [2, 13, 258, 5, 916, 36634, 1], commanded=commanded)
    context = fixed.CreateDefaultContext()
    fixed.GetInputPort("from_state").FixValue(context, [55.0])
    assert list(fixed.GetOutputPort("desired_path").Eval(context))[:2] == path[:2]
