"""One whole simulated execution: ``simulate_execution(skill, preset=..., seed=...)``."""

from __future__ import annotations

import time
from dataclasses import dataclass, field, fields, replace

import numpy as np

from .arm import solve_grasp
from .config import ExecutionConfig
from .diagram import MakeExecutionDiagram
from .perturbation import Perturbation, perturbed_config, perturbed_task


def in_goal_formation(oracle, true_state: int, goal: int) -> bool:
    """Every contact of the goal state ``goal`` is truly closed in ``true_state`` (both ids of the
    contact-state ``oracle``): the spindle is in the goal formation. In a world a fixture's
    half-degree off the demonstrations', the formation may hold one more contact as well (e.g. a
    body vertex on the rebate wall beside the one it rests on); that is still the goal."""
    return true_state == goal or oracle.contacts_of_state(goal) <= oracle.contacts_of_state(true_state)


@dataclass
class ExecutionResult:
    """How one execution went.

    Attributes
    ----------
    success : bool
        The discrete event controller reached the goal (its process monitor reported it) and
        the spindle is truly there (:func:`in_goal_formation` of ``true_state``).
    task_time_s : float [s]
        Simulated time to the goal (or to the stop).
    state_sequence : list of int
        States the process monitor reported, in order.
    stop_reason : str
        ``"goal"``, or why the discrete event controller ended the run, ``"max duration"``, or
        ``"simulation failed …"`` when the plant's contact solver did not converge.
    path : list of int
        The desired event path.
    true_state : int
        The contact state of the spindle's true configuration at the stop (ground truth, for
        scoring only).
    wall_time_s : float [s]
    real_time_factor : float
        Simulated seconds per wall-clock second.
    computation_s : dict of str → float [s]
        Wall time spent in each HDS system's callbacks.
    replanned_path : list of int or None
        With ``ExecutionConfig.replan``: the path in force at the end, if the run was replanned.
    support_displacement : list of float or None
        The online registration's estimate at the end, ``[Δy, Δz, Δθ]`` of the left support then
        the right [m, m, rad] (:mod:`..systems.support_registration`), and ``displacement_sigma``
        its standard deviations.
    trace : ExecutionTrace or None
        The run sampled at the sensor rate (not part of :meth:`to_dict`).
    perturbation : Perturbation or None
        What the seed drew from ``ExecutionConfig.perturbation`` (ground truth: scoring only).
    world : Task or None
        The task the run met: the nominal one moved by ``perturbation`` (ground truth: scoring only).
    """

    success: bool
    task_time_s: float
    state_sequence: list[int]
    stop_reason: str
    path: list[int]
    true_state: int
    wall_time_s: float
    real_time_factor: float
    computation_s: dict[str, float] = field(default_factory=dict)
    replanned_path: list[int] | None = None
    support_displacement: list[float] | None = None
    displacement_sigma: list[float] | None = None
    trace: ExecutionTrace | None = field(default=None, repr=False, compare=False)
    perturbation: Perturbation | None = field(default=None, repr=False, compare=False)
    world: object = field(default=None, repr=False, compare=False)

    def to_dict(self) -> dict:
        """The result as JSON-ready data (without the trace and the world)."""
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name not in ("trace", "world", "perturbation")}


@dataclass(frozen=True)
class ExecutionTrace:
    """One execution sampled at the sensor rate.

    Attributes
    ----------
    t : (N,) [s]
    configuration : (N, 4)
        The spindle's true ``[y, z, θ, δ]`` [m, m, rad, m].
    setpoint : (N, 6)
        The discrete event controller's ``[y, z, θ, Fy, Fz, T]`` (NaN with no command).
    contact_state : (N,) int
        The process monitor's state.
    measured_wrench : (N, 3)
        ``[Fy, Fz, T]`` [N, N, N m] as the sensors give it.
    support_displacement : (N, 6) or None
        The online registration's estimate (see :class:`ExecutionResult`).
    """

    t: np.ndarray
    configuration: np.ndarray
    setpoint: np.ndarray
    contact_state: np.ndarray
    measured_wrench: np.ndarray
    support_displacement: np.ndarray | None = None

    @classmethod
    def of(cls, loggers: dict, context) -> ExecutionTrace:
        logs = {name: logger.FindLog(context) for name, logger in loggers.items()}
        n = min(log.num_samples() for log in logs.values())
        data = {name: log.data()[:, :n].T for name, log in logs.items()}
        return cls(t=logs["configuration"].sample_times()[:n], configuration=data["configuration"],
                   setpoint=data["setpoint"], contact_state=np.rint(data["contact_state"][:, 0]).astype(int),
                   measured_wrench=data["measured_wrench"], support_displacement=data.get("support_displacement"))


