"""The demonstration rig (thesis Fig. 2.5) as one Drake diagram.

``MakeDemonstrationDiagram(task, config, meshcat=None)`` builds:

- a ``MultibodyPlant`` with the supports welded to the base-board and the spindle free in
  the plane on it (planar joint; body and spring-loaded head), discrete SAP contact;
- ``base_board_friction``: the block sliding on the base-board;
- ``demonstrator`` (the simulated person) driving ``hand`` (an impedance on the block);
- ``pose_sensor`` (the Polhemus, 120 Hz, with noise);
- ``left_jr3`` and ``right_jr3`` under the supports, and ``spindle_wrench`` computing the
  wrench the demonstrator applies to the spindle from them;
- ``pm`` (the contact-state oracle as the rig's perfect process monitor);
- loggers of everything at 120 Hz, and optionally a Meshcat visualizer.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.common import RandomDistribution
from pydrake.multibody.plant import AddMultibodyPlant
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Adder, LogVectorOutput, RandomSource

from ..task.load import Task
from ..task.oracle import FREE_STATE, GOAL_STATE
from ..task.drake_models import AddIllustration, AddSpindleTask, plant_config
from .features import TaskFeatures
from .hand import BaseBoardFriction, Hand, HandConfig
from .person import Demonstrator, DemonstratorConfig, Person
from .recording import Recording, RecordingMetadata
from .sensors import LiveContactMonitor, PoseSensor, SpindleWrench, SupportForceSensor
from .strategies import start_configuration
from ..configuration import yaml_schema

GRAVITY = 9.81


@yaml_schema
@dataclass
class RigConfig:
    """The apparatus.

    Attributes
    ----------
    time_step : float [s]
        Plant step.
    sample_rate : float [Hz]
        Sensor and logging rate (the Polhemus ran at 120 Hz).
    pose_sigma : (4,) [m, m, rad, m]
        Pose sensor noise (Polhemus-like: 0.25 mm, 0.15°).
    wrench_sigma : (3,) [N, N, N m]
        High-frequency noise of each support's force/torque sensor.
    board_friction : float
        Coulomb coefficient of the block on the base-board.
    block_radius : float [m]
        Friction radius of the block's footprint (turning friction).
    pm_debounce : int
        Samples a new contact set must hold before the PM reports it.
    hand : HandConfig
    max_duration_s : float [s]
        A run still going then is recorded as incomplete.
    """

    time_step: float = 1e-3
    sample_rate: float = 120.0
    pose_sigma: list[float] = (2.5e-4, 2.5e-4, 2.6e-3, 2.5e-4)
    wrench_sigma: list[float] = (0.05, 0.05, 0.002)
    board_friction: float = 0.3
    block_radius: float = 0.02
    pm_debounce: int = 3
    hand: HandConfig = field(default_factory=HandConfig)
    max_duration_s: float = 150.0


@dataclass(frozen=True)
class DemonstrationConfig:
    """One demonstration: who does what, on which rig, with which seed."""

    demonstrator: DemonstratorConfig
    seed: int
    rig: RigConfig = field(default_factory=RigConfig)


@dataclass
class DemonstrationDiagram:
    """What :func:`MakeDemonstrationDiagram` returns: the diagram and handles into it."""

    diagram: object
    plant: object
    models: object
    demonstrator: Demonstrator
    loggers: dict[str, object]
    x0: np.ndarray
    meshcat_visualizer: object | None = None


def weld_joint_index(plant, body) -> int:
    for index in plant.GetJointIndices():
        joint = plant.get_joint(index)
        if joint.child_body().index() == body.index():
            return int(index)
    raise RuntimeError(f"no joint holds {body.name()}")


@dataclass
class RigSensors:
    """What :func:`AddRigSensors` added: the pose sensor, each support's JR3, the spindle wrench."""

    pose: PoseSensor
    jr3: dict
    wrench: SpindleWrench


