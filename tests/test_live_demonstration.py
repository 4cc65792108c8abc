"""`pbd-drake demonstrate --live`: a person drives the rig from the browser; here, scripted key presses.

The key presses and button clicks go through Meshcat's own websocket message interface
(``Meshcat._InjectWebsocketMessage``), as a browser sends them.

Everything that builds a Teleoperator or a live session runs in a spawned child process
(:func:`pbd_drake.replay.isolated`): pydrake never frees a diagram (or a simulator) that holds
a LeafSystem written in Python, so the Meshcat server it draws on would stay up in the test
process to its end, on the ports other tests check.
"""

import contextlib
import io
import itertools
import json
import re
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from browser import Browser, chromium

from pbd_drake.demonstration.live import DISCARD, FINISH, LIVE_SOURCE, START
from pbd_drake.demonstration.recording import bundled_recordings_dir, load_recording
from pbd_drake.demonstration.teleop import KEYS, TeleopConfig
from pbd_drake.replay import isolated
from pbd_drake.task.oracle import FREE_STATE, GOAL_STATE

LABEL = {(k.axis, k.sign): k.label for k in KEYS if k.axis is not None}
TOGGLE = {k.action: k.label for k in KEYS if k.action}
K = (400.0, 400.0, 4.0)


# ----- run in a child process -----------------------------------------------------------

def _teleop_trace(x0, steps):
    """A Teleoperator on its own Meshcat, driven by ``steps``: ``[(messages, advance_to)]``.

    A message is a control's label (one click) or a gamepad state ``{"axes": …, "buttons": …}``.
    Returns, after each step, ``(aim, fine, holding, hand_command)``.
    """
    import msgpack
    from pydrake.geometry import Meshcat, MeshcatParams
    from pydrake.systems.analysis import Simulator

    from pbd_drake.demonstration.keyscript import press
    from pbd_drake.demonstration.teleop import Teleoperator

    meshcat = Meshcat(MeshcatParams(host="localhost"))
    op = Teleoperator(meshcat, np.asarray(x0, float), K)
    sim = Simulator(op)
    out = []
    for messages, t in steps:
        for m in messages:
            if isinstance(m, str):
                press(meshcat, m)
            else:
                meshcat._InjectWebsocketMessage(msgpack.packb({"type": "gamepad", "name": "", "gamepad": {
                    "index": 0, "button_values": list(m.get("buttons", (0.0,) * 8)), "axes": list(m["axes"])}}))
        sim.AdvanceTo(t)
        s = op.state(sim.get_context())
        out.append((s.aim.copy(), s.fine, s.holding, op.get_output_port(0).Eval(sim.get_context()).copy()))
    return out


def _live_cli(argv, script, max_wall_s=300.0):
    """``demonstrate`` with ``argv`` and a scripted person; ``(exit code, stdout, stderr)``.

    ``script``: ``("keys", head, body, seed)`` for a :class:`KeyScript`, or ``{step: label}``
    for single clicks at given steps of the session's loop.
    """
    from pbd_drake.commands import demonstrate
    from pbd_drake.demonstration.keyscript import KeyScript, press

    def person(session):
        if script[0] == "keys":
            return KeyScript(session, script[1], script[2], seed=script[3])
        counter = itertools.count()

        def step(s):
            label = script[1].get(next(counter))
            if label:
                press(s.meshcat, label)
        return step

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = demonstrate.run_live(demonstrate.build_args(argv), person=person, pace=False, max_wall_s=max_wall_s)
    return code, out.getvalue(), err.getvalue()


def _start_and_discard():
    """Start recording refused in contact, accepted free; a short run; Discard. What was seen."""
    from pydrake.geometry import Meshcat, MeshcatParams

    from pbd_drake.demonstration.features import TaskFeatures
    from pbd_drake.demonstration.live import LiveSession
    from pbd_drake.task import load_task

    task = load_task()
    session = LiveSession(task, Meshcat(MeshcatParams(host="localhost")), seed=3, name="x")
    F = TaskFeatures.from_geometry(task.geometry)
    on_the_rebate = F.from_tip([F.left.mouth_mid, F.left.bottom_z(F.left.mouth_mid)], -0.28, 0.0)
    seen = {"contacts_there": sorted(task.oracle.active_contacts(on_the_rebate))}
    session._place(on_the_rebate)
    seen["started_in_contact"] = session.start_recording()
    seen["notice"] = session.display.notice
    seen["recorded_before"] = session.recording() is not None
    session._place(session.x0)
    seen["started_free"] = session.start_recording()
    outcome = session.run(pace=False, max_wall_s=1.0)
    seen["ended"], seen["kept"] = outcome.ended, outcome.recording is not None
    recorded = session.recording()
    seen["recorded_s"], seen["source"] = float(recorded.t[-1]), recorded.metadata.source
    session.restart()
    seen["recorded_after_discard"] = session.recording() is not None
    seen["restarts"] = session.restarts
    seen["back_at_start"] = float(np.max(np.abs(session.true_configuration() - session.x0)))
    return seen


# ----- the teleoperator -----------------------------------------------------------------

