"""The HDS's discrete elements as LeafSystems, each alone: fixed inputs, evaluated outputs, fired events."""

from itertools import pairwise
from types import SimpleNamespace

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from pbd_drake.demonstration.recording import load_recordings
from pbd_drake.learning import process_monitor as pm
from pbd_drake.learning.command_set import CommandSet, synthesise
from pbd_drake.learning.identification import label_type
from pbd_drake.learning.partial_cspace import learn_cspace
from pbd_drake.learning.paths import demonstration_spans
from pbd_drake.learning.pipeline import automaton_from
from pbd_drake.learning.strategy import PRESETS, select_path
from pbd_drake.systems.controller_config import ControllerConfig
from pbd_drake.systems.discrete_event_controller import DiscreteEventController
from pbd_drake.systems.timed_command import TimedCommand
from pbd_drake.systems.event_path_planner import EventPathPlanner
from pbd_drake.systems.process_monitor import ProcessMonitor, change_triple
from pbd_drake.task.contacts import support_of_type

RATE = 120.0


@pytest.fixture(scope="module")
def learned():
    recordings = load_recordings()
    cspace = learn_cspace(recordings)
    spans = demonstration_spans(recordings, cspace.thesis.numbered.states)
    monitor = pm.train(cspace.model, recordings[:5])
    return recordings, cspace, spans, monitor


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


def test_learned_monitor_matches_the_batch_filter(learned):
    recordings, cspace, _, monitor = learned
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


def test_oracle_monitor_reproduces_the_recorded_labels(learned, task):
    recordings = learned[0]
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


def test_event_path_planner(learned):
    _, cspace, spans, _ = learned
    A = automaton_from(cspace, spans)
    system = EventPathPlanner(A, PRESETS["time"])
    context = system.CreateDefaultContext()
    path = system.GetOutputPort("desired_path").Eval(context)
    assert list(path) == select_path(A, PRESETS["time"]).states and path[0] == 2 and path[-1] == 1
    system.set_weights(context, PRESETS["demonstrations"])
    assert list(system.GetOutputPort("desired_path").Eval(context)) == select_path(A, PRESETS["demonstrations"]).states


def test_a_fixed_event_path_planner_outputs_its_route(learned):
    """The avoided route is imposed as the thesis imposed its delayed path; a route of events never
    demonstrated, or one not from the start to the goal, is refused."""
    _, cspace, spans, _ = learned
    A = automaton_from(cspace, spans)
    route = [2, 55, 1547, 13, 258, 5, 916, 36634, 1]                    # D1's route, loops cut out
    system = EventPathPlanner.fixed(A, route)
    assert list(system.GetOutputPort("desired_path").Eval(system.CreateDefaultContext())) == route
    with pytest.raises(ValueError, match="never demonstrated"):
        EventPathPlanner.fixed(A, [2, 916, 1])
    with pytest.raises(ValueError, match="not a demonstrated path"):
        EventPathPlanner.fixed(A, [2, 13, 258])


@pytest.fixture(scope="module")
def two_commands(learned):
    """Real learned commands for 916 (from 5, to 36634) and 36634 (from 916, to the goal)."""
    _, cspace, spans, _ = learned
    cs = synthesise(cspace.model, spans, only={(916, 5, 36634), (36634, 916, 1)})
    a, b = cs.commands[(916, 5, 36634)], cs.commands[(36634, 916, 1)]
    # as if the path started in 916: (916, None, 36634)
    rekeyed = CommandSet({(916, None, 36634): a, (36634, 916, 1): b}, {}, cs.position_parameters,
                         cs.force_parameters, cs.seed)
    return cspace.model, rekeyed, a, b


def make_dec(two_commands, *, commands=None, path=(916, 36634, 1), **kw):
    """A DEC in state 916 at the start of ``path``, ``commands`` (default: the two learned ones) keyed as given
    (or a whole ``CommandSet``)."""
    model, learned, a, b = two_commands
    if commands is not None and not isinstance(commands, CommandSet):
        commands = CommandSet({key: {"a": a, "b": b}[which] for key, which in commands.items()}, {},
                              learned.position_parameters, learned.force_parameters, learned.seed)
    wiring = {k: kw.pop(k) for k in ("constraint_sets", "contact_normals", "cspace") if k in kw}
    dec = DiscreteEventController(commands or learned, model.characteristic_length, ControllerConfig.thesis(**kw),
                                  rate=RATE, **wiring)
    simulator = Simulator(dec)
    context = simulator.get_mutable_context()
    dec.GetInputPort("desired_path").FixValue(context, path)
    dec.GetInputPort("contact_state").FixValue(context, [916.0])
    dec.GetInputPort("measured_pose").FixValue(context, a.position.X[0])
    simulator.Initialize()
    return dec, simulator, context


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


def test_the_planner_plans_from_the_state_it_is_given(learned):
    _, cspace, spans, _ = learned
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


def test_a_replanned_path_goes_only_through_events_the_skill_has_commands_for(learned):
    """With ``commanded``, the path from an unexpected state uses only those (state, next state)
    events: here the time preset's own route back to the free state is not among them, so the
    planner goes on through the lip contact's other demonstrated way in; the first path, from
    the start, is the planner's as ever. A fixed planner goes on the same way from off its route."""
    _, cspace, spans, _ = learned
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
    side = {lab: "left_support" if model.constraints[lab].params.type.startswith("h") else "right_support"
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
    w = np.array([1.0, 1.0, rho])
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
        t = 0.1
        for _ in range(40):                                   # the spindle follows the setpoint: no stop
            t += 0.025
            setpoint = dec.GetOutputPort("setpoint").Eval(context)
            dec.GetInputPort("measured_pose").FixValue(context, np.concatenate([setpoint[:3], [x[3]]]))
            simulator.AdvanceTo(t)
        assert dec.outcome(context) is None
        setpoint = dec.GetOutputPort("setpoint").Eval(context)
        held_back = setpoint[:3] - 0.002 * timed.advance / np.linalg.norm(timed.advance * w)
        dec.GetInputPort("measured_pose").FixValue(context, np.concatenate([held_back, [x[3]]]))
        simulator.AdvanceTo(t + 0.4)
        assert dec.outcome(context) == "goal"
