"""Benchmark: Monte Carlo trials per minute, one worker against one per core (and Ray), in one run.

Runs the same seeded trials of one event path (nominal world, sensor noise by seed) first in
this process, then over ``--jobs`` worker processes, and with ``--backend ray`` also as Ray
tasks on a local Ray instance of ``--jobs`` CPUs; prints each one's wall time and trials per
minute, the ratios, and what each backend costs to start (the process pool's start is inside
its wall time: spawning workers that import Drake and load the skill; Ray's instance start is
timed on its own, its workers' start is inside its wall time). Every backend's rows must
agree, seed for seed (the measured times aside). Figures are measured in this run.

    python benchmarks/monte_carlo_rate.py --skill out/skill.json [--preset time] [--trials 4] [--jobs 2]
                                          [--backend ray]
"""

from __future__ import annotations

import argparse
import os
import sys
import time


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--skill", required=True, help="skill file (e.g. out/skill.json from `make run`)")
    parser.add_argument("--preset", default="time")
    parser.add_argument("--trials", type=int, default=4)
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--max-duration", type=float, default=60.0)
    parser.add_argument("--backend", choices=("process", "ray"), default="process",
                        help="'ray': also run the trials on a local Ray instance")
    args = parser.parse_args()

    from pbd_drake.evaluation.backends import Backend
    from dataclasses import replace

    from pbd_drake.evaluation.monte_carlo import PerturbationModel, run_trials, trial_defaults

    runs = [("1 process", Backend("process", jobs=1)), (f"{args.jobs} processes", Backend("process", jobs=args.jobs))]
    if args.backend == "ray":
        import ray

        start = time.perf_counter()
        ray.init(num_cpus=args.jobs, include_dashboard=False, log_to_driver=False, logging_level="warning")
        print(f"Ray: a local instance of {args.jobs} CPUs started in {time.perf_counter() - start:.1f} s", flush=True)
        runs.append((f"Ray, {args.jobs} CPUs", Backend("ray")))
    figures, results = {}, {}
    for name, backend in runs:
        start = time.perf_counter()
        config = replace(trial_defaults(), perturbation=PerturbationModel.none(), max_duration_s=args.max_duration)
        rows = run_trials(args.skill, [args.preset], args.trials, config, backend=backend)
        wall = figures[name] = time.perf_counter() - start
        results[name] = [{k: v for k, v in r.to_dict().items() if k not in ("wall_time_s", "computation_s")}
                         for r in rows]
        sim = sum(r.task_time_s for r in rows)
        print(f"{name}: {args.trials} trials of {args.preset} in {wall:.1f} s wall "
              f"({60 * args.trials / wall:.1f} trials per minute; {sim:.0f} s simulated; "
              f"{sum(r.success for r in rows)} reached the goal)", flush=True)
    first = runs[0][0]
    for name, _ in runs[1:]:
        print(f"speed-up of {name} over {first}: {figures[first] / figures[name]:.2f}x (cores: {os.cpu_count()})")
    same = all(results[name] == results[first] for name, _ in runs)
    print("rows agree seed for seed on every backend" if same else "ROWS DIFFER between backends")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
