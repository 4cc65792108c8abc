"""``pbd-drake evaluate``: Monte Carlo executions of every preset, the analog of thesis Table 5.2."""

from __future__ import annotations

import sys
from pathlib import Path

from ..errors import InputError
from . import (JSON_SCHEMA_VERSION, MAX_SEED, add_config_options, add_geometry_option, add_jobs_option,
               add_json_option, add_lift_off_option, add_skill_options, backend_of, count_type, load_skill,
               positive_type, print_json, resolve_config, seed_type)

#: ``format`` of the trial-rows file ``--out`` writes.
TRIALS_FORMAT = "pbd_drake.trials"


def add_parser(sub) -> None:
    p = sub.add_parser(
        "evaluate", help="Monte Carlo executions of the skill's presets: successes, times, failure causes "
                         "[Table 5.2, §5.4.2]",
        description="Run N seeded executions of each preset's event path on the simulated arm, each under its "
                    "own draw of the perturbation model (supports moved by about a millimetre and half a degree, "
                    "the grasp off its place by half a millimetre and 20 % softer or stiffer, the gear play "
                    "halved or half as large again, the sensors' noise), over worker processes, and print the "
                    "analog of thesis Table 5.2: per preset the weights, the event path, successes/N with a 95 % "
                    "Wilson interval, the mean execution time of the successes, the computation time per HDS "
                    "system, and what stopped the failures. A trial succeeds when the monitor reports the goal "
                    "and the spindle is truly there. Besides the presets it runs, as a control, the demonstrated "
                    "route that no preset selected (preset name 'avoided'; the thesis ran its 'delayed' path). "
                    "Presets with the same event path share its runs: the weights reach the execution only "
                    "through the path.")
    add_geometry_option(p)
    add_skill_options(p, "process monitor of every trial (default: learned)")
    p.add_argument("--trials", type=count_type, default=10, metavar="N",
                   help="trials per preset (default: 10, as the thesis ran on the robot)")
    p.add_argument("--presets", default=None, metavar="A,B",
                   help="comma-separated presets (default: every preset in the skill, and 'avoided')")
    p.add_argument("--perturbation", choices=("default", "none"), default=None,
                   help="'none' keeps the nominal world and arm (only the sensor noise differs by seed) "
                        "(default: default, the configuration's perturbation model)")
    p.add_argument("--perturbation-scale", type=scales_type, default=None, metavar="K[,K...]",
                   help="a sweep of the world's uncertainty: run every preset under the perturbation model "
                        "with each spread times K (0: none, 1: the default; e.g. 0,0.5,1,2); a seed draws the same "
                        "perturbation at every scale, scaled. Several scales need --out FILE.jsonl or .parquet")
    p.add_argument("--replan", action="store_true",
                   help="on an unexpected state, go on along the event path planner's least-cost path from it "
                        "when A_D has one and the skill holds its commands (the thesis's robot stopped there)")
    add_lift_off_option(p)
    add_config_options(p)
    p.add_argument("--first-seed", type=seed_type, default=0, metavar="S", help="seed of the first trial (default: 0)")
    add_jobs_option(p)
    p.add_argument("--max-duration", type=positive_type, default=None, metavar="S",
                   help="longest simulated trial [s] (default: 60)")
    p.add_argument("--out", metavar="FILE", type=Path, default=None,
                   help="also write every trial's row: FILE.json, the summary and its rows when the run ends "
                        "(format pbd_drake.trials, what `report --trials` reads); FILE.jsonl (JSON Lines) or "
                        "FILE.parquet (the parquet extra), one record per trial written as it finishes, a table a "
                        "dataframe reads directly, that --resume finishes")
    p.add_argument("--resume", action="store_true",
                   help="with --out FILE.jsonl or .parquet from an interrupted run: run only the trials it lacks "
                        "(same skill, geometry and settings; refused otherwise) and summarise them all")
    add_json_option(p, "the summary (one row per trial goes to --out)")
    p.set_defaults(run=run)