def AddRigSensors(builder, plant, models, rig: RigConfig) -> RigSensors:
    """The rig's sensors, wired to the plant and to each other (thesis Fig. 2.5).

    The Polhemus-like pose sensor and its noise, a JR3-like sensor with noise under each
    support, and the spindle wrench computed from both and the measured pose. The
    execution cell uses the same sensors.
    """
    def add(system, name):
        system.set_name(name)
        return builder.AddSystem(system)

    period = 1.0 / rig.sample_rate
    pose_noise = add(RandomSource(RandomDistribution.kGaussian, 4, period), "polhemus_noise")
    pose = add(PoseSensor(rig.pose_sigma), "pose_sensor")
    jr3 = {}
    for side, body in (("left", models.left_support), ("right", models.right_support)):
        noise = add(RandomSource(RandomDistribution.kGaussian, 3, period), f"{side}_jr3_noise")
        jr3[side] = add(SupportForceSensor(weld_joint_index(plant, body), rig.wrench_sigma), f"{side}_jr3")
        builder.Connect(plant.get_reaction_forces_output_port(), jr3[side].GetInputPort("reaction_forces"))
        builder.Connect(noise.get_output_port(0), jr3[side].GetInputPort("noise"))
    wrench = add(SpindleWrench(), "spindle_wrench")
    builder.Connect(plant.get_state_output_port(models.spindle), pose.GetInputPort("spindle_state"))
    builder.Connect(pose_noise.get_output_port(0), pose.GetInputPort("noise"))
    for side in ("left", "right"):
        builder.Connect(jr3[side].GetOutputPort("wrench"), wrench.GetInputPort(f"{side}_wrench"))
    builder.Connect(pose.GetOutputPort("measured_pose"), wrench.GetInputPort("measured_pose"))
    return RigSensors(pose, jr3, wrench)


@dataclass
class Rig:
    """What :func:`AddRig` added: the plant and its task, the hand, the sensors, the PM, the loggers.

    The hand's ``hand_command`` input is left for whoever drives it (the simulated person of
    :func:`MakeDemonstrationDiagram`, or a person at the keyboard in :mod:`.live`).
    """

    plant: object
    scene_graph: object
    models: object
    hand: Hand
    sensors: RigSensors
    pm: LiveContactMonitor | None
    loggers: dict[str, object]
    mass: float
    inertia: float


def AddRig(builder, task: Task, rig: RigConfig, hand_seed: int, pm: bool = True) -> Rig:
    """The rig of thesis Fig. 2.5 in ``builder``, all but what drives the hand (see :class:`Rig`).

    The plant (finalized), the hand impedance and the base-board friction on the spindle, the
    sensors of :func:`AddRigSensors`, the oracle as the PM, and loggers at the sample rate of
    ``state``, ``measured_pose``, ``measured_wrench``, ``left_wrench``, ``right_wrench``,
    ``hand_force`` and ``pm_state``. ``hand_seed`` seeds the hand's tremor. ``pm=False`` leaves
    the PM (and its logger) out: the recordings are labelled from the logged true configuration
    afterwards in any case, and a live session, which must keep up with the clock, asks the
    oracle only as often as it redraws the page.
    """
    plant, scene_graph = AddMultibodyPlant(plant_config(rig.time_step), builder)
    plant.set_name("plant")
    models = AddSpindleTask(plant, task)
    plant.Finalize()

    g = task.geometry
    mass = g.drake.body_mass + g.drake.head_mass
    inertia = mass * g.uncompressed_length() ** 2 / 12.0

    def add(system, name):
        system.set_name(name)
        return builder.AddSystem(system)

    hand = add(Hand(rig.hand, mass, inertia, seed=hand_seed), "hand")
    friction = add(BaseBoardFriction(rig.board_friction, mass * GRAVITY, rig.block_radius), "base_board_friction")
    forces = add(Adder(2, 4), "applied_forces")
    sensors = AddRigSensors(builder, plant, models, rig)
    monitor = add(LiveContactMonitor(task.oracle, rig.sample_rate, rig.pm_debounce), "pm") if pm else None

    state = plant.get_state_output_port(models.spindle)
    for sink in (hand, friction, monitor):
        if sink is not None:
            builder.Connect(state, sink.GetInputPort("spindle_state"))
    builder.Connect(hand.GetOutputPort("generalized_force"), forces.get_input_port(0))
    builder.Connect(friction.GetOutputPort("generalized_force"), forces.get_input_port(1))
    builder.Connect(forces.get_output_port(0), plant.get_applied_generalized_force_input_port())

    period = 1.0 / rig.sample_rate
    loggers = {}
    for name, port in (("state", state), ("measured_pose", sensors.pose.GetOutputPort("measured_pose")),
                       ("measured_wrench", sensors.wrench.GetOutputPort("measured_wrench")),
                       ("left_wrench", sensors.jr3["left"].GetOutputPort("wrench")),
                       ("right_wrench", sensors.jr3["right"].GetOutputPort("wrench")),
                       ("hand_force", hand.GetOutputPort("generalized_force")),
                       ("pm_state", None if monitor is None else monitor.GetOutputPort("contact_state"))):
        if port is None:
            continue
        loggers[name] = LogVectorOutput(port, builder, period)
        loggers[name].set_name(f"log_{name}")
    return Rig(plant, scene_graph, models, hand, sensors, monitor, loggers, mass, inertia)