def test_keys_move_the_aim_by_their_steps_and_fine_steps_are_finer():
    x0 = np.array([-0.05, -0.06, -0.2, 0.0])
    c = TeleopConfig()
    trace = isolated(_teleop_trace, x0, [
        ([LABEL[(0, +1.0)]] * 3 + [LABEL[(1, +1.0)], LABEL[(2, -1.0)]], 0.05),   # away ×3, left, clockwise
        ([TOGGLE["fine"], LABEL[(0, -1.0)]], 0.1),                                # fine, then toward
        ([], 1.5)])
    aim, fine, _, _ = trace[0]
    np.testing.assert_allclose(aim[:3], x0[:3] + [3 * c.step[0], c.step[1], -c.step[2]])
    assert not fine
    aim, fine, _, _ = trace[1]
    assert fine and aim[0] == pytest.approx(x0[0] + 3 * c.step[0] - c.fine_step[0])
    aim, _, holding, command = trace[2]                  # the hand's target follows the aim and gets there
    np.testing.assert_allclose(command[:3], aim[:3], atol=1e-6)
    assert holding and command[6] == 1.0


def test_the_axial_push_offsets_the_target_along_the_spindle_and_stays_in_range():
    x0 = np.array([0.0, 0.0, 0.3, 0.0])
    push = LABEL[(3, +1.0)]
    trace = isolated(_teleop_trace, x0, [([push, push], 2.0), ([LABEL[(3, -1.0)]] * 10, 2.1)])
    axis = np.array([-np.sin(0.3), np.cos(0.3)])
    np.testing.assert_allclose(trace[0][3][:2], axis * 2 * TeleopConfig().step[3] / K[0], atol=1e-7)
    assert trace[1][0][3] == 0.0                         # easing past zero stops at no push


def test_let_go_ramps_the_grip_down_and_back():
    g = TOGGLE["grip"]
    trace = isolated(_teleop_trace, np.zeros(4), [([g], 0.2), ([], 1.0), ([g], 2.0)])
    assert 0.0 < trace[0][3][6] < 1.0
    assert trace[1][3][6] == 0.0 and not trace[1][2]
    assert trace[2][3][6] == 1.0 and trace[2][2]


def test_a_gamepad_drives_the_aim_at_its_speed():
    trace = isolated(_teleop_trace, np.zeros(4), [
        ([{"axes": (0.0, -1.0, 0.0, 0.0)}], 0.5),                               # left stick up: +y
        ([{"axes": (0.05, 0.0, 0.0, 0.0), "buttons": (1.0,) + (0.0,) * 7}], 0.51),  # dead zone; A: fine
        ([], 1.0)])
    aim = trace[0][0]
    assert aim[0] == pytest.approx(0.5 * TeleopConfig().gamepad_speed[0], rel=0.1)
    assert aim[1] == 0.0 and aim[2] == 0.0
    assert trace[1][1] and trace[2][0][0] == trace[1][0][0]


# ----- the session and the command ------------------------------------------------------

def _argv(tmp_path, *extra):
    return ["--live", "--out", str(tmp_path / "L1.npz"), "--seed", "1", "--json", *map(str, extra)]


@pytest.mark.slow(seconds=70)
def test_a_scripted_live_demonstration_reaches_the_goal_and_learns_with_the_bundled_set(tmp_path):
    """The whole live path, CLI included, with key presses in place of the person."""
    code, out, err = isolated(_live_cli, _argv(tmp_path), ("keys", "direct-head", "direct-body", 1))
    assert code == 0, err
    doc = json.loads(out)
    assert doc["ended"] == "finished" and doc["reached_goal"] and doc["out"] == str(tmp_path / "L1.npz")
    assert "real-time factor" in err and "kept" in err
    rec = load_recording(tmp_path / "L1.npz")
    assert rec.metadata.source == LIVE_SOURCE and not rec.metadata.incomplete and rec.metadata.name == "L1"
    sequence = rec.state_sequence()
    assert sequence[0] == FREE_STATE and sequence[-1] == GOAL_STATE and len(sequence) > 4
    assert rec.t[0] == 0.0 and len(rec.t) == len(rec.pose) == len(rec.wrench) == len(rec.true_pose) > 1000
    assert doc["demonstration"]["state_sequence"] == sequence

    demos = tmp_path / "demos"
    demos.mkdir()
    for f in bundled_recordings_dir().glob("*.npz"):
        shutil.copy(f, demos / f.name)
    shutil.copy(tmp_path / "L1.npz", demos / "L1.npz")
    learned = subprocess.run([sys.executable, "-m", "pbd_drake.cli", "learn", "--demos", str(demos),
                              "--out", str(tmp_path / "skill"), "--no-cross-validation", "--json"],
                             capture_output=True, text=True, check=False)
    assert learned.returncode == 0, learned.stderr
    report = json.loads(learned.stdout)
    sources = {r["name"]: r["source"] for r in report["recordings"]}
    assert sources["L1"] == "live" and sources["D1"] == "simulated" and len(sources) == 7
    # the live demonstration is one of the learned task graph's demonstrated routes (its loops cut out)
    (route,) = [r["path"] for r in report["demonstrated_routes"] if r["demonstration"] == "L1"]
    assert route[0] == FREE_STATE and route[-1] == GOAL_STATE and set(route) <= set(sequence)
    assert all(any(a["source"] == u and a["target"] == v for a in report["automaton"]["arcs"])
               for u, v in itertools.pairwise(route))


