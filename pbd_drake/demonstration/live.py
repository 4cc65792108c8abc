"""A live demonstration: a person drives the rig in real time from a browser (``demonstrate --live``).

:class:`LiveSession` builds the rig of :func:`.rig.AddRig` with a :class:`.teleop.Teleoperator`
in the simulated person's place and a Meshcat view of it, and runs it paced to the wall clock.
The page shows the scene, the session's buttons (**Start recording**, **Discard and restart**,
**Finish**), the keys (:data:`.teleop.KEYS`), a status line (recording or not, elapsed time,
the PM's contact state and its contacts, the head's compression, fine steps, the grip) and
each support's measured force as an arrow.

A recording starts in the free state (Start recording is refused in contact) and ends at
Finish. It holds the same streams and PM triples (the oracle on the true configuration,
debounced as the rig's PM is) as a simulated demonstration, with ``metadata.source = "live"``.
Finish outside the goal keeps nothing unless the session allows incomplete runs; pressing it
a second time there leaves without saving. Ctrl-C, or the browser closed for longer than
:attr:`LiveConfig.closed_grace_s`, ends the session without writing anything.

The simulation's real-time factor (simulated over computing time) and the pacing achieved
(simulated over wall time) are measured over the session: :attr:`LiveOutcome.real_time_factor`.
"""

from __future__ import annotations

import contextlib
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from pydrake.common import RandomGenerator
from pydrake.geometry import Rgba
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from ..task.drake_models import AddIllustration
from ..task.load import Task
from ..task.oracle import FREE_STATE, GOAL_STATE
from .features import TaskFeatures
from .hand import HandConfig
from .recording import Recording
from .rig import AddRig, RigConfig, rig_recording
from .strategies import start_configuration
from .teleop import TeleopConfig, Teleoperator

#: ``metadata.source`` of a live recording.
LIVE_SOURCE = "live"

START, DISCARD, FINISH = "Start recording", "Discard and restart", "Finish"


@dataclass(frozen=True)
class LiveConfig:
    """A live session.

    Attributes
    ----------
    rig : RigConfig
        The apparatus: the simulated person's, with the hand's tremor off (a person's own
        hand trembles at the keyboard, not on the rig); its ``max_duration_s`` does not apply.
    teleop : TeleopConfig
    step_s : float [s]
        Simulated time between readings of the session's buttons and updates of the display.
    closed_grace_s : float [s]
        Wall time with no browser connected (after one was) before the session counts the
        page as closed; a reload reconnects within it.
    arrow_m_per_n : float [m/N]
        Length of a support's force arrow per newton.
    draw_period_s : float [s]
        How often the scene is drawn (the page's frame rate; drawing costs the simulation time).
    """

    rig: RigConfig = field(default_factory=lambda: RigConfig(hand=HandConfig(tremor_force=0.0, tremor_torque=0.0)))
    teleop: TeleopConfig = field(default_factory=TeleopConfig)
    step_s: float = 1.0 / 30.0
    closed_grace_s: float = 3.0
    arrow_m_per_n: float = 0.004
    draw_period_s: float = 1.0 / 30.0


@dataclass
class LiveOutcome:
    """How a live session ended.

    Attributes
    ----------
    ended : str
        ``"finished"`` (Finish with a recording kept), ``"left"`` (Finish outside the goal,
        twice, nothing kept), ``"interrupted"`` (Ctrl-C), ``"closed"`` (the browser went away)
        or ``"timeout"`` (the session's wall-time limit).
    recording : Recording or None
        What Finish kept (``None`` otherwise).
    reached_goal : bool
        The recording ends in the goal state.
    simulated_s, wall_s, computing_s : float [s]
        Simulated time, wall time (to the end of the last step) and time spent simulating,
        over the session.
    restarts : int
        Discard-and-restart presses.
    """

    ended: str
    recording: Recording | None
    reached_goal: bool
    simulated_s: float
    wall_s: float
    computing_s: float
    restarts: int

    @property
    def real_time_factor(self) -> float:
        """Simulated time over the time spent computing it: ≥ 1 keeps up with real time."""
        return self.simulated_s / max(self.computing_s, 1e-9)

    @property
    def pacing(self) -> float:
        """Simulated time over wall time (1 when the session kept pace with the clock)."""
        return self.simulated_s / max(self.wall_s, 1e-9)

    def rtf_line(self) -> str:
        return (f"real-time factor {self.real_time_factor:.2f} (simulated {self.simulated_s:.1f} s in "
                f"{self.computing_s:.1f} s of computing; {self.pacing:.2f} of the wall clock's pace)")


