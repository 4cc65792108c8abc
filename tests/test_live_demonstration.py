"""`pbd-drake demonstrate --live`: a person drives the rig from the browser; here, scripted key presses.

The key presses and button clicks go through Meshcat's own websocket message interface
(``Meshcat._InjectWebsocketMessage``), as a browser sends them.
"""

import itertools
import json
import re
import shutil
import signal
import subprocess
import sys
import time

import msgpack
import numpy as np
import pytest
from browser import Browser, chromium
from pydrake.geometry import Meshcat, MeshcatParams
from pydrake.systems.analysis import Simulator

from pbd_drake.commands import demonstrate as demonstrate_cmd
from pbd_drake.demonstration.keyscript import KeyScript, press
from pbd_drake.demonstration.live import (
    DISCARD,
    FINISH,
    LIVE_SOURCE,
    START,
    LiveSession,
)
from pbd_drake.demonstration.recording import bundled_recordings_dir, load_recording
from pbd_drake.demonstration.teleop import KEYS, TeleopConfig, Teleoperator
from pbd_drake.task.oracle import FREE_STATE, GOAL_STATE

LABEL = {(k.axis, k.sign): k.label for k in KEYS if k.axis is not None}
TOGGLE = {k.action: k.label for k in KEYS if k.action}


@pytest.fixture
def meshcat():
    return Meshcat(MeshcatParams(host="localhost"))


def gamepad(meshcat, axes=(0.0, 0.0, 0.0, 0.0), buttons=(0.0,) * 8):
    meshcat._InjectWebsocketMessage(msgpack.packb({"type": "gamepad", "name": "", "gamepad": {
        "index": 0, "button_values": list(buttons), "axes": list(axes)}}))


def test_keys_move_the_aim_by_their_steps_and_fine_steps_are_finer(meshcat):
    x0 = np.array([-0.05, -0.06, -0.2, 0.0])
    config = TeleopConfig()
    op = Teleoperator(meshcat, x0, (400.0, 400.0, 4.0), config)
    sim = Simulator(op)
    ctx = sim.get_mutable_context()
    for _ in range(3):
        press(meshcat, LABEL[(0, +1.0)])       # away: +y
    press(meshcat, LABEL[(1, +1.0)])           # left: +z
    press(meshcat, LABEL[(2, -1.0)])           # clockwise: -θ
    sim.AdvanceTo(0.05)
    aim = op.state(ctx).aim
    np.testing.assert_allclose(aim[:3], x0[:3] + [3 * config.step[0], config.step[1], -config.step[2]])
    press(meshcat, TOGGLE["fine"])
    press(meshcat, LABEL[(0, -1.0)])
    sim.AdvanceTo(0.1)
    assert op.state(ctx).fine
    assert op.state(ctx).aim[0] == pytest.approx(x0[0] + 3 * config.step[0] - config.fine_step[0])
    # the hand's target follows the aim smoothly and gets there
    sim.AdvanceTo(1.5)
    command = op.get_output_port(0).Eval(ctx)
    np.testing.assert_allclose(command[:3], op.state(ctx).aim[:3], atol=1e-6)
    assert command[6] == 1.0                   # gripping


def test_the_axial_push_offsets_the_target_along_the_spindle_and_stays_in_range(meshcat):
    x0 = np.array([0.0, 0.0, 0.3, 0.0])
    op = Teleoperator(meshcat, x0, (400.0, 400.0, 4.0))
    sim = Simulator(op)
    ctx = sim.get_mutable_context()
    press(meshcat, LABEL[(3, +1.0)])
    press(meshcat, LABEL[(3, +1.0)])
    sim.AdvanceTo(2.0)
    p = 2 * op.config.step[3]
    axis = np.array([-np.sin(0.3), np.cos(0.3)])
    np.testing.assert_allclose(op.get_output_port(0).Eval(ctx)[:2], axis * p / 400.0, atol=1e-7)
    for _ in range(10):
        press(meshcat, LABEL[(3, -1.0)])       # easing past zero stops at no push
    sim.AdvanceTo(2.1)
    assert op.state(ctx).aim[3] == 0.0


def test_let_go_ramps_the_grip_down_and_back(meshcat):
    op = Teleoperator(meshcat, np.zeros(4), (400.0, 400.0, 4.0))
    sim = Simulator(op)
    ctx = sim.get_mutable_context()
    press(meshcat, TOGGLE["grip"])
    sim.AdvanceTo(0.2)
    assert 0.0 < op.get_output_port(0).Eval(ctx)[6] < 1.0
    sim.AdvanceTo(1.0)
    assert op.get_output_port(0).Eval(ctx)[6] == 0.0 and not op.state(ctx).holding
    press(meshcat, TOGGLE["grip"])
    sim.AdvanceTo(2.0)
    assert op.get_output_port(0).Eval(ctx)[6] == 1.0


