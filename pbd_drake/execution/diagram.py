"""The execution of thesis Fig. 2.3 as Drake diagrams: the cell (:func:`MakeExecutionCell`), the HDS
controller around it (:func:`AddHdsController`), and both with loggers (:func:`MakeExecutionDiagram`).

::

    EventPathPlanner ─► DiscreteEventController ─► HybridForcePositionController ─► plant
           (σ)               ▲  (setpoint, surface)        ▲ (arm state, pose, wrench)   │
                             └──── ProcessMonitor ◄────────┴──── sensors ◄──────────────┘
                             ▲             │  ▲
                             └─ SupportRegistration ◄─ (pose)

``support_registration`` estimates each support's displacement from the monitor's contact
states at the measured pose (logged as ``support_displacement``); the process monitor and the
discrete event controller take it (``RegistrationConfig.used_downstream``).

The cell is the station, as Drake's ``hardware_sim`` and RussTedrake/manipulation's stations
build one: a subdiagram of the plant and its sensors, with exported ports. The plant holds the
supports, the spindle on the base-board (planar joint, sprung head), and the arm
(``models/scorbot``) holding the spindle's block through a compliant grasp (:mod:`.arm`). The
sensors are the rig's: the pose sensor and the two support force/torque sensors with their
noise, combined into the spindle wrench. The spindle slides on the base-board with the rig's
friction.

The cell's ports: input ``joint_torques`` (5: the arm's motors [N m]); outputs
``measured_pose`` (4), ``measured_wrench`` (3), ``left_wrench`` and ``right_wrench`` (3 each:
the supports' own sensors), ``arm_state`` (10: the motor joints' encoders ``[q; v]``) and
``configuration`` (4: the spindle's true ``[y, z, θ, δ]``, for the oracle monitor and the
trace; nothing the learned system runs on reads it).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..demonstration.hand import BaseBoardFriction
from ..demonstration.rig import GRAVITY, AddRigSensors
from ..systems.command_supports import contact_normals_of
from ..systems.discrete_event_controller import DiscreteEventController
from ..systems.event_path_planner import EventPathPlanner
from ..systems.hybrid_controller import HybridForcePositionController
from ..systems.process_monitor import ProcessMonitor
from ..systems.skill_vocabulary import SkillVocabulary
from ..systems.state_relations import StateSets
from ..systems.support_registration import SupportRegistration
from .arm import AddArm, ArmModels, ArmOnlyPlant, motor_state_selector
from .config import ExecutionConfig


@dataclass
class ExecutionCell:
    """What :func:`MakeExecutionCell` returns: the cell's diagram and handles into it."""

    diagram: object
    plant: object
    models: object       # SpindleTaskModels
    arm: ArmModels
    visualizer: object | None = None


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
    cell: ExecutionCell | None = None


def _arm_only_plant(config):
    """The hybrid controller's plant of the arm alone (:func:`.arm.ArmOnlyPlant`)."""
    return ArmOnlyPlant(config)