def initial_context(cell, x0, seed: int):
    """A new context of the execution ``cell`` (an :class:`.diagram.ExecutionDiagram`): its noise
    drawn from ``seed``, the spindle at ``x0`` ``[y, z, θ, δ]`` [m, m, rad, m] (the first command's
    start) and the arm's joints holding it there."""
    from pydrake.common import RandomGenerator

    context = cell.diagram.CreateDefaultContext()
    cell.diagram.SetRandomContext(context, RandomGenerator(int(seed)))
    plant_context = cell.plant.GetMyMutableContextFromRoot(context)
    cell.models.set_configuration(cell.plant, plant_context, np.array(x0, dtype=float))
    for joint, q in zip(cell.arm.joints, solve_grasp(cell.plant, plant_context, cell.arm), strict=True):
        joint.set_angle(plant_context, float(q))
    return context


def simulate_execution(skill, task=None, config: ExecutionConfig | None = None, *, preset: str | None = None,
                       seed: int = 0, meshcat=None) -> ExecutionResult:
    """Run one execution of ``skill`` on ``task`` (``None``: the bundled one) as ``config`` says
    (``None``: :class:`.config.ExecutionConfig`'s defaults), along the event path of ``preset``
    (``None``: ``config.preset``), from the first command's start.

    ``seed`` draws the sensors' noise and, from ``config.perturbation``, the world's perturbation
    (:mod:`.perturbation`): the supports the run meets and the arm that meets them. The result
    keeps the draw and the world it made, for scoring."""
    from pydrake.systems.analysis import Simulator

    from ..learning.position_commands import CommandError
    from ..task import load_task

    nominal = task or load_task()
    config = config or ExecutionConfig()
    if preset is not None:
        config = replace(config, preset=preset)
    drawn = config.perturbation.sample(seed)
    task, config = perturbed_task(nominal, drawn), perturbed_config(config, drawn)
    path = skill.path(config.preset).states
    try:
        first = skill.commands.get(path[0], None, path[1])
    except CommandError as exc:  # nowhere to start from: the run ends before it begins, reported, not raised
        return ExecutionResult(success=False, task_time_s=0.0, state_sequence=[path[0]],
                               stop_reason=str(exc).split(":")[0], path=list(path), true_state=path[0],
                               wall_time_s=0.0, real_time_factor=0.0, perturbation=drawn, world=task)
    cell = MakeExecutionDiagram(task, skill, config, meshcat=meshcat)
    context = initial_context(cell, first.position.X[0], seed)
    simulator = Simulator(cell.diagram, context)
    plant_context = cell.plant.GetMyMutableContextFromRoot(context)
    if cell.visualizer is not None:
        cell.visualizer.StartRecording()
    start = time.perf_counter()
    simulator.Initialize()
    failure = None
    try:
        status = simulator.AdvanceTo(config.max_duration_s)
    except RuntimeError as exc:   # the contact solver gave up: the run ends there, reported, not raised
        status, failure = None, f"simulation failed at {context.get_time():.3f} s: {str(exc).splitlines()[0]}"
    wall = time.perf_counter() - start
    if cell.visualizer is not None:
        cell.visualizer.StopRecording()
        cell.visualizer.PublishRecording()
    dec = cell.systems["discrete_event_controller"]
    dec_context = dec.GetMyContextFromRoot(context)
    progress = dec.progress(dec_context)
    t = context.get_time()
    true_state = int(task.oracle.read(cell.models.configuration(cell.plant, plant_context)).state)
    displacement = displacement_sigma = None
    if "support_registration" in cell.systems:
        registration = cell.systems["support_registration"]
        reg_context = registration.GetMyContextFromRoot(context)
        displacement = [float(v) for v in registration.GetOutputPort("support_displacement").Eval(reg_context)]
        displacement_sigma = [float(v) for v in registration.GetOutputPort("displacement_sigma").Eval(reg_context)]
    if failure is not None:
        reason = failure
    else:
        reason = progress.outcome or ("max duration" if status.reason() == status.ReturnReason.kReachedBoundaryTime
                                      else status.FormatMessage())
    return ExecutionResult(
        success=progress.outcome == "goal" and in_goal_formation(task.oracle, true_state, path[-1]),
        task_time_s=float(t),
        state_sequence=list(progress.visited), stop_reason=reason, path=list(path), true_state=true_state,
        wall_time_s=wall, real_time_factor=float(t / wall) if wall > 0 else 0.0,
        computation_s={name: float(getattr(s, "compute_s", 0.0)) for name, s in cell.systems.items()},
        replanned_path=list(progress.path) if progress.replans else None,
        support_displacement=displacement, displacement_sigma=displacement_sigma,
        trace=ExecutionTrace.of(cell.loggers, context), perturbation=drawn, world=task)
