"""One demonstration run end to end, and the bundled set of six.

:func:`run_demonstration` builds the rig, lets the simulated person perform, and returns a
:class:`.recording.Recording`: the logged sensors at 120 Hz and the PM triples, labelled by
the contact-state oracle from the true configuration at the same samples, with the same
debouncing the live PM uses.

:data:`BUNDLED_SET` is the thesis-like set of six (``pbd_drake/data/demonstrations``): every
Table 5.1 strategy, ``guided`` + ``push-forward`` twice (as the thesis's D3 and D6), and
D1 and D4 with a loop (the person backs out and redoes a phase).
"""

from __future__ import annotations

import logging
import time
from dataclasses import asdict, dataclass, field

import numpy as np
from pydrake.common import RandomGenerator
from pydrake.systems.analysis import Simulator

from ..task.load import Task
from ..task.metric import path_length
from .person import DemonstratorConfig
from .recording import Recording
from .rig import DemonstrationConfig, MakeDemonstrationDiagram, RigConfig, rig_recording

log = logging.getLogger(__name__)

#: Seed of the bundled demonstrations.
DEFAULT_SEED = 2001


@dataclass(frozen=True)
class DemonstrationSpec:
    """A named demonstration of the set: its strategies and the loops the person makes."""

    name: str
    head: str
    body: str
    loops: tuple[str, ...] = ()

    @property
    def strategy(self) -> tuple[str, str]:
        return (self.head, self.body)


BUNDLED_SET: tuple[DemonstrationSpec, ...] = (
    DemonstrationSpec("D1", "direct-head", "direct-body", loops=("body",)),
    DemonstrationSpec("D2", "direct-head", "push-forward"),
    DemonstrationSpec("D3", "guided", "push-forward"),
    DemonstrationSpec("D4", "direct-head", "creep-over", loops=("head",)),
    DemonstrationSpec("D5", "delayed", "direct-body"),
    DemonstrationSpec("D6", "guided", "push-forward"),
)


def demonstration_seed(seed: int, index: int) -> int:
    """The seed of the ``index``-th demonstration of a set run with ``seed``."""
    return int(np.random.default_rng([seed, index]).integers(2**31 - 1))


@dataclass
class RunInfo:
    """How a run went (beyond the recording): wall time and the simulator's stop reason."""

    wall_time_s: float
    stop_reason: str
    phases: list[dict] = field(default_factory=list)


def run_demonstration(task: Task, spec: DemonstrationSpec, seed: int, rig: RigConfig | None = None,
                      meshcat=None) -> tuple[Recording, RunInfo]:
    """Perform one demonstration on the rig and record it.

    Parameters
    ----------
    task : Task
    spec : DemonstrationSpec
    seed : int
        Seeds everything random in the run (start pose, the person, tremor, sensor noise).
    rig : RigConfig, optional
    meshcat : pydrake.geometry.Meshcat, optional
        If given, the run is drawn and recorded there for a replay.
    """
    rig = rig or RigConfig()
    demonstrator = DemonstratorConfig(spec.head, spec.body, loops=spec.loops)
    config = DemonstrationConfig(demonstrator=demonstrator, seed=seed, rig=rig)
    d = MakeDemonstrationDiagram(task, config, meshcat=meshcat)
    simulator = Simulator(d.diagram)
    context = simulator.get_mutable_context()
    d.diagram.SetRandomContext(context, RandomGenerator(seed))
    d.models.set_configuration(d.plant, d.plant.GetMyMutableContextFromRoot(context), d.x0)
    if meshcat is not None:
        d.meshcat_visualizer.StartRecording()
    start = time.perf_counter()
    simulator.Initialize()
    status = simulator.AdvanceTo(rig.max_duration_s)
    wall = time.perf_counter() - start
    if meshcat is not None:
        d.meshcat_visualizer.StopRecording()
        d.meshcat_visualizer.PublishRecording()

    logs = {k: v.FindLog(context) for k, v in d.loggers.items()}
    t = logs["state"].sample_times().copy()
    true_x = logs["state"].data()[:4].T.copy()
    n = len(t)
    pose = logs["measured_pose"].data().T[:n].copy()
    wrench = logs["measured_wrench"].data().T[:n].copy()
    person = d.demonstrator.person(d.demonstrator.GetMyContextFromRoot(context))
    recording = rig_recording(task, rig, t, pose, wrench, true_x, name=spec.name, seed=seed,
                              source="pbd_drake demonstration rig (simulated)", strategy=spec.strategy,
                              loops=spec.loops)
    reached = not recording.metadata.incomplete
    info = RunInfo(wall_time_s=wall, stop_reason=status.reason().name if hasattr(status.reason(), "name")
                   else str(status.reason()), phases=[asdict(h) for h in person.history])
    log.info("%s %s: %.1f s simulated in %.1f s, %d events, %s", spec.name, "+".join(spec.strategy), t[-1],
             wall, len(recording.triple_samples), "goal" if reached else "INCOMPLETE")
    return recording, info


def summary(task: Task, recording: Recording) -> dict:
    """The per-demonstration row of ``pbd-drake demonstrate``."""
    return {
        "name": recording.metadata.name,
        "strategy": list(recording.metadata.strategy),
        "reached_goal": not recording.metadata.incomplete,
        "state_sequence": recording.state_sequence(),
        "duration_s": float(recording.t[-1] - recording.t[0]),
        "samples": int(len(recording.t)),
        "events": int(len(recording.triple_samples)),
        # what the person's hand did (ground truth when the rig simulated it; the measured
        # pose's noise would add about 0.7 mm a sample)
        "path_length": path_length(recording.true_pose if recording.true_pose is not None else recording.pose,
                                   task.geometry.characteristic_length),
    }


def run_set(task: Task, seed: int = DEFAULT_SEED, specs=BUNDLED_SET, rig: RigConfig | None = None,
            progress=None) -> list[tuple[Recording, RunInfo]]:
    """Run a set of demonstrations; the ``i``-th gets :func:`demonstration_seed` ``(seed, i)``.

    ``progress(i, n, spec)`` is called before each run.
    """
    out = []
    for i, spec in enumerate(specs):
        if progress is not None:
            progress(i, len(specs), spec)
        out.append(run_demonstration(task, spec, demonstration_seed(seed, i), rig=rig))
    return out
