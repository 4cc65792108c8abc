"""Benchmark: Monte Carlo trials per minute, one worker against one per core, in one run.

Runs the same seeded trials of one event path (nominal world, sensor noise by seed) first in
this process and then over worker processes, and prints the wall time, the trials per minute
of each and their ratio (the parallel speed-up, including the workers' start-up and skill
loading). Figures are measured in this run.

    python benchmarks/monte_carlo_rate.py --skill out/skill.json [--preset time] [--trials 4] [--jobs 2]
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
    args = parser.parse_args()

    from pbd_drake.evaluation.monte_carlo import PerturbationModel, run_trials

    figures = {}
    for jobs in (1, args.jobs):
        start = time.perf_counter()
        rows = run_trials(args.skill, [args.preset], args.trials, model=PerturbationModel.none(), jobs=jobs,
                          max_duration_s=args.max_duration)
        wall = time.perf_counter() - start
        figures[jobs] = wall
        sim = sum(r.task_time_s for r in rows)
        print(f"{jobs} worker(s): {args.trials} trials of {args.preset} in {wall:.1f} s wall "
              f"({60 * args.trials / wall:.1f} trials per minute; {sim:.0f} s simulated; "
              f"{sum(r.success for r in rows)} reached the goal)", flush=True)
    print(f"speed-up with {args.jobs} workers: {figures[1] / figures[args.jobs]:.2f}x "
          f"(cores: {os.cpu_count()})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
