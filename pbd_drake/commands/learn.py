"""``pbd-drake learn``: offline learning from the demonstrations (thesis Chapters 3–5)."""

from __future__ import annotations

import sys
from pathlib import Path

from ..errors import InputError
from . import add_demos_option, add_geometry_option, add_json_option, print_json, seed_type

STAGES = ("cspace", "commands", "skill")


def add_parser(sub) -> None:
    p = sub.add_parser(
        "learn", help="learn the skill from the demonstrations (Chapters 3-5) and write the skill file",
        description="Learn from recordings alone. Stage cspace: constraint identification (generation, "
                    "numbering, merging; thesis §3.4), settled further with pose data, and C-surface regression "
                    "by total least squares (§3.5); prints the analogs of Fig. 3.1 and Tables 3.2 and 3.3. "
                    "Stage commands adds the automaton A_D with the event costs of eqs. 5.1-5.4, the event path "
                    "of each preset (time, reliability, effort, demonstrations, even; Fig. 5.1) and a position "
                    "command P(t) on the learned C-surface with a force command F(t) along it for every state "
                    "on those paths (§4.3, §4.4; Table 4.1). Stage skill (the default) adds the process monitor "
                    "trained on the demonstrations (§5.4.2) with its leave-one-demonstration-out figures, and "
                    "writes everything to one skill file (--out) that `pbd-drake execute` loads. True values "
                    "(from the geometry file and the recordings' ground truth) appear only in the report.")
    add_geometry_option(p)
    add_demos_option(p)
    p.add_argument("--stage", choices=STAGES, default=STAGES[-1], help=f"how far to go (default: {STAGES[-1]})")
    p.add_argument("--out", metavar="FILE", type=Path, default=None,
                   help="stage skill: write the skill file (JSON); stages cspace and commands: the C-space model")
    p.add_argument("--weights", metavar="T,R,E,N", default=None,
                   help="also select the event path for these weights of time, reliability, effort and "
                        "number of demonstrations (eq. 5.5; each area's costs are divided by their mean), "
                        "kept as preset 'custom'")
    p.add_argument("--thesis-only", action="store_true", help="skip the pose-data refinement of the labels")
    p.add_argument("--commands", metavar="FILE", type=Path, default=None,
                   help="write the command set alone (JSON)")
    p.add_argument("--plots", metavar="DIR", type=Path, default=None,
                   help="write the Fig. 4.8, 4.9 and 4.11 analogs (PNG) to DIR")
    p.add_argument("--pairs", choices=("presets", "demonstrated", "all"), default="presets",
                   help="which commands to plan: those on the presets' paths (default), every way through a "
                        "state that was demonstrated, or every pairing of a state's demonstrated events")
    p.add_argument("--no-cross-validation", action="store_true",
                   help="skip the process monitor's leave-one-demonstration-out figures (faster)")
    p.add_argument("--seed", type=seed_type, default=0, help="seed of the roadmaps' sampling (default: 0)")
    p.add_argument("--least-length", action="store_true",
                   help="plan each position command by the thesis's least length alone (§4.3.6). By default "
                        "(beyond the thesis) the commands keep clear of the contacts other than their own two "
                        "states': 10x cost within 1 mm of where another contact was demonstrated or within eps "
                        "of another known boundary, and starts and ends chosen clear of other boundaries. On the "
                        "bundled set 13 of the 13 commands are then obstacle-free by ground truth, 8 with "
                        "--least-length (docs/chapter4-commands.md)")
    add_json_option(p, "the report")
    p.set_defaults(run=run)


