"""Benchmark: the real-time factor of whole executions at the default time step.

Learns the skill from the bundled demonstrations (or loads ``--skill``), then runs one
execution per preset with the learned process monitor (and, with ``--oracle``, also with the
oracle) and prints, per run, the simulated time, the wall time, their ratio and the
computation time of each HDS system and of the support registration. With
``--compare-registration`` each run is made again without the support registration, and the
ratio of the two real-time factors is printed; with ``--compare-events``, each run is made
again with the discrete event controller taking the monitor's word alone (no force-confirmed
events, no alternate states: ``confirm_load`` 0, ``alternates`` off). Figures are measured in this run.

    python benchmarks/execution_rtf.py [--skill FILE] [--presets time even] [--max-duration 40] [--oracle]
                                       [--compare-registration | --compare-events]
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--skill", default=None, help="skill file (default: learn one now, about a minute)")
    parser.add_argument("--presets", nargs="+", default=["time", "reliability", "effort", "demonstrations", "even"])
    parser.add_argument("--max-duration", type=float, default=40.0)
    parser.add_argument("--oracle", action="store_true", help="also run with the oracle process monitor")
    parser.add_argument("--compare-registration", action="store_true",
                        help="also run each without the support registration, side by side")
    parser.add_argument("--compare-events", action="store_true",
                        help="also run each with the event controller on the monitor's word alone, side by side")
    args = parser.parse_args()
    if args.compare_registration and args.compare_events:
        parser.error("--compare-registration and --compare-events: one comparison per run")

    from pbd_drake.demonstration.recording import load_recordings
    from pbd_drake.execution.config import ExecutionConfig
    from pbd_drake.execution.run import simulate_execution
    from pbd_drake.learning.pipeline import learn_skill
    from pbd_drake.learning.skill import Skill
    from pbd_drake.task import load_task

    task = load_task()
    if args.skill:
        skill = Skill.load(args.skill, geometry_sha256=task.geometry.sha256)
    else:
        print("learning the skill ...", file=sys.stderr, flush=True)
        skill = learn_skill(load_recordings(), characteristic_length=task.geometry.characteristic_length,
                            cross_validate=False).skill
    monitors = ["learned"] + (["oracle"] if args.oracle else [])
    compared = "registration" if args.compare_registration else "events" if args.compare_events else None
    settings = [True, False] if compared else [True]
    print(f"{'preset':<15} {'monitor':<8} {'new':<4} {'sim s':>6} {'wall s':>7} {'RTF':>5}  stop reason; "
          "computation [s] PM / EPP / DEC / CC / registration")
    ratios = []
    for preset in args.presets:
        for monitor in monitors:
            rtf = {}
            for new in settings:
                config = ExecutionConfig(monitor=monitor, max_duration_s=args.max_duration)
                if not new and compared == "registration":
                    config = replace(config, registration=None)
                elif not new:
                    config = replace(config, controller=replace(config.controller, confirm_load=0.0, alternates=False))
                r = simulate_execution(skill, task, preset=preset, seed=0, config=config)
                c = r.computation_s
                rtf[new] = r.real_time_factor
                print(f"{preset:<15} {monitor:<8} {'on' if new else 'off':<4} {r.task_time_s:6.1f} "
                      f"{r.wall_time_s:7.1f} {r.real_time_factor:5.2f}  {r.stop_reason}; "
                      f"{c['process_monitor']:.2f} / {c['event_path_planner']:.3f} / "
                      f"{c['discrete_event_controller']:.2f} / {c['hybrid_controller']:.2f} / "
                      f"{c.get('support_registration', 0.0):.2f}", flush=True)
            if len(rtf) == 2:
                ratios.append(rtf[True] / rtf[False])
    if ratios:
        what = "the registration" if compared == "registration" else "force-checked events"
        print(f"real-time factor with {what} over without: {min(ratios):.2f}-{max(ratios):.2f} "
              f"(median {sorted(ratios)[len(ratios) // 2]:.2f}, {len(ratios)} pairs)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