def test_a_gamepad_drives_the_aim_at_its_speed(meshcat):
    x0 = np.zeros(4)
    op = Teleoperator(meshcat, x0, (400.0, 400.0, 4.0))
    sim = Simulator(op)
    ctx = sim.get_mutable_context()
    gamepad(meshcat, axes=(0.0, -1.0, 0.0, 0.0))       # left stick pushed up: +y
    sim.AdvanceTo(0.5)
    aim = op.state(ctx).aim
    assert aim[0] == pytest.approx(0.5 * op.config.gamepad_speed[0], rel=0.1)
    assert aim[1] == 0.0 and aim[2] == 0.0
    gamepad(meshcat, axes=(0.05, 0.0, 0.0, 0.0), buttons=(1.0,) + (0.0,) * 7)   # in the dead zone; A: fine
    y = op.state(ctx).aim[0]
    sim.AdvanceTo(1.0)
    assert op.state(ctx).fine and op.state(ctx).aim[0] == y


def _cli_args(tmp_path, *extra):
    return demonstrate_cmd.build_args(["--live", "--out", str(tmp_path / "L1.npz"), "--seed", "1", "--json",
                                       *map(str, extra)])


def test_a_scripted_live_demonstration_reaches_the_goal_and_learns_with_the_bundled_set(tmp_path, capsys):
    """The whole live path, CLI included, with key presses in place of the person."""
    code = demonstrate_cmd.run_live(_cli_args(tmp_path), person=lambda s: KeyScript(s, "direct-head",
                                                                                   "direct-body", seed=1),
                                    pace=False, max_wall_s=300.0)
    out = capsys.readouterr()
    assert code == 0, out.err
    doc = json.loads(out.out)
    assert doc["ended"] == "finished" and doc["reached_goal"] and doc["out"] == str(tmp_path / "L1.npz")
    assert "real-time factor" in out.err and "kept" in out.err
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


def test_finish_outside_the_goal_keeps_nothing_unless_incomplete_runs_are_wanted(tmp_path, capsys):
    def person(session):
        presses = {2: START, 4: LABEL[(0, +1.0)], 6: FINISH, 9: FINISH}
        n = iter(range(10**6))

        def step(s):
            label = presses.get(next(n))
            if label:
                press(s.meshcat, label)
        return step

    code = demonstrate_cmd.run_live(_cli_args(tmp_path), person=person, pace=False, max_wall_s=60.0)
    out = capsys.readouterr()
    assert code == 1 and json.loads(out.out)["ended"] == "left"
    assert "nothing written" in out.err and "discarded" in out.err
    assert not (tmp_path / "L1.npz").exists() and not list(tmp_path.iterdir())

    code = demonstrate_cmd.run_live(_cli_args(tmp_path, "--incomplete"), person=person, pace=False, max_wall_s=60.0)
    out = capsys.readouterr()
    assert code == 0, out.err
    rec = load_recording(tmp_path / "L1.npz")
    assert rec.metadata.incomplete and rec.metadata.source == LIVE_SOURCE
    assert rec.state_sequence() == [FREE_STATE]


def test_start_recording_needs_the_free_state_and_discard_starts_again(task, meshcat):
    from pbd_drake.demonstration.features import TaskFeatures

    session = LiveSession(task, meshcat, seed=3, name="x")
    F = TaskFeatures.from_geometry(task.geometry)
    on_the_rebate = F.from_tip([F.left.mouth_mid, F.left.bottom_z(F.left.mouth_mid)], -0.28, 0.0)
    assert task.oracle.active_contacts(on_the_rebate)
    session._place(on_the_rebate)
    assert not session.start_recording() and "free" in session.display.notice
    assert session.recording() is None
    session._place(session.x0)
    assert session.start_recording()
    outcome = session.run(pace=False, max_wall_s=1.0)
    assert outcome.ended == "timeout" and outcome.recording is None
    recorded = session.recording()
    assert recorded is not None and recorded.t[-1] > 0.1 and recorded.metadata.source == LIVE_SOURCE
    session.restart()
    assert session.recording() is None and session.restarts == 1
    np.testing.assert_allclose(session.true_configuration(), session.x0, atol=1e-12)


def _start_cli(tmp_path):
    process = subprocess.Popen([sys.executable, "-m", "pbd_drake.cli", "demonstrate", "--live", "--out",
                                str(tmp_path / "L.npz")], stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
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
    _, err = process.communicate(timeout=60)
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