def scales_type(text: str) -> list[float]:
    """An argparse type: comma-separated perturbation scales, each finite and at least 0, none twice."""
    import argparse
    import math

    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected numbers separated by commas, got {text!r}") from None
    if not values or any(not math.isfinite(v) or v < 0 for v in values):
        raise argparse.ArgumentTypeError(f"expected scales of at least 0, got {text!r}")
    if len(set(values)) < len(values):
        raise argparse.ArgumentTypeError(f"a scale is given twice in {text!r}")
    return values


def scale_name(k: float) -> str:
    """How a scale is named: ``none`` (0), ``default`` (1), else ``x0.5``."""
    return {0.0: "none", 1.0: "default"}.get(float(k), f"x{k:g}")


def run(args) -> int:
    from ..evaluation.rows_file import is_rows_file
    from ..inputs import check_output_file
    from ..jsonfile import write_json

    check_output_file(args.out, "--out")
    if args.first_seed + args.trials - 1 > MAX_SEED:
        raise InputError(f"the last trial's seed would pass {MAX_SEED}", source="--first-seed")
    if args.perturbation is not None and args.perturbation_scale is not None:
        raise InputError("give --perturbation or --perturbation-scale, not both", source="--perturbation-scale")
    scales = args.perturbation_scale or [0.0 if args.perturbation == "none" else 1.0]
    streamed = is_rows_file(args.out)
    if args.resume and not streamed:
        raise InputError("--resume finishes a rows file: give --out FILE.jsonl or FILE.parquet", source="--resume")
    if len(scales) > 1 and args.out is not None and not streamed:
        raise InputError("a sweep writes one record per trial: give --out FILE.jsonl or FILE.parquet",
                         source="--out")
    from ..evaluation.monte_carlo import trial_defaults

    config = resolve_config(args, trial_defaults())
    backend = backend_of(args)
    task, skill = load_skill(args)
    presets = skill.routes if args.presets is None else [s.strip() for s in args.presets.split(",") if s.strip()]
    unknown = [s for s in presets if s not in skill.routes]
    if unknown or not presets:
        raise InputError(f"no preset {', '.join(map(repr, unknown)) or '(none given)'} in this skill "
                         f"(it has {', '.join(skill.routes)})", source="--presets")
    sink = None
    if streamed:
        sink = rows_sink(args.out, args.skill, task, config, resume=args.resume)
    doc, rows = evaluate(args.skill, skill, presets, trials=args.trials, config=config, scales=scales,
                         backend=backend, first_seed=args.first_seed, geometry=args.geometry, sink=sink)
    if args.out is not None and not streamed:
        write_json(args.out, trials_document(doc, rows), indent=1)
    if args.out is not None:
        doc["rows_file"] = str(args.out)
    if args.json:
        print_json(doc)
        return 0
    print(format_sweep(doc) if "sweep" in doc else format_table(doc))
    if args.out is not None:
        print(f"wrote {args.out}")
    return 0


def rows_sink(path: Path, skill_path: Path, task, config, *, resume: bool):
    """The :class:`..evaluation.rows_file.RowsFile` an evaluation streams its rows to; its settings
    (what a resumed run must share) are the skill's and the geometry's hashes and the resolved
    configuration ``config``."""
    import hashlib

    from ..configuration import config_dict
    from ..evaluation.rows_file import RowsFile, config_text

    settings = {"skill_sha256": hashlib.sha256(Path(skill_path).read_bytes()).hexdigest(),
                "geometry_sha256": task.geometry.sha256, "config": config_text(config_dict(config))}
    return RowsFile(path, settings, resume=resume)


