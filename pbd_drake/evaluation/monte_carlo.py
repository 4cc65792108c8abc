"""Monte Carlo executions of a skill under a physical perturbation model (thesis §5.4.2, Table 5.2).

The thesis ran each strategy ten times on the Scorbot and counted successes; its failures
came from the arm's flexibility and backlash. A trial here is one
:func:`..execution.run.simulate_execution` of one preset's event path with its own seed,
which draws (:class:`PerturbationModel`, all independent, zero-mean unless said):

- each support's pose: offsets in ``y`` and ``z`` [m] and a rotation [rad] about the
  base-board normal, moving the true geometry (the simulated world and the contact-state
  oracle that scores the run) while the skill keeps what it learned on the nominal one;
- the grasp: where the gripper holds the block on the body (``y``, ``z`` offsets [m]) and the
  grasp's stiffness (a factor on the bushing's);
- the arm's backlash: a factor on every joint's gear play;
- the sensors' noise: the rig's pose and wrench noise, seeded.

Trials run in parallel on a :class:`.backends.Backend` (local worker processes, each loading
the skill file itself, or a Ray cluster) and come back as plain rows (:class:`TrialRow`), one
per trial. :meth:`PerturbationModel.scaled` multiplies the model for a sweep of the world's
uncertainty; a seed draws the same perturbation at every scale, scaled.
"""

from __future__ import annotations

import re
from collections import Counter
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class PerturbationModel:
    """Spreads of the perturbations a trial draws (standard deviations unless said).

    Attributes
    ----------
    support_offset : float [m]
        Of each support's ``y`` and ``z`` (a millimetre: supports placed by hand on a board).
    support_rotation : float [rad]
        Of each support's rotation (0.5°).
    grasp_offset : float [m]
        Of the grasp point on the block, along ``y`` and ``z`` of the body.
    grasp_stiffness : (float, float)
        Range of the uniform factor on the grasp bushing's stiffness.
    backlash : (float, float)
        Range of the uniform factor on the arm's gear play.
    scale : float
        The factor on the default model this one is (:meth:`scaled`; 1 for the default, 0 for
        :meth:`none`); recorded with every trial.
    """

    support_offset: float = 0.001
    support_rotation: float = float(np.radians(0.5))
    grasp_offset: float = 0.0005
    grasp_stiffness: tuple[float, float] = (0.8, 1.2)
    backlash: tuple[float, float] = (0.5, 1.5)
    scale: float = 1.0

    @classmethod
    def none(cls) -> "PerturbationModel":
        """No perturbation: only the sensor noise differs between seeds."""
        return cls.scaled(0.0)

    @classmethod
    def scaled(cls, k: float) -> "PerturbationModel":
        """The default model with every spread times ``k`` ≥ 0: offsets and rotations ``k``× as
        large, the stiffness and backlash factors' ranges ``k``× as far from 1 (a factor stays
        above 5 % of nominal). ``scaled(0)`` is :meth:`none`, ``scaled(1)`` the default."""
        if not (k >= 0 and np.isfinite(k)):
            raise ValueError(f"a perturbation scale must be finite and at least 0, got {k}")
        d = cls()

        def spread(lo_hi):
            return tuple(float(max(0.05, 1.0 + k * (v - 1.0))) for v in lo_hi)

        return cls(support_offset=k * d.support_offset, support_rotation=k * d.support_rotation,
                   grasp_offset=k * d.grasp_offset, grasp_stiffness=spread(d.grasp_stiffness),
                   backlash=spread(d.backlash), scale=float(k))

    def to_dict(self) -> dict:
        return {**asdict(self), "grasp_stiffness": list(self.grasp_stiffness), "backlash": list(self.backlash)}

    def sample(self, seed: int) -> "Perturbation":
        rng = np.random.default_rng([int(seed), 5042])   # apart from the sensor-noise stream
        return Perturbation(
            left_support=tuple(float(v) for v in rng.normal(0, [self.support_offset] * 2 + [self.support_rotation])),
            right_support=tuple(float(v) for v in rng.normal(0, [self.support_offset] * 2 + [self.support_rotation])),
            grasp_offset=tuple(float(v) for v in rng.normal(0, self.grasp_offset, size=2)),
            grasp_stiffness=float(rng.uniform(*self.grasp_stiffness)),
            backlash=float(rng.uniform(*self.backlash)))


@dataclass(frozen=True)
class Perturbation:
    """What one trial drew (see :class:`PerturbationModel`).

    ``left_support``, ``right_support``: ``(dy [m], dz [m], dθ [rad])``; ``grasp_offset``:
    ``(dy, dz)`` [m]; ``grasp_stiffness``, ``backlash``: factors.
    """

    left_support: tuple = (0.0, 0.0, 0.0)
    right_support: tuple = (0.0, 0.0, 0.0)
    grasp_offset: tuple = (0.0, 0.0)
    grasp_stiffness: float = 1.0
    backlash: float = 1.0

    def to_dict(self) -> dict:
        return asdict(self)