def frame_the_rig(meshcat) -> None:
    """Look straight down at the base-board from above the supports, ``+y`` up the screen."""
    meshcat.SetProperty("/Axes", "visible", False)
    meshcat.SetProperty("/Grid", "visible", False)
    meshcat.SetCameraPose(camera_in_world=[0.015, 0.0, 0.32], target_in_world=[0.03, 0.0, 0.0])


class LiveDisplay:
    """The page's status line, notices and support-force arrows (drawn from the session's loop)."""

    def __init__(self, meshcat, task: Task, arrow_m_per_n: float):
        self._meshcat = meshcat
        self._oracle = task.oracle
        self._scale = arrow_m_per_n
        g = task.geometry
        self._anchor = {side: np.asarray(g.polygons[f"{side}_support"].vertices, float).mean(axis=0)
                        for side in ("left", "right")}
        self._height = g.drake.support_height + 0.005  # just above the supports
        self._labels: list[str] = []
        self._drawn: dict[str, np.ndarray] = {}
        self.notice = ""

    def status_lines(self, recording_s: float | None, state: int, delta: float, fine: bool,
                     holding: bool) -> list[str]:
        """The status: recording or not and for how long; the PM's state and its contacts; the head."""
        contacts = sorted(self._oracle.contacts_of_state(state))
        where = "free" if state == FREE_STATE else ("GOAL: " if state == GOAL_STATE else "") + ", ".join(contacts)
        return [f"● REC {recording_s:.0f} s" if recording_s is not None else "○ not recording",
                f"state {state}: {where}",
                f"head in {1e3 * max(delta, 0.0):.1f} mm, {'fine' if fine else 'coarse'} steps"
                + ("" if holding else ", LET GO")]

    def show(self, lines: list[str]) -> None:
        """Show the status ``lines`` and the current notice (each a label in the controls panel).

        Labels are re-added in order from the first that changed, so the panel keeps their order.
        """
        texts = [*lines, self.notice]
        first = next((i for i, text in enumerate(texts) if i >= len(self._labels) or self._labels[i] != text), None)
        if first is None:
            return
        for old in self._labels[first:]:
            if old:
                self._meshcat.DeleteButton(old, strict=False)
        for text in texts[first:]:
            if text and text not in texts[:first]:
                self._meshcat.AddButton(text)
        self._labels = texts

    def arrows(self, wrenches: dict) -> None:
        """Each support's measured force ``[Fy, Fz, ...]`` [N] as an arrow from the support.

        An arrow is redrawn only when its force changed by 0.05 N or more (the sensors' noise
        is about that).
        """
        for side, w in wrenches.items():
            drawn = self._drawn.get(side)
            if drawn is not None and np.max(np.abs(np.asarray(w[:2]) - drawn)) < 0.05:
                continue
            self._drawn[side] = np.asarray(w[:2], float).copy()
            a = self._anchor[side]
            f = np.asarray(w[:2], float) * self._scale
            tip = a + f
            start, end = [np.r_[a, self._height]], [np.r_[tip, self._height]]
            n = np.linalg.norm(f)
            if n > 1e-4:
                u = f / n
                for turn in (+0.5, -0.5):
                    c, s = np.cos(np.pi - turn), np.sin(np.pi - turn)
                    back = tip + min(0.004, 0.4 * n) * np.array([c * u[0] - s * u[1], s * u[0] + c * u[1]])
                    start.append(np.r_[tip, self._height])
                    end.append(np.r_[back, self._height])
            self._meshcat.SetLineSegments(f"/live/force/{side}", np.array(start).T, np.array(end).T, 4.0,
                                          Rgba(0.85, 0.15, 0.1, 1.0))