def evaluate(skill_path, skill, presets: list[str], *, trials: int, config=None, scales: list[float] | None = None,
             jobs: int | None = None, backend=None, first_seed: int = 0, geometry=None,
             sink=None) -> tuple[dict, list]:
    """Run the trials with a progress line on stderr; ``(summary document, rows)``.

    ``config``: the trials' :class:`..execution.config.ExecutionConfig` (``None``:
    :func:`..evaluation.monte_carlo.trial_defaults`). ``scales``: factors on its perturbation model
    (:meth:`..execution.perturbation.PerturbationModel.times`; ``None``: ``[1]``, the model as it
    is); with several, the document holds a ``sweep``, one summary per scale. ``backend``: a
    :class:`..evaluation.backends.Backend` (``None``: ``jobs`` local processes). ``sink``: a
    :class:`..evaluation.rows_file.RowsFile` the rows stream to as runs finish; its records
    already there are not run again and are summarised with the new ones. ``geometry``: the
    task's geometry file (``None``: the bundled one)."""
    import time

    from ..configuration import config_dict
    from ..evaluation.backends import Backend
    from ..evaluation.monte_carlo import run_trials, trial_defaults

    config = config or trial_defaults()
    monitor, replan, lift_off_m = config.monitor, config.controller.replan, config.controller.overrun
    scales = [1.0] if scales is None else [float(k) for k in scales]
    models = [config.perturbation.times(k) for k in scales]
    backend = backend or Backend("process", jobs=jobs)
    wanted = {(k, p, first_seed + i) for k in scales for p in presets for i in range(trials)}
    stored = [] if sink is None else [row_of(r) for r in sink.records]
    stored = [r for r in stored if (r.perturbation_scale, r.preset, r.seed) in wanted]
    skip = {(r.perturbation_scale, r.preset, r.seed) for r in stored}

    def progress(done, total, row):
        print(f"\rrun {done}/{total}: {row.preset} seed {row.seed}"
              + (f" scale {row.perturbation_scale:g}" if len(scales) > 1 else "")
              + f" {'goal' if row.success else 'failed'}{' ' * 20}", end="" if done < total else "\n",
              file=sys.stderr, flush=True)

    distinct = len({tuple(skill.path(p).states) for p in presets})
    setting = (f"{scale_name(scales[0])} perturbation" if len(scales) == 1 else
               "perturbation scales " + ", ".join(f"{k:g}" for k in scales))
    print(f"evaluating {len(presets)} preset(s) ({distinct} distinct event path(s), presets on one path share "
          f"its runs) x {trials} trial(s), {monitor} process monitor, {setting}"
          + (", replanning" if replan else "") + (f", lift-off {lift_off_m * 1e3:g} mm" if lift_off_m else "")
          + f", on {backend.describe()}"
          + (f"; {len(stored)} row(s) already in {sink.path}" if stored else "") + " ...",
          file=sys.stderr, flush=True)
    start = time.perf_counter()
    new = run_trials(skill_path, presets, trials, config, scales=scales, backend=backend, first_seed=first_seed,
                     progress=progress, geometry=geometry, skip=skip, on_run=None if sink is None else sink.append)
    wall = time.perf_counter() - start
    runs_made = len({(r.perturbation_scale, tuple(skill.path(r.preset).states), r.seed) for r in new})
    order = {key: i for i, key in enumerate((k, p, first_seed + i) for k in scales for p in presets
                                            for i in range(trials))}
    rows = sorted(stored + new, key=lambda r: order[(r.perturbation_scale, r.preset, r.seed)])
    doc = {"skill": str(skill_path), "monitor": monitor, "replan": replan, "lift_off_m": lift_off_m,
           "trials_per_preset": trials, "first_seed": first_seed, "distinct_paths": distinct,
           "runs": distinct * trials * len(scales), "runs_made": runs_made, "backend": backend.kind,
           "wall_time_s": wall, "trials_per_minute": 60.0 * runs_made / wall if runs_made else None,
           "skill_provenance": {"recordings": skill.provenance.recordings,
                                "parameters": skill.provenance.parameters},
           "config": config_dict(config)}
    summaries = [{"perturbation_scale": k, **summary(skill, [r for r in rows if r.perturbation_scale == k], m)}
                 for k, m in zip(scales, models, strict=True)]
    if len(scales) == 1:
        doc.update(summaries[0])
    else:
        doc["perturbation"] = "sweep"
        doc["sweep"] = summaries
    return doc, rows


def summary(skill, rows: list, model) -> dict:
    """Table 5.2 for one perturbation model's rows: ``perturbation``, its model, the presets, agreement."""
    from ..evaluation.monte_carlo import overall_agreement, summarise

    runs = {(tuple(skill.path(r.preset).states), r.seed): r for r in rows}   # presets on one path share its runs
    return {"perturbation": scale_name(model.scale), "perturbation_model": model.to_dict(),
            "presets": {s.preset: s.to_dict() for s in summarise(rows, skill)},
            "monitor_agreement": overall_agreement(list(runs.values()))}