def perturbed_task(task, p: Perturbation):
    """``task`` with its supports moved by ``p``: the geometry and the oracle follow (the
    simulated world and the truth that scores the run). ``goal`` stays the nominal
    formation's solution: nothing in an execution uses it, and a moved support may bring a
    rebate wall within the nominal file's clearance check of the body's end."""
    import hashlib

    from ..task.load import ContactOracle, Task

    g = task.geometry
    if not any(p.left_support) and not any(p.right_support):
        return task
    polygons = dict(g.polygons)
    for name, (dy, dz, dth) in (("left_support", p.left_support), ("right_support", p.right_support)):
        poly = polygons[name]
        centre = poly.vertices.mean(axis=0)
        c, s = np.cos(dth), np.sin(dth)
        R = np.array([[c, -s], [s, c]])
        polygons[name] = replace(poly, vertices=(poly.vertices - centre) @ R.T + centre + [dy, dz])
    tag = hashlib.sha256(f"{g.sha256}:{p.left_support}:{p.right_support}".encode()).hexdigest()
    geometry = replace(g, polygons=polygons, sha256=tag, _vertex_index={}, _edge_index={})
    return Task(geometry=geometry, oracle=ContactOracle(geometry), goal=task.goal)


def perturbed_config(config, p: Perturbation):
    """``config`` (an :class:`..execution.diagram.ExecutionConfig`) with ``p``'s grasp and backlash."""
    arm = config.arm
    arm = replace(arm, grasp_offset=tuple(p.grasp_offset),
                  grasp_force_stiffness=tuple(p.grasp_stiffness * k for k in arm.grasp_force_stiffness),
                  grasp_torque_stiffness=tuple(p.grasp_stiffness * k for k in arm.grasp_torque_stiffness),
                  backlash=tuple(p.backlash * b for b in arm.backlash))
    return replace(config, arm=arm)


@dataclass
class TrialRow:
    """One trial: what was run, what it drew, how it went (Table 5.2's raw data)."""

    preset: str
    seed: int
    monitor: str
    perturbation: dict
    success: bool
    task_time_s: float
    state_sequence: list
    stop_reason: str
    true_state: int
    computation_s: dict
    wall_time_s: float
    replanned_path: list | None = None
    #: trace samples at which the process monitor's state was the true one, and how many samples
    #: (ground truth: scoring only; :func:`monitor_agreement`)
    monitor_agreed: int = 0
    monitor_samples: int = 0
    #: the :class:`PerturbationModel`'s scale the trial drew from (1: the default model, 0: none)
    perturbation_scale: float = 1.0
    #: the online registration's estimate at the end, ``[Δy, Δz, Δθ]`` left then right [m, m, rad]
    #: about its centres, and its standard deviations
    support_displacement: list | None = None
    displacement_sigma: list | None = None
    #: per support touched in the run, how far it truly moved where it was touched and how far the
    #: registration's estimate is from that [m] (ground truth: scoring only; :func:`registration_score`)
    registration: dict | None = None

    def to_dict(self) -> dict:
        return asdict(self)


def monitor_agreement(task, trace) -> tuple[int, int]:
    """``(agreed, samples)``: at how many of an execution trace's samples the process monitor's
    state (``trace.contact_state``) is the true contact state of the spindle's configuration
    by ``task``'s oracle (the world the trial ran in). Scoring only."""
    X = np.asarray(trace.configuration, dtype=float)
    truth = np.array([task.oracle.state_id(task.oracle.active_contacts(x)) for x in X], dtype=np.int64)
    return int(np.sum(truth == np.asarray(trace.contact_state))), len(X)


_WORKER: dict = {}


def _skill(path: str):
    from ..learning.skill import Skill

    if _WORKER.get("path") != path:
        _WORKER.update(path=path, skill=Skill.load(path))
    return _WORKER["skill"]


