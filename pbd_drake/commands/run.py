"""``pbd-drake run``: the main job, from the demonstrations to the report, in one command."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from ..replay import add_meshcat_host_option, check_host, isolated
from . import (add_demos_option, add_geometry_option, add_jobs_option, add_json_option, backend_of, count_type,
               print_json)


def add_parser(sub) -> None:
    p = sub.add_parser(
        "run", help="the main job: learn from the demonstrations, execute, evaluate, and write the report",
        description="Learn the skill from the recordings (Chapters 3-5), run the time preset once on the "
                    "simulated arm with a Meshcat replay, run --trials seeded executions of every event path "
                    "without and with the perturbation model (Table 5.2), and write the report with every table "
                    "and figure beside the thesis's values. Everything goes into --out: skill.json, "
                    "learning.json (the learning and its scores), execution.html, trials_none.json, "
                    "trials_default.json and report/report.md with its figures.")
    add_geometry_option(p)
    add_demos_option(p, "recordings with ground truth")
    p.add_argument("--out", metavar="DIR", type=Path, default=Path("out"), help="output folder (default: out)")
    p.add_argument("--trials", type=count_type, default=10, metavar="N",
                   help="trials per event path and perturbation setting (default: 10, as the thesis ran)")
    add_jobs_option(p)
    add_meshcat_host_option(p)
    add_json_option(p, "the files written and the headline figures")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..demonstration.recording import load_recordings
    from ..execution.config import ExecutionConfig
    from ..inputs import check_output_dir
    from ..jsonfile import write_json
    from ..task import load_task
    from . import JSON_SCHEMA_VERSION
    from .execute import execute_once
    from .report import learn_for_report, run_evaluations, write

    check_output_dir(args.out, "--out")
    check_host(args.meshcat_host)
    backend = backend_of(args)
    start = time.perf_counter()
    recordings = load_recordings(args.demos)
    task = load_task(args.geometry)
    doc, learning = learn_for_report(recordings, task)
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    skill = learning.skill
    learning_file = write_json(out / "learning.json", {"format": "pbd_drake.learning",
                                                       "schema_version": JSON_SCHEMA_VERSION, **doc}, indent=1)
    first = next(iter(skill.presets))
    # in a child process, so that the replay's Meshcat server ends with it, before the trials
    execution, _ = isolated(execute_once, skill, task, ExecutionConfig(preset=first), html=out / "execution.html",
                            meshcat_host=args.meshcat_host)
    evaluations = run_evaluations(skill, task, out, trials=args.trials, backend=backend, geometry=args.geometry)
    report = write(out / "report", doc, evaluations, learning, task, command="pbd-drake " + " ".join(sys.argv[1:]))
    files = {"skill": str(out / "skill.json"), "learning": str(learning_file), "execution_html": execution["html"],
             "trials": [str(out / f"trials_{e['perturbation']}.json") for e in evaluations], "report": str(report)}
    headline = {
        "distinct_paths": doc["distinct_paths"],
        "process_monitor_accuracy": doc.get("process_monitor", {}).get("sample_accuracy"),
        "commands_obstacle_free": [doc["commands_summary"]["obstacle_free"], doc["commands_summary"]["found"]],
        "execution": {k: execution[k] for k in ("preset", "success", "task_time_s", "stop_reason")},
        "successes": {e["perturbation"]: {name: [p["successes"], p["trials"]] for name, p in e["presets"].items()}
                      for e in evaluations},
        "wall_time_s": time.perf_counter() - start}
    if args.json:
        print_json({"files": files, **headline})
        return 0
    print(f"pbd-drake run: done in {headline['wall_time_s'] / 60:.1f} min")
    print(f"  {doc['distinct_paths']} distinct preset paths; "
          f"process monitor {headline['process_monitor_accuracy']:.3f} "
          f"of held-out samples; {headline['commands_obstacle_free'][0]}/{headline['commands_obstacle_free'][1]} "
          "commands obstacle-free by ground truth")
    print(f"  {first} preset executed once: {'goal' if execution['success'] else 'no goal'} after "
          f"{execution['task_time_s']:.1f} s ({execution['stop_reason']})")
    for e in evaluations:
        print(f"  {e['perturbation']} perturbation: " + ", ".join(
            f"{name} {p['successes']}/{p['trials']}" for name, p in e["presets"].items()))
    for value in files.values():
        for v in (value if isinstance(value, list) else [value]):
            print(f"  wrote {v}")
    print(f"\nThe report: {report}")
    return 0
