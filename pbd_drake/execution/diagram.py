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

from dataclasses import dataclass, field

import numpy as np

from ..demonstration.hand import BaseBoardFriction
from ..demonstration.rig import GRAVITY, AddRigSensors
from ..systems.discrete_event_controller import DiscreteEventController
from ..systems.event_path_planner import EventPathPlanner
from ..systems.hybrid_controller import HybridForcePositionController
from ..systems.process_monitor import ProcessMonitor
from ..systems.support_registration import SupportRegistration
from .arm import AddArm, ArmConfig, ArmModels, motor_state_selector
from .config import ExecutionConfig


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
    dec = add(DiscreteEventController(skill.commands, skill.cspace.characteristic_length, config.controller,
                                      rate=rig.sample_rate, constraint_sets=skill.cspace.states,
                                      contact_normals=DiscreteEventController.contact_normals_of(skill.cspace,
                                                                                                 skill.commands),
                                      cspace=skill.cspace),
             "discrete_event_controller")
    grasp_height = models.spindle_height + config.arm.block_height
    cc = add(HybridForcePositionController(skill.cspace, _arm_only_plant(config.arm), grasp_height, config.gains),
             "hybrid_controller")
    builder.Connect(pm.GetOutputPort("contact_state"), dec.GetInputPort("contact_state"))
    builder.Connect(epp.GetOutputPort("desired_path"), dec.GetInputPort("desired_path"))
    builder.Connect(dec.GetOutputPort("replan_from"), epp.GetInputPort("from_state"))
    builder.Connect(pose.GetOutputPort("measured_pose"), dec.GetInputPort("measured_pose"))
    builder.Connect(wrench.GetOutputPort("measured_wrench"), dec.GetInputPort("measured_wrench"))
    if config.controller.confirm_load > 0:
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