def run_trial(skill_path: str | Path, preset: str, seed: int, monitor: str = "learned",
              model: PerturbationModel = PerturbationModel(), max_duration_s: float = 60.0,
              replan: bool = False, overrun: float | None = None, geometry: str | None = None) -> TrialRow:
    """One seeded trial of ``preset`` (a worker process loads the skill and the task once); ``replan``
    and ``overrun`` [m] as :class:`..execution.diagram.ExecutionConfig`'s (``None``: its default);
    ``geometry``: the task's geometry file (``None``: the bundled one)."""
    from ..execution.diagram import ExecutionConfig
    from ..execution.run import simulate_execution
    from ..task import load_task

    skill = _skill(str(skill_path))
    if _WORKER.get("geometry", "") != geometry:
        _WORKER.update(geometry=geometry, task=load_task(geometry))
    p = model.sample(seed)
    task = perturbed_task(_WORKER["task"], p)
    config = perturbed_config(ExecutionConfig(monitor=monitor, max_duration_s=max_duration_s,
                                              replan=replan).with_overrun(overrun), p)
    r = simulate_execution(skill, task, preset=preset, seed=seed, config=config)
    agreed, samples = monitor_agreement(task, r.trace) if r.trace is not None else (0, 0)
    return TrialRow(preset, int(seed), monitor, p.to_dict(), r.success, r.task_time_s, r.state_sequence,
                    r.stop_reason, r.true_state, r.computation_s, r.wall_time_s, r.replanned_path, agreed, samples,
                    float(model.scale), r.support_displacement, r.displacement_sigma,
                    registration_score(_WORKER["task"], task, skill, p, r.trace, r.support_displacement))


def _touched_points(task, trace, support: str, every: int = 12) -> np.ndarray:
    """Where the spindle truly touched ``support`` during a run: the contact vertex of each
    active pair with it, at every ``every``-th trace sample, ``(M, 2)`` [m] in ``task``'s world."""
    g, points = task.geometry, []
    for x in np.asarray(trace.configuration)[::every]:
        for label in task.oracle.active_contacts(x):
            pair = task.oracle.by_label[label]
            if pair.support != support:
                continue
            body, i = g.vertex_owner(pair.vertex)
            R, p = g.frame_pose(body, x)
            points.append(R @ g.polygons[body].vertices[i] + p)
    return np.array(points).reshape(-1, 2)


def registration_score(nominal, world, skill, p: Perturbation, trace, estimate) -> dict | None:
    """How well the online registration found the supports (scoring only: ground truth).

    For each support the spindle touched (by ``world``'s oracle, the trial's true world; ``None``
    when it touched neither), at the
    mean ``q`` of the touched points: ``true_shift`` [m], how far the drawn displacement moved
    ``q`` (about the ``nominal`` polygon's centroid, as :func:`perturbed_task` moves it), and
    ``error`` [m], the distance from that of the shift the estimate gives at ``q``.
    """
    from ..systems.support_registration import SUPPORTS, support_centres

    if trace is None or estimate is None:
        return None
    centres, out = support_centres(skill.cspace), {}
    for k, (name, (dy, dz, dth)) in enumerate(zip(SUPPORTS, (p.left_support, p.right_support))):
        points = _touched_points(world, trace, name)
        if not len(points):
            continue
        q, cp = points.mean(axis=0), nominal.geometry.polygons[name].vertices.mean(axis=0)
        truth = _turn(dth) @ (q - cp) + cp + np.array([dy, dz]) - q
        ey, ez, eth = estimate[3 * k:3 * k + 3]
        est = _turn(eth) @ (q - centres[name]) + centres[name] + np.array([ey, ez]) - q
        out[name] = {"at": [float(v) for v in q], "true_shift": float(np.linalg.norm(truth)),
                     "error": float(np.linalg.norm(est - truth))}
    return out or None


def _turn(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s], [s, c]])


def run_trials(skill_path: str | Path, presets: list[str], trials: int, *, monitor: str = "learned",
               model: PerturbationModel = PerturbationModel(), models: list[PerturbationModel] | None = None,
               jobs: int | None = None, backend=None, first_seed: int = 0, max_duration_s: float = 60.0,
               progress=None, replan: bool = False, overrun: float | None = None,
               geometry: str | Path | None = None, skip: set | frozenset = frozenset(),
               on_run=None) -> list[TrialRow]:
    """``trials`` seeded trials of each preset under ``model`` (or under each of ``models``, a sweep),
    in the world of ``geometry`` (a geometry file; ``None``: the bundled task), on ``backend``
    (a :class:`.backends.Backend`; ``None``: ``jobs`` local worker processes, one per core by default).

    Seeds are ``first_seed … first_seed + trials − 1`` for every preset and model, so presets meet
    the same perturbations. Presets whose event paths are equal share their trials: the weights
    reach the execution only through the event path planner's output (the path), so one seeded
    run stands for all of them (each gets its own row, under its own name).

    ``skip``: ``(scale, preset, seed)`` keys (:func:`.rows_file.record_key`) already done; a run
    is made only if one of its presets' rows is missing, and only missing rows come back.
    ``progress(done, total, row)`` is called as each run ends, ``on_run(rows)`` with that run's
    new rows (e.g. to stream them to a file). Rows come back in (model, preset, seed) order,
    whatever order they finished in.
    """
    from ..learning.skill import Skill
    from .backends import Backend, TrialSpec

    backend = backend or Backend("process", jobs=jobs)
    models = list(models) if models is not None else [model]
    skill = Skill.load(skill_path)
    on_path: dict[tuple, list[str]] = {}          # event path -> its presets; the first runs it
    for preset in presets:
        on_path.setdefault(tuple(skill.path(preset).states), []).append(preset)
    geometry = None if geometry is None else str(geometry)

    def wanted(m, names, seed):
        return [p for p in names if (float(m.scale), p, seed) not in skip]

    work = [TrialSpec(str(skill_path), names[0], first_seed + k, monitor, m, max_duration_s, replan, overrun, geometry)
            for m in models for names in on_path.values() for k in range(trials)
            if wanted(m, names, first_seed + k)]
    done: dict[tuple, TrialRow] = {}
    count = 0

    def finished(spec, row):
        nonlocal count
        count += 1
        rows = [replace(row, preset=p) for p in wanted(spec.model, on_path[tuple(skill.path(spec.preset).states)],
                                                       spec.seed)]
        for r in rows:
            done[(float(spec.model.scale), r.preset, r.seed)] = r
        if on_run is not None:
            on_run(rows)
        if progress is not None:
            progress(count, len(work), row)

    backend.run(work, finished)
    keys = [(float(m.scale), p, first_seed + k) for m in models for p in presets for k in range(trials)]
    return [done[key] for key in keys if key in done]