def MakeDemonstrationDiagram(task: Task, config: DemonstrationConfig, meshcat=None) -> DemonstrationDiagram:
    """Build the rig for one demonstration by the simulated person (see the module docstring)."""
    rig = config.rig
    builder = DiagramBuilder()
    parts = AddRig(builder, task, rig, hand_seed=int(np.random.default_rng([config.seed, 2]).integers(2**31)))
    features = TaskFeatures.from_geometry(task.geometry)
    x0 = start_configuration(features, np.random.default_rng([config.seed, 0]), tilt=-0.25)
    person = Person(features, config.demonstrator, seed=int(np.random.default_rng([config.seed, 1]).integers(2**31)),
                    x0=x0, stiffness=np.asarray(rig.hand.stiffness))
    demonstrator = builder.AddSystem(Demonstrator(person))
    demonstrator.set_name("demonstrator")
    builder.Connect(parts.plant.get_state_output_port(parts.models.spindle), demonstrator.GetInputPort("spindle_state"))
    builder.Connect(demonstrator.GetOutputPort("hand_command"), parts.hand.GetInputPort("hand_command"))
    builder.Connect(parts.sensors.wrench.GetOutputPort("measured_wrench"), demonstrator.GetInputPort("felt_wrench"))
    builder.Connect(parts.pm.GetOutputPort("contact_state"), demonstrator.GetInputPort("pm_state"))

    visualizer = AddIllustration(builder, parts.scene_graph, meshcat)
    diagram = builder.Build()
    diagram.set_name("demonstration_rig")
    return DemonstrationDiagram(diagram, parts.plant, parts.models, demonstrator, parts.loggers, x0, visualizer)


def rig_recording(task: Task, rig: RigConfig, t, pose, wrench, true_x, *, name: str, seed: int, source: str,
                  strategy=(), loops=()) -> Recording:
    """A run on the rig as a :class:`.recording.Recording`.

    ``t`` ``(N,)`` [s], ``pose`` ``(N, 4)``, ``wrench`` ``(N, 3)`` and the true configuration
    ``true_x`` ``(N, 4)``; the PM triples are the oracle's on ``true_x``, debounced as the rig's
    PM is, and the run is incomplete unless it ends in the goal.
    """
    sets, triples = task.oracle.label_path(true_x, debounce=rig.pm_debounce)
    meta = RecordingMetadata(
        name=name, strategy=list(strategy), loops=list(loops), seed=seed,
        sample_rate_hz=rig.sample_rate, pose_noise=list(rig.pose_sigma), wrench_noise=list(rig.wrench_sigma),
        pm_debounce=rig.pm_debounce, geometry_sha256=task.geometry.sha256, geometry_name=task.geometry.name,
        incomplete=task.oracle.state_id(sets[-1]) != GOAL_STATE, free_state=FREE_STATE, goal_state=GOAL_STATE,
        source=source)
    return Recording.from_triples(meta, t, pose, wrench, triples, true_pose=true_x)