class LiveSession:
    """The rig driven from a browser, and the recording a person makes on it.

    Parameters
    ----------
    task : Task
    meshcat : pydrake.geometry.Meshcat
        The page the person works on (its server should listen on this machine only unless
        asked otherwise: see :mod:`..replay`).
    seed : int
        Seeds the start pose, the sensors' noise and the hand.
    name : str
        The recording's ``metadata.name``.
    incomplete_ok : bool
        Finish outside the goal keeps the recording (marked incomplete).
    config : LiveConfig, optional
    """

    def __init__(self, task: Task, meshcat, seed: int, name: str, incomplete_ok: bool = False,
                 config: LiveConfig | None = None):
        self.task, self.meshcat, self.seed, self.name = task, meshcat, seed, name
        self.incomplete_ok = incomplete_ok
        self.config = config or LiveConfig()
        rig = self.config.rig
        features = TaskFeatures.from_geometry(task.geometry)
        self.x0 = start_configuration(features, np.random.default_rng([seed, 0]), tilt=-0.25)

        for label in (START, DISCARD, FINISH):
            meshcat.AddButton(label)
        builder = DiagramBuilder()
        self.rig = AddRig(builder, task, rig, hand_seed=int(np.random.default_rng([seed, 2]).integers(2**31)),
                          pm=False)
        self.operator = builder.AddSystem(Teleoperator(meshcat, self.x0, rig.hand.stiffness, self.config.teleop))
        self.operator.set_name("teleoperator")
        builder.Connect(self.operator.GetOutputPort("hand_command"), self.rig.hand.GetInputPort("hand_command"))
        AddIllustration(builder, self.rig.scene_graph, meshcat, publish_period=self.config.draw_period_s)
        self.diagram = builder.Build()
        self.diagram.set_name("live_demonstration_rig")
        self.display = LiveDisplay(meshcat, task, self.config.arrow_m_per_n)
        self.simulator = Simulator(self.diagram)
        context = self.simulator.get_mutable_context()
        self.diagram.SetRandomContext(context, RandomGenerator(seed))
        self._place(self.x0)
        self._clicks = {label: 0 for label in (START, DISCARD, FINISH)}
        self.recording_from: float | None = None
        self.restarts = 0
        self._finish_warned = False

    # ----- the rig's state ------------------------------------------------------------
    @property
    def context(self):
        return self.simulator.get_mutable_context()

    def _place(self, x) -> None:
        plant = self.rig.plant
        plant_context = plant.GetMyMutableContextFromRoot(self.context)
        self.rig.models.set_configuration(plant, plant_context, x)
        spindle = self.rig.models.spindle
        plant.SetVelocities(plant_context, spindle, np.zeros(plant.num_velocities(spindle)))

    def true_configuration(self) -> np.ndarray:
        plant = self.rig.plant
        return self.rig.models.configuration(plant, plant.GetMyContextFromRoot(self.context))

    def pm_state(self) -> int:
        """The contact state the rig's PM (the oracle) sees now, undebounced (for the page)."""
        return self.task.oracle.state_id(self.task.oracle.active_contacts(self.true_configuration()))

    def support_wrenches(self) -> dict:
        out = {}
        for side, sensor in self.rig.sensors.jr3.items():
            out[side] = sensor.GetOutputPort("wrench").Eval(sensor.GetMyContextFromRoot(self.context))
        return out

    # ----- the session's buttons ------------------------------------------------------
    def _pressed(self, label: str) -> bool:
        n = self.meshcat.GetButtonClicks(label)
        pressed = n > self._clicks[label]
        self._clicks[label] = n
        return pressed

    def start_recording(self) -> bool:
        """Start (or restart) recording now if the spindle is free; says why not otherwise."""
        if self.task.oracle.active_contacts(self.true_configuration()):
            self.display.notice = "Start recording needs the spindle free: move it off the supports first"
            return False
        self.recording_from = self.context.get_time()
        self.display.notice = ""
        self._finish_warned = False
        return True

    def restart(self) -> None:
        """Discard what was recorded and put the spindle back at its start."""
        self._place(self.x0)
        self.operator.reset(self.operator.GetMyMutableContextFromRoot(self.context), self.x0)
        self.recording_from = None
        self.restarts += 1
        self.display.notice = "discarded: the spindle is back at its start"

    def recording(self) -> Recording | None:
        """What has been recorded so far (``None`` before Start recording)."""
        if self.recording_from is None:
            return None
        logs = {k: v.FindLog(self.context) for k, v in self.rig.loggers.items()}
        streams = {}
        for name in ("state", "measured_pose", "measured_wrench"):
            keep = logs[name].sample_times() >= self.recording_from - 1e-9
            streams[name] = (logs[name].sample_times()[keep], logs[name].data().T[keep])
        m = min(len(v[0]) for v in streams.values())
        if m < 2:
            return None
        t = streams["state"][0][:m] - streams["state"][0][0]
        true_x = streams["state"][1][:m, :4].copy()
        pose, wrench = streams["measured_pose"][1][:m].copy(), streams["measured_wrench"][1][:m].copy()
        return rig_recording(self.task, self.config.rig, t, pose, wrench, true_x, name=self.name, seed=self.seed,
                             source=LIVE_SOURCE)

    # ----- the loop -------------------------------------------------------------------
    def run(self, pace: bool = True, on_step: Callable[[LiveSession], None] | None = None,
            max_wall_s: float | None = None) -> LiveOutcome:
        """Run until Finish, Ctrl-C, the page closed, or ``max_wall_s``; see :class:`LiveOutcome`.

        ``pace`` keeps simulated time with the wall clock (off in tests, which script the
        person); ``on_step(session)`` is called before each step (a scripted person).
        """
        with _ctrl_c_as_flag() as interrupted:
            return self._run(interrupted, pace, on_step, max_wall_s)

    def _run(self, interrupted: threading.Event, pace: bool, on_step, max_wall_s: float | None) -> LiveOutcome:
        config = self.config
        if interrupted.is_set():
            raise KeyboardInterrupt
        frame_the_rig(self.meshcat)
        self.simulator.Initialize()
        wall0 = time.perf_counter()
        t0 = self.context.get_time()
        computing = 0.0
        page = _PageWatch(config.closed_grace_s)
        stepped = wall0
        ended = "finished"
        kept: Recording | None = None
        try:
            while True:
                if interrupted.is_set():
                    raise KeyboardInterrupt
                if on_step is not None:
                    on_step(self)
                done, kept, ended = self._buttons()
                if done:
                    break
                connections = self.meshcat.GetNumActiveConnections()
                now = time.perf_counter()
                if page.closed(connections, now):
                    ended = "closed"
                    break
                if max_wall_s is not None and now - wall0 > max_wall_s:
                    ended = "timeout"
                    break
                c0 = time.perf_counter()
                self.simulator.AdvanceTo(self.context.get_time() + config.step_s)
                computing += time.perf_counter() - c0
                self._show()
                stepped = time.perf_counter()
                if pace:
                    ahead = (self.context.get_time() - t0) - (time.perf_counter() - wall0)
                    if ahead > 0:
                        time.sleep(ahead)
        except KeyboardInterrupt:
            ended, kept = "interrupted", None
        wall = stepped - wall0  # to the end of the last step (not the labelling at Finish)
        return LiveOutcome(ended, kept, bool(kept is not None and not kept.metadata.incomplete),
                           self.context.get_time() - t0, wall, computing, self.restarts)

    def _buttons(self) -> tuple[bool, Recording | None, str]:
        """Discard, Start recording, then Finish, each if pressed since the last look:
        ``(session over, recording kept, how it ended)``, as :meth:`_finish` says when Finish was
        pressed, ``(False, None, "")`` otherwise."""
        if self._pressed(DISCARD):
            self.restart()
        if self._pressed(START):
            self.start_recording()
        if self._pressed(FINISH):
            return self._finish()
        return False, None, ""

    def _finish(self) -> tuple[bool, Recording | None, str]:
        """Finish pressed: ``(session over, recording kept, how it ended)``."""
        rec = self.recording()
        if rec is None:
            why = "nothing recorded yet (Start recording first); press Finish again to leave"
        elif rec.metadata.incomplete and not self.incomplete_ok:
            why = ("not in the goal: carry on, or press Finish again to leave without saving "
                   "(--incomplete keeps such runs)")
        else:
            return True, rec, "finished"
        if self._finish_warned:                 # the second press: leave, keeping nothing
            return True, None, "left"
        self.display.notice, self._finish_warned = why, True
        return False, None, ""

    def _show(self) -> None:
        x = self.true_configuration()
        s = self.operator.state(self.operator.GetMyContextFromRoot(self.context))
        recording_s = None if self.recording_from is None else self.context.get_time() - self.recording_from
        self.display.show(self.display.status_lines(recording_s, self.pm_state(), x[3], s.fine, s.holding))
        self.display.arrows(self.support_wrenches())