def row_of(record: dict):
    """The :class:`..evaluation.monte_carlo.TrialRow` of a rows-file record."""
    from dataclasses import fields

    from ..evaluation.monte_carlo import TrialRow

    return TrialRow(**{f.name: record[f.name] for f in fields(TrialRow) if f.name in record})


def trials_document(doc: dict, rows: list) -> dict:
    """The rows file (``format`` pbd_drake.trials) of an :func:`evaluate` result."""
    return {"format": TRIALS_FORMAT, "schema_version": JSON_SCHEMA_VERSION, **doc, "rows": [r.to_dict() for r in rows]}


def format_table(doc: dict) -> str:
    """The Table 5.2 analog of an :func:`evaluate` document, as text."""
    from ..evaluation.monte_carlo import emphasis_of

    scale = doc.get("perturbation_model", {}).get("scale", 1.0)
    setting = doc["perturbation"] if scale in (0.0, 1.0) else f"default x{scale:g}"
    out = [f"Table 5.2 analog: {doc['trials_per_preset']} trial(s) per preset, {doc['monitor']} process monitor, "
           f"{setting} perturbation" + (", replanning" if doc.get("replan") else "")
           + (f", lift-off {doc['lift_off_m'] * 1e3:g} mm" if doc.get("lift_off_m") else ""),
           f"{'preset':16s} {'emphasis':>14s} {'successes':>10s} {'95 % interval':>15s} {'time [s]':>9s} "
           f"{'compute [s]':>11s}  path"]
    for name, s in doc["presets"].items():
        t = s["mean_task_time_s"]
        time_s = f"{t:9.1f}" if t is not None else f"{'-':>9s}"
        lo, hi = s["success_ci95"]
        wins = f"{s['successes']}/{s['trials']}"
        out.append(f"{name:16s} {emphasis_of(s['weights']):>14s} {wins:>10s} {f'[{lo:.2f}, {hi:.2f}]':>15s} {time_s} "
                   f"{sum(s['mean_computation_s'].values()):11.2f}  {'-'.join(map(str, s['path']))}")
    for name, s in doc["presets"].items():
        if s["failures"]:
            out.append(f"{name} failures: " + "; ".join(f"{n}x {cause}" for cause, n in s["failures"].items()))
    agreement = doc.get("monitor_agreement")
    if agreement is not None:
        out.append(f"process monitor: the true contact state at {agreement:.1%} of the runs' samples ("
                   + ", ".join(f"{name} {s['monitor_agreement']:.1%}" for name, s in doc["presets"].items()
                               if s.get("monitor_agreement") is not None) + ")")
    out.append(runs_line(doc))
    return "\n".join(out)


def runs_line(doc: dict) -> str:
    """How many runs were made, in what time."""
    made, rate = doc.get("runs_made", doc["runs"]), doc.get("trials_per_minute")
    line = f"{made} runs in {doc['wall_time_s']:.0f} s" + (f" ({rate:.1f} runs per minute)" if rate else "")
    if made < doc["runs"]:
        line += f"; {doc['runs'] - made} more came from the rows file"
    return line


def format_sweep(doc: dict) -> str:
    """A sweep's table: successes of each preset at each perturbation scale, then each scale's Table 5.2."""
    sweep = doc["sweep"]
    names = list(sweep[0]["presets"])
    out = [(f"success against perturbation scale: {doc['trials_per_preset']} trial(s) per preset and scale, "
            f"{doc['monitor']} process monitor"),
           f"{'preset':16s} " + " ".join(f"{'x' + format(s['perturbation_scale'], 'g'):>9s}" for s in sweep)]
    for name in names:
        out.append(f"{name:16s} " + " ".join(
            f"{str(s['presets'][name]['successes']) + '/' + str(s['presets'][name]['trials']):>9s}" for s in sweep))
    for s in sweep:
        out += ["", format_table({**doc, **s, "runs": 0, "runs_made": 0}).rsplit("\n", 1)[0]]
    out += ["", runs_line(doc)]
    return "\n".join(out)
