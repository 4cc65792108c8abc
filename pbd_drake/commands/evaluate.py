"""``pbd-drake evaluate``: Monte Carlo executions of every preset, the analog of thesis Table 5.2."""

from __future__ import annotations

import sys
from pathlib import Path

from ..errors import InputError
from . import (JSON_SCHEMA_VERSION, add_geometry_option, add_jobs_option, add_json_option, add_lift_off_option,
               MAX_SEED, add_skill_options, count_type, lift_off_m, load_skill, positive_type, print_json, seed_type)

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
    p.add_argument("--perturbation", choices=("default", "none"), default="default",
                   help="'none' keeps the nominal world and arm (only the sensor noise differs by seed)")
    p.add_argument("--replan", action="store_true",
                   help="on an unexpected state, go on along the event path planner's least-cost path from it "
                        "when A_D has one and the skill holds its commands (the thesis's robot stopped there)")
    add_lift_off_option(p)
    p.add_argument("--first-seed", type=seed_type, default=0, metavar="S", help="seed of the first trial (default: 0)")
    add_jobs_option(p)
    p.add_argument("--max-duration", type=positive_type, default=60.0, metavar="S",
                   help="longest simulated trial [s] (default: 60)")
    p.add_argument("--out", metavar="FILE", type=Path, default=None,
                   help="also write every trial's row (JSON, format pbd_drake.trials)")
    add_json_option(p, "the summary (one row per trial goes to --out)")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..inputs import check_output_file
    from ..jsonfile import write_json

    check_output_file(args.out, "--out")
    if args.first_seed + args.trials - 1 > MAX_SEED:
        raise InputError(f"the last trial's seed would pass {MAX_SEED}", source="--first-seed")
    lift_off = lift_off_m(args)
    _, skill = load_skill(args)
    presets = skill.routes if args.presets is None else [s.strip() for s in args.presets.split(",") if s.strip()]
    unknown = [s for s in presets if s not in skill.routes]
    if unknown or not presets:
        raise InputError(f"no preset {', '.join(map(repr, unknown)) or '(none given)'} in this skill "
                         f"(it has {', '.join(skill.routes)})", source="--presets")
    doc, rows = evaluate(args.skill, skill, presets, trials=args.trials, monitor=args.monitor,
                         perturbation=args.perturbation, jobs=args.jobs, first_seed=args.first_seed,
                         max_duration_s=args.max_duration, replan=args.replan, lift_off_m=lift_off,
                         geometry=args.geometry)
    if args.out is not None:
        write_json(args.out, trials_document(doc, rows), indent=1)
        doc["rows_file"] = str(args.out)
    if args.json:
        print_json(doc)
        return 0
    print(format_table(doc))
    if args.out is not None:
        print(f"wrote {args.out}")
    return 0


def evaluate(skill_path, skill, presets: list[str], *, trials: int, monitor: str = "learned",
             perturbation: str = "default", jobs: int | None = None, first_seed: int = 0,
             max_duration_s: float = 60.0, replan: bool = False, lift_off_m: float | None = None,
             geometry=None) -> tuple[dict, list]:
    """Run the trials with a progress line on stderr; ``(summary document, rows)``. ``lift_off_m``
    ``None``: the execution's default (``ExecutionConfig.overrun``); ``geometry``: the task's
    geometry file (``None``: the bundled one)."""
    import time

    from ..evaluation.monte_carlo import PerturbationModel, overall_agreement, run_trials, summarise
    from ..execution.diagram import ExecutionConfig

    lift_off_m = ExecutionConfig().with_overrun(lift_off_m).overrun

    model = PerturbationModel() if perturbation == "default" else PerturbationModel.none()

    def progress(done, total, row):
        print(f"\rrun {done}/{total}: {row.preset} seed {row.seed} "
              f"{'goal' if row.success else 'failed'}{' ' * 20}", end="" if done < total else "\n",
              file=sys.stderr, flush=True)

    distinct = len({tuple(skill.path(p).states) for p in presets})
    print(f"evaluating {len(presets)} preset(s) ({distinct} distinct event path(s), presets on one path share "
          f"its runs) x {trials} trial(s), {monitor} process monitor, {perturbation} perturbation"
          + (", replanning" if replan else "") + (f", lift-off {lift_off_m * 1e3:g} mm" if lift_off_m else "")
          + " ...",
          file=sys.stderr, flush=True)
    start = time.perf_counter()
    rows = run_trials(skill_path, presets, trials, monitor=monitor, model=model, jobs=jobs,
                      first_seed=first_seed, max_duration_s=max_duration_s, progress=progress, replan=replan,
                      overrun=lift_off_m, geometry=geometry)
    wall = time.perf_counter() - start
    doc = {"skill": str(skill_path), "monitor": monitor, "perturbation": perturbation, "replan": replan,
           "lift_off_m": lift_off_m,
           "perturbation_model": model.__dict__ | {"grasp_stiffness": list(model.grasp_stiffness),
                                                   "backlash": list(model.backlash)},
           "trials_per_preset": trials, "first_seed": first_seed, "distinct_paths": distinct,
           "runs": distinct * trials, "wall_time_s": wall, "trials_per_minute": 60.0 * distinct * trials / wall,
           "skill_provenance": {"recordings": skill.provenance.recordings,
                                "parameters": skill.provenance.parameters},
           "presets": {s.preset: s.to_dict() for s in summarise(rows, skill)}}
    runs = {(tuple(skill.path(r.preset).states), r.seed): r for r in rows}   # presets on one path share its runs
    doc["monitor_agreement"] = overall_agreement(list(runs.values()))
    return doc, rows


def trials_document(doc: dict, rows: list) -> dict:
    """The rows file (``format`` pbd_drake.trials) of an :func:`evaluate` result."""
    return {"format": TRIALS_FORMAT, "schema_version": JSON_SCHEMA_VERSION, **doc, "rows": [r.to_dict() for r in rows]}


def format_table(doc: dict) -> str:
    """The Table 5.2 analog of an :func:`evaluate` document, as text."""
    from ..evaluation.monte_carlo import emphasis_of

    out = [f"Table 5.2 analog: {doc['trials_per_preset']} trial(s) per preset, {doc['monitor']} process monitor, "
           f"{doc['perturbation']} perturbation" + (", replanning" if doc.get("replan") else "")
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
    out.append(f"{doc['runs']} runs in {doc['wall_time_s']:.0f} s ({doc['trials_per_minute']:.1f} runs per minute)")
    return "\n".join(out)