class _PageWatch:
    """Whether the page was closed: it was connected once and has had no connection for ``grace_s``
    (a reload reconnects within that)."""

    def __init__(self, grace_s: float):
        self.grace_s = grace_s
        self.connected_once = False
        self.alone_since: float | None = None

    def closed(self, connections: int, now: float) -> bool:
        """After a look at the page's ``connections`` at wall time ``now`` [s]."""
        if connections > 0:
            self.connected_once, self.alone_since = True, None
            return False
        if not self.connected_once:
            return False
        if self.alone_since is None:
            self.alone_since = now
        return now - self.alone_since > self.grace_s


@contextlib.contextmanager
def _ctrl_c_as_flag():
    """Within the block, Ctrl-C (SIGINT) sets the yielded event instead of raising at once; the
    live loop checks it at each step. A KeyboardInterrupt raised in the middle of a call into
    Drake (a step, a Meshcat call) can be lost or turned into another error on the way through
    its bindings (seen: a session that ran on after Ctrl-C, and a TypeError from the camera
    call). Off the main thread, where no handler can be set, the default stays."""
    flag = threading.Event()
    if threading.current_thread() is not threading.main_thread():
        yield flag
        return
    previous = signal.signal(signal.SIGINT, lambda signum, frame: flag.set())
    try:
        yield flag
    finally:
        signal.signal(signal.SIGINT, previous)