def test_finish_outside_the_goal_keeps_nothing_unless_incomplete_runs_are_wanted(tmp_path):
    clicks = ("clicks", {2: START, 4: LABEL[(0, +1.0)], 6: FINISH, 9: FINISH})
    code, out, err = isolated(_live_cli, _argv(tmp_path), clicks, 60.0)
    assert code == 1 and json.loads(out)["ended"] == "left"
    assert "nothing written" in err and "discarded" in err
    assert not list(tmp_path.iterdir())

    code, out, err = isolated(_live_cli, _argv(tmp_path, "--incomplete"), clicks, 60.0)
    assert code == 0, err
    rec = load_recording(tmp_path / "L1.npz")
    assert rec.metadata.incomplete and rec.metadata.source == LIVE_SOURCE
    assert rec.state_sequence() == [FREE_STATE]


def test_start_recording_needs_the_free_state_and_discard_starts_again():
    seen = isolated(_start_and_discard)
    assert seen["contacts_there"]
    assert not seen["started_in_contact"] and "free" in seen["notice"] and not seen["recorded_before"]
    assert seen["started_free"] and seen["ended"] == "timeout" and not seen["kept"]
    assert seen["recorded_s"] > 0.1 and seen["source"] == LIVE_SOURCE
    assert not seen["recorded_after_discard"] and seen["restarts"] == 1 and seen["back_at_start"] < 1e-12


# ----- the command in its own process: Ctrl-C, the browser ------------------------------

def _default_sigint():
    """In the child: Ctrl-C as a terminal delivers it. A child inherits an ignored SIGINT (seen:
    a pytest-xdist worker's, after some earlier test), and Python then installs no handler."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start_cli(tmp_path):
    process = subprocess.Popen([sys.executable, "-m", "pbd_drake.cli", "demonstrate", "--live", "--out",
                                str(tmp_path / "L.npz")], stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                               preexec_fn=_default_sigint)
    lines = []
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        line = process.stderr.readline()
        lines.append(line)
        found = re.search(r"open (http://\S+) in a browser", line)
        if found:
            return process, found.group(1), lines
        if not line and process.poll() is not None:
            break
    process.kill()
    pytest.fail("no URL printed: " + "".join(lines))


def test_ctrl_c_writes_nothing_and_says_so(tmp_path):
    process, url, _ = _start_cli(tmp_path)
    assert url.startswith("http://localhost:")
    time.sleep(1.0)
    process.send_signal(signal.SIGINT)
    try:
        _, err = process.communicate(timeout=60)
    finally:                                             # never leave a session running
        if process.poll() is None:
            process.kill()
            process.communicate()
    assert process.returncode == 130, err
    assert "nothing written (interrupted (Ctrl-C))" in err and "real-time factor" in err
    assert "Traceback" not in err
    assert not list(tmp_path.iterdir())


@pytest.mark.skipif(chromium() is None, reason="needs Debian's chromium (apt-get install chromium)")
def test_the_page_shows_the_scene_and_the_buttons_and_closing_it_writes_nothing(tmp_path):
    process, url, _ = _start_cli(tmp_path)
    try:
        with Browser() as browser:
            browser.open(url, settle_s=6.0)
            browser.evaluate("document.querySelector('.dg .close-button').click()")   # open the controls
            time.sleep(1.0)
            names = browser.evaluate("Array.from(document.querySelectorAll('.dg li.cr .property-name'))"
                                     ".map(e => e.textContent)")
            shot = tmp_path.parent / f"{tmp_path.name}-live-page.png"
            browser.screenshot(shot)
        for label in (START, DISCARD, FINISH, *(k.label for k in KEYS)):
            assert label in names
        assert any(n.startswith("○ not recording") for n in names) and "state 2: free" in names
        from PIL import Image

        image = np.asarray(Image.open(shot).convert("RGB"), dtype=float)
        assert image.shape[0] >= 600 and image.shape[1] >= 1000
        scene = image[:, : int(0.75 * image.shape[1])]
        assert scene.std() > 10.0                                     # not blank
        # the spindle is drawn: its green body and orange head are on the page
        green = (scene[..., 1] > scene[..., 0] + 40) & (scene[..., 1] > scene[..., 2] + 10)
        orange = (scene[..., 0] > scene[..., 2] + 80) & (scene[..., 0] > scene[..., 1] + 30)
        assert green.sum() > 2000 and orange.sum() > 500
        _, err = process.communicate(timeout=60)                      # the page closed: the session ends
        assert process.returncode == 1, err
        assert "nothing written (the browser page was closed)" in err
        assert not (tmp_path / "L.npz").exists()
    finally:
        if process.poll() is None:
            process.kill()
