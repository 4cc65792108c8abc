"""Benchmark: which part of the perturbation model the executions are sensitive to.

Runs the same seeded trials of one event path under the full default perturbation model and
under each of its parts alone (support offsets, support rotations, grasp offset, grasp
stiffness, backlash; the sensor noise is always on), and prints the success count and the
most common failure cause of each. Figures are measured in this run.

    python benchmarks/perturbation_sensitivity.py --skill out/skill.json [--preset time] [--trials 10]
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from dataclasses import replace


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--skill", required=True, help="skill file (e.g. out/skill.json from `make run`)")
    parser.add_argument("--preset", default="time")
    parser.add_argument("--trials", type=int, default=10)
    parser.add_argument("--jobs", type=int, default=None)
    args = parser.parse_args()

    from pbd_drake.evaluation.monte_carlo import PerturbationModel, failure_cause, run_trials, trial_defaults

    full, none = PerturbationModel(), PerturbationModel.none()
    models = {
        "default (all parts)": full,
        "support offsets only": replace(none, support_offset=full.support_offset),
        "support rotations only": replace(none, support_rotation=full.support_rotation),
        "grasp offset only": replace(none, grasp_offset=full.grasp_offset),
        "grasp stiffness only": replace(none, grasp_stiffness=full.grasp_stiffness),
        "backlash only": replace(none, backlash=full.backlash),
        "none (sensor noise)": none,
    }
    print(f"{args.trials} trials of {args.preset} per setting (same seeds)")
    for name, model in models.items():
        rows = run_trials(args.skill, [args.preset], args.trials, replace(trial_defaults(), perturbation=model),
                          jobs=args.jobs)
        causes = Counter(failure_cause(r.stop_reason) if r.stop_reason != "goal" else
                         f"false goal: truly in state {r.true_state}" for r in rows if not r.success)
        top = "; ".join(f"{n}x {c}" for c, n in causes.most_common(2))
        print(f"  {name:<24} {sum(r.success for r in rows):>2}/{len(rows)}  {top}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