def MakeExecutionCell(task, config: ExecutionConfig | None = None, meshcat=None) -> ExecutionCell:
    """The execution cell on ``task`` (its true geometry: the world simulated) as one subdiagram
    with the ports of the module docstring; drawn in ``meshcat`` if given."""
    from pydrake.multibody.plant import AddMultibodyPlant
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import Demultiplexer, MatrixGain

    from ..task.drake_models import AddIllustration, AddSpindleTask, UseHydroelasticContact, plant_config

    config = config or ExecutionConfig()
    rig = config.rig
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

    # sensors, as on the demonstration rig; the arm's encoders; the spindle's true configuration
    sensors = AddRigSensors(builder, plant, models, rig)
    configuration = add(Demultiplexer([4, 4]), "spindle_configuration")
    builder.Connect(spindle_state, configuration.get_input_port(0))
    encoders = add(MatrixGain(motor_state_selector(plant, arm.instance)), "arm_encoders")
    builder.Connect(plant.get_state_output_port(arm.instance), encoders.get_input_port())

    builder.ExportInput(plant.get_actuation_input_port(arm.instance), "joint_torques")
    builder.ExportOutput(sensors.pose.GetOutputPort("measured_pose"), "measured_pose")
    builder.ExportOutput(sensors.wrench.GetOutputPort("measured_wrench"), "measured_wrench")
    for side in ("left", "right"):
        builder.ExportOutput(sensors.jr3[side].GetOutputPort("wrench"), f"{side}_wrench")
    builder.ExportOutput(encoders.get_output_port(), "arm_state")
    builder.ExportOutput(configuration.get_output_port(0), "configuration")
    visualizer = AddIllustration(builder, scene_graph, meshcat)
    diagram = builder.Build()
    diagram.set_name("execution_cell")
    return ExecutionCell(diagram, plant, models, arm, visualizer)


def AddHdsController(builder, cell, skill, config: ExecutionConfig, task) -> dict:
    """Add the HDS around ``cell`` (the :func:`MakeExecutionCell` subdiagram, already in ``builder``):
    the process monitor, the event path planner, the discrete event controller, the hybrid
    force/position controller and (with ``config.registration``) the online registration, from
    ``skill`` (a :class:`..learning.skill.Skill`) as ``config`` says. ``task`` serves only the
    oracle monitor (``config.monitor == "oracle"``). Returns name → system."""
    rig = config.rig

    def add(system, name):
        system.set_name(name)
        return builder.AddSystem(system)

    def out(name):
        return cell.GetOutputPort(name)

    sets = skill.cspace.states
    if config.monitor == "learned":
        pm = add(ProcessMonitor.learned(skill.cspace, skill.process_monitor, rate=rig.sample_rate), "process_monitor")
        builder.Connect(out("measured_pose"), pm.GetInputPort("pose"))
    else:  # the truth in the skill's words: the DEC reads the sets of states it never learned too
        vocabulary = SkillVocabulary(task.oracle, skill.cspace.states)
        sets = StateSets(skill.cspace.states, vocabulary.decode)
        pm = add(ProcessMonitor.oracle(task.oracle, skill.cspace.free_state, debounce=rig.pm_debounce,
                                       rate=rig.sample_rate, vocabulary=vocabulary), "process_monitor")
        builder.Connect(out("configuration"), pm.GetInputPort("pose"))
    builder.Connect(out("measured_wrench"), pm.GetInputPort("wrench"))
    weights = skill.weights_of(config.preset)
    commanded = EventPathPlanner.commanded_of(skill.commands)
    epp = add(EventPathPlanner(skill.automaton, weights, commanded=commanded) if weights is not None else
              EventPathPlanner.fixed(skill.automaton, skill.path(config.preset).states, commanded),
              "event_path_planner")
    dec = add(DiscreteEventController(skill.commands, skill.cspace.characteristic_length, config.controller,
                                      rate=rig.sample_rate, constraint_sets=sets,
                                      contact_normals=contact_normals_of(skill.cspace, skill.commands),
                                      cspace=skill.cspace),
              "discrete_event_controller")
    grasp_height = task.geometry.drake.spindle_height + config.arm.block_height     # the gripper above the board
    cc = add(HybridForcePositionController(skill.cspace, ArmOnlyPlant(config.arm), grasp_height, config.gains),
             "hybrid_controller")
    builder.Connect(pm.GetOutputPort("contact_state"), dec.GetInputPort("contact_state"))
    builder.Connect(epp.GetOutputPort("desired_path"), dec.GetInputPort("desired_path"))
    builder.Connect(dec.GetOutputPort("replan_from"), epp.GetInputPort("from_state"))
    for name in ("measured_pose", "measured_wrench"):
        builder.Connect(out(name), dec.GetInputPort(name))
        builder.Connect(out(name), cc.GetInputPort(name))
    if config.controller.confirm_load > 0:
        for side in ("left", "right"):
            builder.Connect(out(f"{side}_wrench"), dec.GetInputPort(f"{side}_wrench"))
    builder.Connect(dec.GetOutputPort("setpoint"), cc.GetInputPort("setpoint"))
    builder.Connect(dec.GetOutputPort("surface_state"), cc.GetInputPort("surface_state"))
    builder.Connect(out("arm_state"), cc.GetInputPort("arm_state"))
    builder.Connect(cc.GetOutputPort("joint_torques"), cell.GetInputPort("joint_torques"))
    systems = {"process_monitor": pm, "event_path_planner": epp, "discrete_event_controller": dec,
               "hybrid_controller": cc}
    if config.registration is not None:
        systems["support_registration"] = _add_registration(builder, cell, skill, config, pm, dec)
    return systems


