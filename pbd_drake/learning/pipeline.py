"""Chapters 3–5 in one call: recordings → a :class:`.skill.Skill`, with every stage's results and time."""

from __future__ import annotations

import multiprocessing
import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import InputError
from ..task.metric import path_length
from . import mlp_monitor
from . import process_monitor as pm
from .command_set import CommandSet, supported_pairs, synthesise, wanted_pairs
from .partial_cspace import CSpaceLearning, learn_cspace
from .paths import demonstration_spans
from .position_commands import KEEP_CLEAR, PositionParameters
from .skill import Preset, Provenance, Skill, recording_digest
from .state_surface import StateSurface
from .strategy import (
    PRESETS,
    Automaton,
    StrategyError,
    Weights,
    avoided_route,
    build_automaton,
    path_commands,
    select_path,
)


@dataclass
class Learning:
    """What :func:`learn_skill` produced, kept for reports.

    Attributes
    ----------
    cspace : CSpaceLearning
    spans : list of list of Span
    skill : Skill
    monitor_score : MonitorScore or None
        Leave-one-demonstration-out figures (``None`` when skipped).
    baselines : dict of str → MonitorScore
        The same figures of other process monitors, not deployed: ``"mlp"``, the thesis's
        (:mod:`.mlp_monitor`); empty when the scoring is skipped.
    timings_s : dict of stage → float
        Wall time of each stage [s].
    """

    cspace: CSpaceLearning
    spans: list
    skill: Skill
    monitor_score: pm.MonitorScore | None
    timings_s: dict[str, float] = field(default_factory=dict)
    baselines: dict[str, pm.MonitorScore] = field(default_factory=dict)


def monitor_stage(model, recordings, data, seed: int, cross_validate: bool, threads: int | None = None,
                  baselines: bool = True):
    """The process monitor trained on ``recordings``, its leave-one-out score and its baselines'
    (``None`` and ``{}`` when not scored; the baselines ``{}`` too when ``baselines`` is false,
    for :func:`baseline_stage` to score them elsewhere), and the stage's wall time [s]. ``threads``: the
    most BLAS threads it may use (one, beside the command planning: two processes of two threads
    each on two cores only wait for each other)."""
    if threads is not None:
        from threadpoolctl import threadpool_limits

        with threadpool_limits(threads):
            return monitor_stage(model, recordings, data, seed, cross_validate, baselines=baselines)
    t0 = time.perf_counter()
    parts = pm.training_parts(model, recordings)          # the features all the fits share
    monitor = pm.train(model, recordings, support=pm.support_points(data), parts=parts)
    score = (pm.cross_validate(model, recordings, data=data, parts=parts)
             if cross_validate and len(recordings) > 1 else None)
    scored, _ = baseline_stage(model, recordings, seed, cross_validate) if baselines else ({}, 0.0)
    return monitor, score, scored, time.perf_counter() - t0


def baseline_stage(model, recordings, seed: int, cross_validate: bool, threads: int | None = None):
    """The baseline monitors' leave-one-out scores (``{}`` when not scored: no cross-validation or
    one recording) and their wall time [s]; ``threads`` as :func:`monitor_stage`'s."""
    if threads is not None:
        from threadpoolctl import threadpool_limits

        with threadpool_limits(threads):
            return baseline_stage(model, recordings, seed, cross_validate)
    t0 = time.perf_counter()
    if not cross_validate or len(recordings) <= 1:
        return {}, 0.0
    return {"mlp": mlp_monitor.cross_validate(recordings, model.characteristic_length, seed=seed)}, \
        time.perf_counter() - t0


def _monitor_results(monitor_job, cspace: CSpaceLearning, recordings, seed: int, cross_validate: bool):
    """:func:`monitor_stage`'s four results: from ``monitor_job`` (the worker, which leaves the
    baselines out) with the baselines scored here meanwhile, on this core, which the commands
    have finished with; or, without a worker, all here. The stage's time is the two jobs' sum."""
    if monitor_job is None:
        return monitor_stage(cspace.model, recordings, cspace.data, seed, cross_validate)
    baselines, baseline_s = baseline_stage(cspace.model, recordings, seed, cross_validate, 1)
    monitor, score, _, monitor_s = monitor_job.result()
    return monitor, score, baselines, monitor_s + baseline_s


