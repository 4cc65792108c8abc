"""``pbd-drake evaluate``: Monte Carlo executions of every preset, the analog of thesis Table 5.2."""

from __future__ import annotations

import sys
from pathlib import Path

from ..errors import InputError
from . import JSON_SCHEMA_VERSION, add_geometry_option, add_json_option, add_skill_options, load_skill, print_json

#: ``format`` of the trial-rows file ``--out`` writes.
TRIALS_FORMAT = "pbd_drake.trials"


def add_parser(sub) -> None:
    p = sub.add_parser(
        "evaluate", help="Monte Carlo executions of the skill's presets: successes, times, failure causes "
                         "[Table 5.2, §5.4.2]",
        description="Run N seeded executions of each preset's event path on the simulated arm, each under its "
                    "own draw of the perturbation model (supports moved by about a millimetre and half a degree, "
                    "the grasp off its place by half a millimetre and 20 %% softer or stiffer, the gear play "
                    "halved or half as large again, the sensors' noise), over worker processes, and print the "
                    "analog of thesis Table 5.2: per preset the weights, the event path, successes/N with a 95 %% "
                    "Wilson interval, the mean execution time of the successes, the computation time per HDS "
                    "system, and what stopped the failures. A trial succeeds when the monitor reports the goal "
                    "and the spindle is truly there.")
    add_geometry_option(p)
    add_skill_options(p, "process monitor of every trial (default: learned)")
    p.add_argument("--trials", type=int, default=10, metavar="N",
                   help="trials per preset (default: 10, as the thesis ran on the robot)")
    p.add_argument("--presets", default=None, metavar="A,B",
                   help="comma-separated presets (default: every preset in the skill)")
    p.add_argument("--perturbation", choices=("default", "none"), default="default",
                   help="'none' keeps the nominal world and arm (only the sensor noise differs by seed)")
    p.add_argument("--first-seed", type=int, default=0, metavar="S", help="seed of the first trial (default: 0)")
    p.add_argument("--jobs", type=int, default=None, metavar="J",
                   help="worker processes (default: one per core)")
    p.add_argument("--max-duration", type=float, default=60.0, metavar="S",
                   help="longest simulated trial [s] (default: 60)")
    p.add_argument("--out", metavar="FILE", type=Path, default=None,
                   help="also write every trial's row (JSON, format pbd_drake.trials)")
    add_json_option(p, "the summary (and the rows)")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..evaluation.monte_carlo import PerturbationModel, run_trials, summarise
    from ..jsonfile import write_json
    if args.trials < 1:
        raise InputError("must be at least 1", source="--trials")
    if args.jobs is not None and args.jobs < 1:
        raise InputError("must be at least 1", source="--jobs")
    if args.max_duration <= 0:
        raise InputError("must be positive", source="--max-duration")
    _, skill = load_skill(args)
    presets = list(skill.presets) if args.presets is None else [s.strip() for s in args.presets.split(",") if s.strip()]
    unknown = [s for s in presets if s not in skill.presets]
    if unknown or not presets:
        raise InputError(f"no preset {', '.join(map(repr, unknown)) or '(none given)'} in this skill "
                         f"(it has {', '.join(skill.presets)})", source="--presets")
    model = PerturbationModel() if args.perturbation == "default" else PerturbationModel.none()

    def progress(done, total, row):
        print(f"\rtrial {done}/{total}: {row.preset} seed {row.seed} "
              f"{'goal' if row.success else 'failed'}{' ' * 20}", end="" if done < total else "\n",
              file=sys.stderr, flush=True)

    print(f"evaluating {len(presets)} preset(s) x {args.trials} trial(s), {args.monitor} process monitor, "
          f"{args.perturbation} perturbation ...", file=sys.stderr, flush=True)
    import time

    start = time.perf_counter()
    rows = run_trials(args.skill, presets, args.trials, monitor=args.monitor, model=model, jobs=args.jobs,
                      first_seed=args.first_seed, max_duration_s=args.max_duration, progress=progress)
    wall = time.perf_counter() - start
    summary = summarise(rows, skill)
    doc = {"skill": str(args.skill), "monitor": args.monitor, "perturbation": args.perturbation,
           "perturbation_model": model.__dict__ | {"grasp_stiffness": list(model.grasp_stiffness),
                                                   "backlash": list(model.backlash)},
           "trials_per_preset": args.trials, "wall_time_s": wall, "trials_per_minute": 60.0 * len(rows) / wall,
           "presets": {s.preset: s.to_dict() for s in summary}}
    if args.out is not None:
        write_json(args.out, {"format": TRIALS_FORMAT, "schema_version": JSON_SCHEMA_VERSION, **doc,
                              "rows": [r.to_dict() for r in rows]}, indent=1)
        doc["rows_file"] = str(args.out)
    if args.json:
        print_json(doc | {"rows": [r.to_dict() for r in rows]})
        return 0
    print(f"Table 5.2 analog: {args.trials} trial(s) per preset, {args.monitor} process monitor, "
          f"{args.perturbation} perturbation")
    print(f"{'preset':16s} {'emphasis':>14s} {'successes':>10s} {'95 % interval':>15s} {'time [s]':>9s} "
          f"{'compute [s]':>11s}  path")
    for s in summary:
        top = max(s.weights, key=s.weights.get)
        emphasis = "even" if len(set(s.weights.values())) == 1 else top
        time_s = f"{s.mean_task_time_s:9.1f}" if s.mean_task_time_s is not None else f"{'-':>9s}"
        print(f"{s.preset:16s} {emphasis:>14s} {f'{s.successes}/{s.trials}':>10s} "
              f"{f'[{s.success_ci95[0]:.2f}, {s.success_ci95[1]:.2f}]':>15s} {time_s} "
              f"{sum(s.mean_computation_s.values()):11.2f}  {'-'.join(map(str, s.path))}")
    for s in summary:
        if s.failures:
            print(f"{s.preset} failures: " + "; ".join(f"{n}x {cause}" for cause, n in s.failures.items()))
    print(f"{len(rows)} trials in {wall:.0f} s ({doc['trials_per_minute']:.1f} per minute)")
    if args.out is not None:
        print(f"wrote {args.out}")
    return 0