# ---------------------------------------------------------------------------------------
# Table 5.2
# ---------------------------------------------------------------------------------------

def wilson_interval(successes: int, trials: int) -> tuple[float, float]:
    """95 % Wilson score interval of a success rate (scipy)."""
    from scipy.stats import binomtest

    ci = binomtest(successes, trials).proportion_ci(confidence_level=0.95, method="wilson")
    return float(ci.low), float(ci.high)


def failure_cause(reason: str) -> str:
    """A stop reason with the run-specific numbers taken out (``"time-out: 15 s in state 5"`` stays)."""
    reason = re.sub(r"simulation failed at [0-9.]+ s: .*", "simulation failed (contact solver)", reason)
    return reason


@dataclass
class PresetSummary:
    """Table 5.2's row for one preset."""

    preset: str
    path: list
    weights: dict | None    # None for the avoided route (no weights selected it)
    trials: int
    successes: int
    success_ci95: tuple
    mean_task_time_s: float | None
    mean_computation_s: dict
    failures: dict = field(default_factory=dict)   # cause → count
    false_goals: int = 0    # the monitor reported the goal, the truth was elsewhere
    #: fraction of the trials' trace samples at which the monitor's state was the true one
    monitor_agreement: float | None = None

    def to_dict(self) -> dict:
        d = asdict(self)
        d["success_ci95"] = list(self.success_ci95)
        return d


def emphasis_of(weights: dict | None) -> str:
    """Table 5.2's "weight emphasised": the largest weight's area, ``even``, or ``n/a`` (the control)."""
    if weights is None:
        return "n/a (control)"
    if len(set(weights.values())) == 1:
        return "even"
    return max(weights, key=weights.get)


def _weights(skill, preset: str) -> dict | None:
    w = skill.weights_of(preset)
    return None if w is None else w.as_dict()


def summarise(rows: list[TrialRow], skill) -> list[PresetSummary]:
    """One :class:`PresetSummary` per preset in ``rows`` (in their order)."""
    out = []
    for preset in dict.fromkeys(r.preset for r in rows):
        mine = [r for r in rows if r.preset == preset]
        wins = [r for r in mine if r.success]
        names = sorted({k for r in mine for k in r.computation_s})
        fails = Counter(failure_cause(r.stop_reason) if r.stop_reason != "goal" else
                        f"false goal: truly in state {r.true_state}" for r in mine if not r.success)
        out.append(PresetSummary(
            preset=preset, path=list(skill.path(preset).states), weights=_weights(skill, preset),
            trials=len(mine), successes=len(wins), success_ci95=wilson_interval(len(wins), len(mine)),
            mean_task_time_s=float(np.mean([r.task_time_s for r in wins])) if wins else None,
            mean_computation_s={k: float(np.mean([r.computation_s.get(k, 0.0) for r in mine])) for k in names},
            failures=dict(fails.most_common()),
            false_goals=sum(1 for r in mine if r.stop_reason == "goal" and not r.success),
            monitor_agreement=overall_agreement(mine)))
    return out


def overall_agreement(rows: list[TrialRow]) -> float | None:
    """The monitor's agreement with the truth over all of ``rows``' trace samples (``None``: none)."""
    samples = sum(r.monitor_samples for r in rows)
    return sum(r.monitor_agreed for r in rows) / samples if samples else None