#: Times the presets' paths are chosen again, each time with the passes that had no command blocked.
MAX_RESELECTIONS = 10


def automaton_from(cspace: CSpaceLearning, spans) -> Automaton:
    """``A_D`` of the demonstrations, with C-space path lengths and the learned DOFs."""
    sequences = [[sp.state for sp in demo] for demo in spans]
    rho = cspace.model.characteristic_length
    lengths = [[path_length(sp.X, rho) for sp in demo] for demo in spans]
    samples: dict[int, list] = {}
    lasting = {sp.state for demo in spans for sp in demo if not sp.instant}
    for demo in spans:
        for sp in demo:  # a visit of no duration counts only where the state has no other
            if not sp.instant or sp.state not in lasting:
                samples.setdefault(sp.state, []).append(sp.X)
    model = cspace.model
    dofs = {s: model.dof(s, np.vstack(samples[s]) if s in samples else None) if s in model.states
            else max(0, 4 - len(labels)) for s, labels in cspace.state_labels.items()}
    return build_automaton(sequences, lengths=lengths, dofs=dofs, task_dof=4,
                           start=cspace.model.free_state, goal=cspace.model.goal_state)


def learn_skill(recordings, *, characteristic_length: float, weights: Weights | None = None,
                pairs: str = "presets", seed: int = 0, refine_with_poses: bool = True,
                cross_validate: bool = True, progress=None, command_progress=None,
                keep_roadmaps: bool = False, position: PositionParameters | None = None,
                geometry_sha256: str | None = None, parallel: bool = True) -> Learning:
    """Learn the whole skill from ``recordings``.

    ``pairs``: ``"presets"`` plans the commands of the presets' paths (and of ``weights``'
    path, and of the avoided route run as a control, :func:`.strategy.avoided_route`); ``"demonstrated"`` or
    ``"all"`` as :func:`.command_set.synthesise`.
    ``progress(stage)`` is called as each stage starts. ``position``: the position commands'
    parameters (default: §4.3.7's rules with :data:`.position_commands.KEEP_CLEAR`, the commands
    kept clear of the contacts other than their own two states'; ``PositionParameters()`` is the
    thesis's plain least length). ``geometry_sha256``: the task the skill is for (its geometry
    file's hash, which ``execute`` checks); default: the one the recordings name, which they
    must all agree on (imported recordings name none). ``parallel``: train and score the process
    monitor in a second process while the commands are planned (when the machine has two cores).
    """
    recordings = list(recordings)
    if geometry_sha256 is None:
        shas = {r.metadata.geometry_sha256 for r in recordings} - {None}
        if len(shas) != 1:
            raise InputError(f"the recordings name {len(shas)} geometry files, not one; say which task the skill "
                             "is for (learn_skill(geometry_sha256=...), pbd-drake learn --geometry FILE)",
                             field="metadata.geometry_sha256")
        geometry_sha256 = shas.pop()
    timings: dict[str, float] = {}

    def stage(name):
        if progress is not None:
            progress(name)
        return time.perf_counter()

    t0 = stage("cspace")
    cspace = learn_cspace(recordings, refine_with_poses=refine_with_poses,
                          characteristic_length=characteristic_length)
    spans = demonstration_spans(recordings, cspace.thesis.numbered.states)
    timings["cspace"] = time.perf_counter() - t0

    # the process monitor needs only the C-space model: on a second core it is trained and scored
    # while the commands are planned, and then its baselines on this one (identical results; its
    # time is its own stage's)
    pool = monitor_job = None
    if parallel and (os.cpu_count() or 1) > 1:
        pool = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn"))
        monitor_job = pool.submit(monitor_stage, cspace.model, recordings, cspace.data, seed, cross_validate, 1,
                                  baselines=False)
    try:
        t0 = stage("strategy")
        automaton = automaton_from(cspace, spans)
        routes = {demo[0].demo: [sp.state for sp in demo] for demo in spans if demo}
        # the control route's passes: each demonstrated over at least one sample (a one-point pass through
        # a visit of no sample is the least sure of commands: docs/chapter5-strategy.md)
        supported = supported_pairs(cspace.model, [[sp for sp in demo if not sp.instant] for demo in spans])
        chosen = {**PRESETS, **({"custom": weights} if weights is not None else {})}

        def plannable(route):  # every pass lasting, not blocked, on a surface (not a point state's one-point command)
            return all(k in supported and k not in automaton.blocked and StateSurface(cspace.model, k[0]).dimension > 0
                       for k in path_commands(route))

        def select():
            presets = {name: Preset(w, select_path(automaton, w)) for name, w in chosen.items()}
            return presets, avoided_route(automaton, routes, [p.path.states for p in presets.values()],
                                          feasible=plannable)

        presets, avoided = select()
        timings["strategy"] = time.perf_counter() - t0

        t0 = stage("commands")
        # the presets' and the control's commands always; with "demonstrated" or "all", those pairs too
        position = PositionParameters(**KEEP_CLEAR) if position is None else position
        only: set = set()
        if pairs != "presets":
            only |= {(s, a, b) for s, ways in wanted_pairs(spans, cspace.model, pairs).items() for a, b, _ in ways}
        def needed():  # the passes of the chosen paths
            paths = [p.path.states for p in presets.values()] + ([avoided.path.states] if avoided else [])
            return {key for path in paths for key in path_commands(path)}

        commands: CommandSet | None = None
        for _ in range(MAX_RESELECTIONS):
            on_paths = needed()
            new = (only | on_paths) - (set(commands.commands) | set(commands.failures) if commands else set())
            if new:
                more = synthesise(cspace.model, spans, pairs="all", seed=seed, only=new, position=position,
                                  progress=command_progress, keep_roadmaps=keep_roadmaps)
                commands = more if commands is None else commands.merged(more)
            failed = on_paths & set(commands.failures)
            if not failed:
                break
            # beyond the thesis: a pass no command could be planned for is blocked, and the paths chosen again
            before = automaton, presets, avoided
            automaton = replace(automaton, blocked=automaton.blocked | failed)
            try:
                presets, avoided = select()
            except StrategyError:  # some weights have no path left: keep the paths, and their missing commands
                automaton, presets, avoided = before
                break
        # the commands of the paths finally chosen (and the pairs asked for); what an earlier choice
        # needed and the final paths do not is dropped (a blocked pass stays in automaton.blocked)
        wanted = only | needed()
        commands = replace(commands, commands={k: c for k, c in commands.commands.items() if k in wanted},
                           failures={k: f for k, f in commands.failures.items() if k in wanted},
                           roadmaps={s: r for s, r in commands.roadmaps.items() if any(k[0] == s for k in wanted)},
                           point_states=[s for s in commands.point_states if any(k[0] == s for k in wanted)])
        timings["commands"] = time.perf_counter() - t0

        stage("process monitor")
        monitor, score, baselines, timings["process_monitor"] = _monitor_results(monitor_job, cspace, recordings,
                                                                                 seed, cross_validate)
    finally:  # a failure in the commands leaves no worker behind
        if pool is not None:
            pool.shutdown(cancel_futures=True)

    provenance = Provenance(
        recordings=[{"name": r.metadata.name, "sha256": recording_digest(r)} for r in recordings],
        geometry_sha256=geometry_sha256,
        parameters={"seed": seed, "pairs": pairs, "refine_with_poses": refine_with_poses,
                    "characteristic_length": characteristic_length, "monitor_window": monitor.window,
                    "force_aided_regression": cspace.force is not None,
                    "friction_estimate": cspace.force.friction if cspace.force is not None else None,
                    "position_parameters": commands.position_parameters.__dict__,
                    "force_parameters": commands.force_parameters.__dict__})
    skill = Skill(cspace.model, commands, automaton, presets, monitor, provenance, weights, avoided)
    return Learning(cspace, spans, skill, score, timings, baselines)
