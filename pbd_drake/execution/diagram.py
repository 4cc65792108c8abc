"""``MakeExecutionDiagram``: the execution cell of thesis Fig. 2.3 as one Drake diagram.

::

    EventPathPlanner ─► DiscreteEventController ─► HybridForcePositionController ─► plant
           (σ)               ▲  (setpoint, surface)        ▲ (arm state, pose, wrench)   │
                             └──── ProcessMonitor ◄────────┴──── sensors ◄──────────────┘
                             ▲             │  ▲
                             └─ SupportRegistration ◄─ (pose)

``support_registration`` estimates each support's displacement from the monitor's contact
states at the measured pose (logged as ``support_displacement``); the process monitor and the
discrete event controller take it (``RegistrationConfig.used_downstream``).

The plant holds the supports, the spindle on the base-board (planar joint, sprung head),
and the arm (``models/scorbot``) holding the spindle's block through a compliant grasp
(:mod:`.arm`). The sensors are the rig's: the pose sensor and the two support force/torque
sensors with their noise, combined into the spindle wrench. The spindle slides on the
base-board with the rig's friction.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..demonstration.hand import BaseBoardFriction
from ..demonstration.rig import GRAVITY, AddRigSensors, RigConfig
from ..systems.discrete_event_controller import DiscreteEventController
from ..systems.event_path_planner import EventPathPlanner
from ..systems.hybrid_controller import HybridForcePositionController, HybridGains
from ..systems.process_monitor import ProcessMonitor
from ..systems.support_registration import RegistrationConfig, SupportRegistration
from .arm import AddArm, ArmConfig, ArmModels, motor_state_selector


@dataclass(frozen=True)
class ExecutionConfig:
    """The execution cell.

    Attributes
    ----------
    preset : str
        Which of the skill's presets gives the event path.
    monitor : str
        ``"learned"`` (the skill's process monitor) or ``"oracle"`` (true geometry, true pose).
    speed : float [m/s]
        Along each ``P(t)``, in the C-space metric.
    timeout_s : float [s]
        Longest time in one state.
    unexpected_hold_s : float [s]
        How long an off-path state must persist to end the run.
    max_duration_s : float [s]
        Longest run.
    rig : RigConfig
        Plant step, sensor rate and noise, base-board friction: the demonstration rig's, with
        a 2 ms plant step (the arm's reflected inertia keeps it stable; 1 ms halves the speed).
    arm : ArmConfig
    gains : HybridGains
    contact : str
        ``"hydroelastic"`` (compliant spindle, rigid supports: pressure fields,
        :func:`..task.drake_models.UseHydroelasticContact`) or ``"point"`` (the demonstration
        rig's contact). Point contact between the convex pieces reports a wrong normal when a
        spindle corner sits in a support's rebate just past a piece's corner (the penetration
        solver's direction, not the geometry's), which holds the spindle back with tens of
        newtons; the pressure fields do not.
    hydroelastic_modulus : float [Pa]
    replan : bool
        On an unexpected state, continue on the event path planner's σ from it when A_D has
        one (off by default: the thesis's robot counted an unexpected state as a failure).
    contact_approximation : str
        The plant's discrete contact approximation (:func:`..task.drake_models.plant_config`).
        ``"similar"`` by default: with ``"sap"`` (the demonstration rig's) the contact solver
        failed to converge in 3 to 6 of 30 unperturbed runs of the bundled skill, with the head
        chattering on an edge; with ``"similar"`` in none of 60 (docs/execution.md).
    overrun : float [m]
        How far past a command's end the setpoint goes off the contacts its event leaves while
        the event has not happened (:class:`..systems.timed_command.TimedCommand`;
        0: held at the end, as the thesis's robot did).
    event_hold_s : float [s]
        How long the process monitor must report a state ahead on the path before the
        discrete event controller takes the event (0: at once, as in the thesis).
    approach : bool
        On an event, go straight from the measured pose to the next command's nearest point
        at the command speed, instead of jumping there.
    guard : float [m]
        How far past its end a command whose event only makes contacts goes on, slowly, along
        its last direction until the contact is felt (the discrete event controller's
        ``guard``; 0: held at the end, as the thesis's robot did).
    contact_load : float [N]
        The least measured force that shows the first contact made (the discrete event
        controller's ``contact_load``; 0: the monitor's word alone, as in the thesis).
    guard_slow : float
        The speed factor past such a command's end (and over its last ``guard_zone``).
    guard_zone : float [m]
        How far before the end such a command slows down already (0 by default: slowing over
        the last 2 mm gave 3 false goals in 6 unperturbed runs of the time path, the learned
        monitor taking the goal's lip contact from the pose for longer near it).
    confirm_load : float [N]
        The least load each contact an event gains must carry by its support's own force sensor
        before the discrete event controller takes the event (its ``confirm_load``; 0: the
        monitor's word alone, as in the thesis).
    alternates : bool
        Let an off-path state for which the skill holds a command toward the path's next state
        (from another demonstrated route) take the current or the next state's place (the
        discrete event controller's ``alternates``; off: the thesis's fixed path).
    made_shift : bool
        A command whose event makes contacts moves, toward its end, with the registered
        translation of the supports of the contacts it makes rather than of those its state
        holds (the discrete event controller's ``made_shift``). Off by default: at 20 trials per
        path under the default perturbation it changed no count, and with it an unperturbed run
        of demonstrator seed 5's skill timed out at the true goal (docs/guarded-transitions.md).
    felt_event_s : float [s]
        An event that makes contacts (not the goal's) is taken once its contacts have been felt
        for this long on their supports' own sensors along their learned normals, while the
        monitor does not yet report them (the discrete event controller's ``felt_event_s``;
        needs ``confirm_load`` > 0, which connects those sensors; 0: the monitor's word alone).
        0.25 s outlasts the registration's settling and felt samples (0.1 s, then 6 samples at
        60 Hz), so that the support is registered from the contact before the next command plays
        (at 0.05 s the next command, still in the unregistered frame, lifted the body off the
        contact just taken).
    goal_lag : float [m]
        The goal is taken only once the goal's guarded command's setpoint is this far ahead of the
        measured pose (the spindle stopped by the goal's contact), by the monitor's report or, with
        ``felt_event_s``, by its new contacts' load alone (the discrete event controller's
        ``goal_lag``; 0: the monitor's report, load-confirmed).
    registration : RegistrationConfig or None
        The online registration of the supports
        (:class:`..systems.support_registration.SupportRegistration`): its prior and gates
        (``None``: none in the diagram).
    """

    preset: str = "even"
    monitor: str = "learned"
    speed: float = 0.01
    timeout_s: float = 15.0
    unexpected_hold_s: float = 0.1
    max_duration_s: float = 120.0
    rig: RigConfig = field(default_factory=lambda: RigConfig(time_step=2e-3))
    arm: ArmConfig = field(default_factory=ArmConfig)
    gains: HybridGains = field(default_factory=HybridGains)
    contact: str = "hydroelastic"
    hydroelastic_modulus: float = 3e8
    replan: bool = False
    contact_approximation: str = "similar"
    overrun: float = 0.003
    event_hold_s: float = 0.05
    approach: bool = True
    guard: float = 0.004
    contact_load: float = 0.5
    guard_slow: float = 0.25
    guard_zone: float = 0.0
    confirm_load: float = 0.3
    alternates: bool = True
    made_shift: bool = False
    felt_event_s: float = 0.25
    goal_lag: float = 0.001
    registration: RegistrationConfig | None = field(default_factory=RegistrationConfig)

    def with_overrun(self, overrun: float | None) -> ExecutionConfig:
        """This config with ``overrun`` [m] (``None``: keep this one's, e.g. the 3 mm default)."""
        return self if overrun is None else replace(self, overrun=float(overrun))


@dataclass
class ExecutionDiagram:
    """What :func:`MakeExecutionDiagram` returns: the diagram and handles into it."""

    diagram: object
    plant: object
    models: object       # SpindleTaskModels
    arm: ArmModels
    systems: dict        # name → the HDS LeafSystem
    visualizer: object | None = None
    loggers: dict = field(default_factory=dict)   # name → VectorLogSink, at the sensor rate


def _arm_only_plant(config: ArmConfig):
    """A plant of the arm alone (base welded as in the cell) for the controller's kinematics."""
    from pydrake.math import RigidTransform
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant

    from .arm import ARM_SDF

    plant = MultibodyPlant(0.0)
    (instance,) = Parser(plant).AddModels(str(ARM_SDF))
    y, z = config.base_position
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base", instance), RigidTransform([y, z, 0.0]))
    plant.Finalize()
    return plant


def MakeExecutionDiagram(task, skill, config: ExecutionConfig = ExecutionConfig(), meshcat=None) -> ExecutionDiagram:
    """Build the execution cell for ``skill`` (a :class:`..learning.skill.Skill`) on ``task``."""
    from pydrake.multibody.plant import AddMultibodyPlant
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import Demultiplexer, LogVectorOutput, MatrixGain

    from ..task.drake_models import (
        AddIllustration,
        AddSpindleTask,
        UseHydroelasticContact,
        plant_config,
    )

    rig = config.rig
    if config.contact not in ("point", "hydroelastic"):
        raise ValueError(f"contact must be 'point' or 'hydroelastic', not {config.contact!r}")
    builder = DiagramBuilder()
    contact_model = "point" if config.contact == "point" else "hydroelastic_with_fallback"
    plant, scene_graph = AddMultibodyPlant(plant_config(rig.time_step, contact_model, config.contact_approximation),
                                           builder)
    plant.set_name("plant")
    models = AddSpindleTask(plant, task)
    if config.contact == "hydroelastic":
        UseHydroelasticContact(plant, scene_graph, models, config.hydroelastic_modulus)
    arm = AddArm(plant, models.body, models.spindle_height, config.arm)
    plant.Finalize()

    def add(system, name):
        system.set_name(name)
        return builder.AddSystem(system)

    g = task.geometry
    mass = g.drake.body_mass + g.drake.head_mass
    spindle_state = plant.get_state_output_port(models.spindle)

    # the base-board's friction on the spindle's planar joint and head
    friction = add(BaseBoardFriction(rig.board_friction, mass * GRAVITY, rig.block_radius), "base_board_friction")
    select = np.zeros((plant.num_velocities(), 4))
    for i in range(3):
        select[models.planar_joint.velocity_start() + i, i] = 1.0
    select[models.head_joint.velocity_start(), 3] = 1.0
    to_plant = add(MatrixGain(select), "friction_to_plant")
    builder.Connect(spindle_state, friction.GetInputPort("spindle_state"))
    builder.Connect(friction.GetOutputPort("generalized_force"), to_plant.get_input_port())
    builder.Connect(to_plant.get_output_port(), plant.get_applied_generalized_force_input_port())

    # sensors, as on the demonstration rig
    sensors = AddRigSensors(builder, plant, models, rig)
    pose, wrench = sensors.pose, sensors.wrench

    # the spindle's true configuration [y, z, θ, δ] (the oracle monitor's input, and the trace)
    configuration = add(Demultiplexer([4, 4]), "spindle_configuration")
    builder.Connect(spindle_state, configuration.get_input_port(0))

    # the four HDS systems
    if config.monitor == "learned":
        pm = add(ProcessMonitor.learned(skill.cspace, skill.process_monitor, rate=rig.sample_rate), "process_monitor")
        builder.Connect(pose.GetOutputPort("measured_pose"), pm.GetInputPort("pose"))
    elif config.monitor == "oracle":
        pm = add(ProcessMonitor.oracle(task.oracle, skill.cspace.free_state, debounce=rig.pm_debounce,
                                       rate=rig.sample_rate), "process_monitor")
        builder.Connect(configuration.get_output_port(0), pm.GetInputPort("pose"))
    else:
        raise ValueError(f"monitor must be 'learned' or 'oracle', not {config.monitor!r}")
    builder.Connect(wrench.GetOutputPort("measured_wrench"), pm.GetInputPort("wrench"))
    weights = skill.weights_of(config.preset)
    commanded = EventPathPlanner.commanded_of(skill.commands)
    epp = add(EventPathPlanner(skill.automaton, weights, commanded=commanded) if weights is not None else
              EventPathPlanner.fixed(skill.automaton, skill.path(config.preset).states, commanded),
              "event_path_planner")
    dec = add(DiscreteEventController(skill.commands, skill.cspace.characteristic_length, speed=config.speed,
                                      timeout_s=config.timeout_s, unexpected_hold_s=config.unexpected_hold_s,
                                      rate=rig.sample_rate, constraint_sets=skill.cspace.states,
                                      replan=config.replan, overrun=config.overrun,
                                      event_hold_s=config.event_hold_s, approach=config.approach,
                                      guard=config.guard, guard_slow=config.guard_slow,
                                      guard_zone=config.guard_zone, contact_load=config.contact_load,
                                      contact_normals=DiscreteEventController.contact_normals_of(skill.cspace,
                                                                                                 skill.commands),
                                      cspace=skill.cspace, confirm_load=config.confirm_load,
                                      alternates=config.alternates,
                                      made_shift=config.made_shift, felt_event_s=config.felt_event_s,
                                      goal_lag=config.goal_lag),
             "discrete_event_controller")
    grasp_height = models.spindle_height + config.arm.block_height
    cc = add(HybridForcePositionController(skill.cspace, _arm_only_plant(config.arm), grasp_height, config.gains),
             "hybrid_controller")
    builder.Connect(pm.GetOutputPort("contact_state"), dec.GetInputPort("contact_state"))
    builder.Connect(epp.GetOutputPort("desired_path"), dec.GetInputPort("desired_path"))
    builder.Connect(dec.GetOutputPort("replan_from"), epp.GetInputPort("from_state"))
    builder.Connect(pose.GetOutputPort("measured_pose"), dec.GetInputPort("measured_pose"))
    builder.Connect(wrench.GetOutputPort("measured_wrench"), dec.GetInputPort("measured_wrench"))
    if config.confirm_load > 0:
        for side in ("left", "right"):
            builder.Connect(sensors.jr3[side].GetOutputPort("wrench"), dec.GetInputPort(f"{side}_wrench"))
    builder.Connect(dec.GetOutputPort("setpoint"), cc.GetInputPort("setpoint"))
    builder.Connect(dec.GetOutputPort("surface_state"), cc.GetInputPort("surface_state"))
    builder.Connect(pose.GetOutputPort("measured_pose"), cc.GetInputPort("measured_pose"))
    builder.Connect(wrench.GetOutputPort("measured_wrench"), cc.GetInputPort("measured_wrench"))
    encoders = add(MatrixGain(motor_state_selector(plant, arm.instance)), "arm_encoders")
    builder.Connect(plant.get_state_output_port(arm.instance), encoders.get_input_port())
    builder.Connect(encoders.get_output_port(), cc.GetInputPort("arm_state"))
    builder.Connect(cc.GetOutputPort("joint_torques"), plant.get_actuation_input_port(arm.instance))

    # where the supports really are, from contact (beyond the thesis)
    registration = None
    if config.registration is not None:
        registration = add(SupportRegistration(skill.cspace, config.registration,
                                               rate=rig.sample_rate / config.registration.every),
                           "support_registration")
        builder.Connect(pose.GetOutputPort("measured_pose"), registration.GetInputPort("pose"))
        builder.Connect(pm.GetOutputPort("contact_state"), registration.GetInputPort("contact_state"))
        builder.Connect(wrench.GetOutputPort("measured_wrench"), registration.GetInputPort("wrench"))
        for side in ("left", "right"):
            builder.Connect(sensors.jr3[side].GetOutputPort("wrench"), registration.GetInputPort(f"{side}_wrench"))
        builder.Connect(dec.GetOutputPort("path_states"), registration.GetInputPort("path_states"))
        if config.registration.used_downstream:
            for user in (pm, dec):
                builder.Connect(registration.GetOutputPort("support_displacement"),
                                user.GetInputPort("support_displacement"))
            if config.registration.uncertainty_downstream:
                builder.Connect(registration.GetOutputPort("unregistered_sigma"),
                                pm.GetInputPort("displacement_sigma"))

    # the trace of the run: true spindle configuration, setpoint, contact state, measured wrench
    period = 1.0 / rig.sample_rate
    logged = [("configuration", configuration.get_output_port(0)), ("setpoint", dec.GetOutputPort("setpoint")),
              ("contact_state", pm.GetOutputPort("contact_state")),
              ("measured_wrench", wrench.GetOutputPort("measured_wrench"))]
    if registration is not None:
        logged.append(("support_displacement", registration.GetOutputPort("support_displacement")))
    loggers = {name: LogVectorOutput(port, builder, period) for name, port in logged}
    for name, logger in loggers.items():
        logger.set_name(f"log_{name}")

    visualizer = AddIllustration(builder, scene_graph, meshcat)
    diagram = builder.Build()
    diagram.set_name("execution_cell")
    systems = {"process_monitor": pm, "event_path_planner": epp, "discrete_event_controller": dec,
               "hybrid_controller": cc}
    if registration is not None:
        systems["support_registration"] = registration
    return ExecutionDiagram(diagram, plant, models, arm, systems, visualizer, loggers)
