"""Monte Carlo executions of a skill under a physical perturbation model (thesis §5.4.2, Table 5.2).

The thesis ran each strategy ten times on the Scorbot and counted successes; its failures
came from the arm's flexibility and backlash. A trial here is one
:func:`..execution.run.simulate_execution` of one preset's event path with its own seed, in a
world that seed draws from the configuration's perturbation model
(:mod:`..execution.perturbation`: the supports moved, the grasp off its place and softer or
stiffer, the gear play larger or smaller) and with the sensors' noise that seed draws.

Trials run in parallel on a :class:`.backends.Backend` (local worker processes, each loading
the skill file itself, or a Ray cluster) and come back as plain rows (:class:`TrialRow`), one
per trial. :meth:`..execution.perturbation.PerturbationModel.times` multiplies the model for a
sweep of the world's uncertainty; a seed draws the same perturbation at every scale, scaled.
"""

from __future__ import annotations

import re
from collections import Counter
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from ..execution.perturbation import (  # noqa: F401 (the trial rows name them; importable from here)
    Perturbation,
    PerturbationModel,
    perturbed_config,
    perturbed_task,
)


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


#: The longest simulated trial [s] by default (shorter than one execution's: a run still going
#: then is far past every demonstrated path's time).
TRIAL_MAX_DURATION_S = 60.0


def trial_defaults():
    """The :class:`..execution.config.ExecutionConfig` trials start from: the execution's defaults,
    the default perturbation model, at most :data:`TRIAL_MAX_DURATION_S` per trial."""
    from ..execution.config import ExecutionConfig

    return replace(ExecutionConfig(), max_duration_s=TRIAL_MAX_DURATION_S, perturbation=PerturbationModel())


_WORKER: dict = {}


def _skill(path: str):
    from ..learning.skill import Skill

    if _WORKER.get("path") != path:
        _WORKER.update(path=path, skill=Skill.load(path))
    return _WORKER["skill"]


def run_trial(skill_path: str | Path, preset: str, seed: int, config, geometry: str | None = None) -> TrialRow:
    """One seeded trial of ``preset`` as ``config`` (an :class:`..execution.config.ExecutionConfig`)
    says, in a world its ``perturbation`` model draws with ``seed`` (a worker process loads the
    skill and the task once); ``geometry``: the task's geometry file (``None``: the bundled one)."""
    from ..execution.run import simulate_execution
    from ..task import load_task

    skill = _skill(str(skill_path))
    if _WORKER.get("geometry", "") != geometry:
        _WORKER.update(geometry=geometry, task=load_task(geometry))
    r = simulate_execution(skill, _WORKER["task"], config, preset=preset, seed=seed)
    world, p = r.world, r.perturbation
    agreed, samples = monitor_agreement(world, r.trace) if r.trace is not None else (0, 0)
    return TrialRow(preset, int(seed), config.monitor, p.to_dict(), r.success, r.task_time_s, r.state_sequence,
                    r.stop_reason, r.true_state, r.computation_s, r.wall_time_s, r.replanned_path, agreed, samples,
                    float(config.perturbation.scale), r.support_displacement, r.displacement_sigma,
                    registration_score(_WORKER["task"], world, skill, p, r.trace, r.support_displacement))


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
    from ..systems.support_contacts import SUPPORTS, rotation, support_centres

    if trace is None or estimate is None:
        return None
    centres, out = support_centres(skill.cspace), {}
    for k, (name, (dy, dz, dth)) in enumerate(zip(SUPPORTS, (p.left_support, p.right_support), strict=True)):
        points = _touched_points(world, trace, name)
        if not len(points):
            continue
        q, cp = points.mean(axis=0), nominal.geometry.polygons[name].vertices.mean(axis=0)
        truth = rotation(dth) @ (q - cp) + cp + np.array([dy, dz]) - q
        ey, ez, eth = estimate[3 * k:3 * k + 3]
        est = rotation(eth) @ (q - centres[name]) + centres[name] + np.array([ey, ez]) - q
        out[name] = {"at": [float(v) for v in q], "true_shift": float(np.linalg.norm(truth)),
                     "error": float(np.linalg.norm(est - truth))}
    return out or None


def run_trials(skill_path: str | Path, presets: list[str], trials: int, config, *, scales: list[float] | None = None,
               jobs: int | None = None, backend=None, first_seed: int = 0, progress=None,
               geometry: str | Path | None = None, skip: set | frozenset = frozenset(),
               on_run=None) -> list[TrialRow]:
    """``trials`` seeded trials of each preset as ``config`` (an
    :class:`..execution.config.ExecutionConfig`) says, under its perturbation model times each of
    ``scales`` (a sweep; ``None``: the model as it is), in the world of ``geometry`` (a geometry
    file; ``None``: the bundled task), on ``backend`` (a :class:`.backends.Backend`; ``None``:
    ``jobs`` local worker processes, one per core by default).

    Seeds are ``first_seed … first_seed + trials − 1`` for every preset and scale, so presets meet
    the same perturbations. Presets whose event paths are equal share their trials: the weights
    reach the execution only through the event path planner's output (the path), so one seeded
    run stands for all of them (each gets its own row, under its own name).

    ``skip``: ``(scale, preset, seed)`` keys (:func:`.rows_file.record_key`) already done; a run
    is made only if one of its presets' rows is missing, and only missing rows come back.
    ``progress(done, total, row)`` is called as each run ends, ``on_run(rows)`` with that run's
    new rows (e.g. to stream them to a file). Rows come back in (scale, preset, seed) order,
    whatever order they finished in.
    """
    from ..learning.skill import Skill
    from .backends import Backend, TrialSpec

    backend = backend or Backend("process", jobs=jobs)
    configs = [config] if scales is None else [replace(config, perturbation=config.perturbation.times(k))
                                               for k in scales]
    skill = Skill.load(skill_path)
    on_path: dict[tuple, list[str]] = {}          # event path -> its presets; the first runs it
    for preset in presets:
        on_path.setdefault(tuple(skill.path(preset).states), []).append(preset)
    geometry = None if geometry is None else str(geometry)

    def wanted(c, names, seed):
        return [p for p in names if (float(c.perturbation.scale), p, seed) not in skip]

    work = [TrialSpec(str(skill_path), names[0], first_seed + k, c, geometry)
            for c in configs for names in on_path.values() for k in range(trials)
            if wanted(c, names, first_seed + k)]
    done: dict[tuple, TrialRow] = {}
    count = 0

    def finished(spec, row):
        nonlocal count
        count += 1
        rows = [replace(row, preset=p) for p in wanted(spec.config, on_path[tuple(skill.path(spec.preset).states)],
                                                       spec.seed)]
        for r in rows:
            done[(float(spec.config.perturbation.scale), r.preset, r.seed)] = r
        if on_run is not None:
            on_run(rows)
        if progress is not None:
            progress(count, len(work), row)

    backend.run(work, finished)
    keys = [(float(c.perturbation.scale), p, first_seed + k) for c in configs for p in presets for k in range(trials)]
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