def _add_registration(builder, cell, skill, config: ExecutionConfig, pm, dec):
    """The online registration of the supports, fed by the cell's sensors and the monitor, feeding
    the monitor and the controller (``RegistrationConfig.used_downstream``)."""
    registration = SupportRegistration(skill.cspace, config.registration,
                                       rate=config.rig.sample_rate / config.registration.every)
    registration.set_name("support_registration")
    builder.AddSystem(registration)
    builder.Connect(cell.GetOutputPort("measured_pose"), registration.GetInputPort("pose"))
    builder.Connect(pm.GetOutputPort("contact_state"), registration.GetInputPort("contact_state"))
    builder.Connect(cell.GetOutputPort("measured_wrench"), registration.GetInputPort("wrench"))
    for side in ("left", "right"):
        builder.Connect(cell.GetOutputPort(f"{side}_wrench"), registration.GetInputPort(f"{side}_wrench"))
    builder.Connect(dec.GetOutputPort("path_states"), registration.GetInputPort("path_states"))
    if config.registration.used_downstream:
        for user in (pm, dec):
            builder.Connect(registration.GetOutputPort("support_displacement"),
                            user.GetInputPort("support_displacement"))
        if config.registration.uncertainty_downstream:
            builder.Connect(registration.GetOutputPort("unregistered_sigma"), pm.GetInputPort("displacement_sigma"))
    return registration


def MakeExecutionDiagram(task, skill, config: ExecutionConfig | None = None, meshcat=None) -> ExecutionDiagram:
    """The execution for ``skill`` (a :class:`..learning.skill.Skill`) on ``task``: the cell
    (:func:`MakeExecutionCell`), the HDS around it (:func:`AddHdsController`) and loggers of the
    trace (true configuration, setpoint, contact state, measured wrench, the registration's
    estimate) at the sensor rate."""
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import LogVectorOutput

    config = config or ExecutionConfig()
    config.check()
    builder = DiagramBuilder()
    cell = MakeExecutionCell(task, config, meshcat)
    station = builder.AddSystem(cell.diagram)
    systems = AddHdsController(builder, station, skill, config, task)
    dec, pm = systems["discrete_event_controller"], systems["process_monitor"]
    period = 1.0 / config.rig.sample_rate
    logged = [("configuration", station.GetOutputPort("configuration")), ("setpoint", dec.GetOutputPort("setpoint")),
              ("contact_state", pm.GetOutputPort("contact_state")),
              ("measured_wrench", station.GetOutputPort("measured_wrench"))]
    if "support_registration" in systems:
        logged.append(("support_displacement", systems["support_registration"].GetOutputPort("support_displacement")))
    loggers = {name: LogVectorOutput(port, builder, period) for name, port in logged}
    for name, logger in loggers.items():
        logger.set_name(f"log_{name}")
    diagram = builder.Build()
    diagram.set_name("execution")
    return ExecutionDiagram(diagram, cell.plant, cell.models, cell.arm, systems, cell.visualizer, loggers, cell)