def _progress(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def run(args) -> int:
    from ..demonstration.recording import load_recordings
    from ..inputs import check_output_dir, check_output_file
    from ..learning.strategy import Weights
    from ..task import load_task

    check_output_file(args.out, "--out")
    check_output_file(args.commands, "--commands")
    check_output_dir(args.plots, "--plots")
    weights = Weights.parse(args.weights) if args.weights is not None else None
    if args.stage == "cspace":
        for option, value in (("--commands", args.commands), ("--plots", args.plots), ("--weights", weights)):
            if value is not None:
                raise InputError("needs --stage commands or skill (Chapters 4-5)", source=option)
    recordings = load_recordings(args.demos)
    task = load_task(args.geometry)
    if args.least_length and args.stage == "cspace":
        raise InputError("needs --stage commands or skill (Chapters 4-5)", source="--least-length")
    doc, text, learning = learn_document(recordings, task, stage=args.stage, weights=weights, pairs=args.pairs,
                                         seed=args.seed, thesis_only=args.thesis_only,
                                         cross_validate=not args.no_cross_validation,
                                         least_length=args.least_length)
    if args.stage != "cspace":
        _write_command_outputs(learning, doc, args.commands, args.plots, task)
    if args.out is not None:
        doc["skill" if args.stage == "skill" else "model"] = str(
            learning.skill.save(args.out) if args.stage == "skill" else
            (learning if args.stage == "cspace" else learning.cspace).model.save(args.out))
    if args.json:
        print_json(doc)
    else:
        print("\n\n".join(text))
        for key in ("skill", "model", "commands_file"):
            if key in doc:
                print(f"\nwrote {doc[key]}")
        for path in doc.get("plots", []):
            print(f"wrote {path}")
    return 0


def check_recordings(recordings, task) -> None:
    """Refuse recordings made with another geometry file than ``task``'s."""
    for rec in recordings:
        sha = rec.metadata.geometry_sha256
        if sha is not None and sha != task.geometry.sha256:
            raise InputError(f"was recorded with another geometry file (sha256 {sha[:12]}…, not "
                             f"{task.geometry.sha256[:12]}…); pass that file with --geometry",
                             source=rec.path or rec.metadata.name, field="metadata.geometry_sha256")


def learn_document(recordings, task, *, stage: str = "skill", weights=None, pairs: str = "presets", seed: int = 0,
                   thesis_only: bool = False, cross_validate: bool = True, least_length: bool = False):
    """Learn from ``recordings`` and score the result against ``task``'s truth where the recordings
    carry it: ``(document, text blocks, learning)``. ``learning`` is a :class:`.pipeline.Learning`
    (a ``CSpaceLearning`` for stage ``cspace``). Progress goes to stderr."""
    from ..evaluation.cspace_tables import cspace_report, format_report

    check_recordings(recordings, task)
    has_truth = all(r.truth_contacts is not None for r in recordings)
    _progress(f"learning from {len(recordings)} recordings ...")
    doc: dict = {"demonstrations": [r.metadata.name for r in recordings],
                 "recordings": [recording_row(r) for r in recordings]}
    if stage == "cspace":
        from ..learning.partial_cspace import learn_cspace

        learning = learn_cspace(recordings, refine_with_poses=not thesis_only,
                                characteristic_length=task.geometry.characteristic_length)
        cspace = learning
    else:
        learning = _learn(recordings, task, weights, pairs=pairs, seed=seed, thesis_only=thesis_only,
                          cross_validate=stage == "skill" and cross_validate, least_length=least_length)
        cspace = learning.cspace
        doc["timings_s"] = learning.timings_s
    if cspace.force is not None:
        doc["force_regression"] = cspace.force.as_dict()
    scored = stage != "cspace" and learning.monitor_score is not None
    with _MonitorReferenceJob(learning, recordings, task, has_truth and scored) as reference:
        if has_truth:
            doc.update(cspace_report(cspace, recordings, task))
        text = [format_recordings(doc["recordings"]),
                format_report(doc) if "identification" in doc else "(no ground truth in these recordings)"]
        if stage != "cspace":
            text += _chapters_4_5(learning, recordings, task, doc, has_truth, reference)
    return doc, text, learning


class _MonitorReferenceJob:
    """The true-geometry oracle's accuracy on the averaged measured poses
    (:func:`.strategy_tables.monitor_reference`, a few seconds of per-sample Python) scored on a
    second core while this one writes the C-space and command reports (the same figure; serial on
    one core). A context manager; ``result()`` is the figure, ``None`` when not wanted or when the
    skill has no process monitor score."""

    def __init__(self, learning, recordings, task, wanted: bool):
        self._args = (recordings, task, learning.skill.process_monitor.window) if wanted else None
        self._pool = self._job = None

    def __enter__(self):
        import multiprocessing
        import os
        from concurrent.futures import ProcessPoolExecutor

        from ..evaluation.strategy_tables import monitor_reference

        if self._args is not None and (os.cpu_count() or 1) > 1:
            self._pool = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn"))
            self._job = self._pool.submit(monitor_reference, *self._args)
        return self

    def result(self) -> float | None:
        from ..evaluation.strategy_tables import monitor_reference

        if self._args is None:
            return None
        return self._job.result() if self._job is not None else monitor_reference(*self._args)

    def __exit__(self, *exc):
        if self._pool is not None:
            self._pool.shutdown(cancel_futures=True)
        return False


def recording_source(recording) -> str:
    """``live`` (a person in the browser), ``simulated`` (the rig's simulated person), or what
    the file says of itself (e.g. ``imported from FILE``)."""
    source = recording.metadata.source
    return "simulated" if source.endswith("(simulated)") else source or "unknown"


def recording_row(recording) -> dict:
    """The report's row for one recording: name, source, file and whether it reached the goal."""
    return {"name": recording.metadata.name, "source": recording_source(recording),
            "file": None if recording.path is None else str(recording.path),
            "incomplete": bool(recording.metadata.incomplete)}


def format_recordings(rows: list[dict]) -> str:
    """One line: each recording and its source."""
    return "recordings: " + ", ".join(f"{r['name']} ({r['source']}{', incomplete' if r['incomplete'] else ''})"
                                      for r in rows)


def _learn(recordings, task, weights, *, pairs, seed, thesis_only, cross_validate, least_length=False):
    from ..learning.pipeline import learn_skill
    from ..learning.position_commands import PositionParameters

    def command_progress(i, n, state, found, failed):
        _progress(f"  commands: state {state} ({i + 1}/{n}): {found} found" + (f", {failed} not" if failed else ""))

    return learn_skill(recordings, characteristic_length=task.geometry.characteristic_length, weights=weights,
                       geometry_sha256=task.geometry.sha256,
                       pairs=pairs, seed=seed, refine_with_poses=not thesis_only, cross_validate=cross_validate,
                       progress=lambda stage: _progress(f"stage {stage} ..."), command_progress=command_progress,
                       keep_roadmaps=True,  # the report measures smoothing on the roadmaps' segments
                       position=PositionParameters() if least_length else None)


def _chapters_4_5(learning, recordings, task, doc: dict, has_truth: bool, reference) -> list[str]:
    """Score and print the commands, the presets and the process monitor (``reference``: the
    :class:`_MonitorReferenceJob` whose figure the monitor's report sets beside its own)."""
    import numpy as np

    from ..evaluation.command_tables import commands_report, format_commands_report
    from ..evaluation.strategy_tables import format_strategy_report, strategy_report

    skill = learning.skill
    report = strategy_report(learning)
    text = []
    if has_truth:
        rate = float(recordings[0].metadata.sample_rate_hz or 1.0 / np.median(np.diff(recordings[0].t)))
        commands = commands_report(skill.commands, skill.cspace, task, rate_hz=rate)
        commands["commands_summary"]["wall_time_s"] = learning.timings_s["commands"]
        text.append(format_commands_report(commands))
    else:
        text.append(f"{len(skill.commands.commands)} commands, {len(skill.commands.failures)} pairs without one")
    if has_truth and "process_monitor" in report:
        report["process_monitor"]["oracle_reference_accuracy"] = reference.result()
    doc.update(report)
    if has_truth:
        doc.update(commands)
    text.append(format_strategy_report(report))
    text.append("time per stage: " + ", ".join(f"{k} {v:.1f} s" for k, v in learning.timings_s.items()))
    return text


def _write_command_outputs(learning, doc: dict, commands_file, plots_dir, task) -> None:
    """``--commands``: the command set alone; ``--plots``: the Fig. 4.8, 4.9 and 4.11 analogs."""
    skill = learning.skill
    if commands_file is not None:
        doc["commands_file"] = str(skill.commands.save(commands_file))
    if plots_dir is not None and "commands" in doc:
        from ..evaluation.command_plots import write_command_plots

        doc["plots"] = [str(p) for p in write_command_plots(task, skill.commands, doc, skill.cspace, plots_dir)]
