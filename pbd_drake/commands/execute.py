"""``pbd-drake execute``: one whole simulated execution of a learned skill (thesis Fig. 2.3, §5.4.2)."""

from __future__ import annotations

import contextlib
import sys
from pathlib import Path

from ..errors import InputError
from ..replay import DEFAULT_HOST, Replay, add_meshcat_host_option, check_host
from . import (add_config_options, add_geometry_option, add_json_option, add_lift_off_option, add_skill_options,
               load_skill, positive_type, print_json, resolve_config, seed_type)


#: The replay's camera and where it looks [m]: on the task (the supports and the spindle between
#: them), with the gripper and the forearm in view, not the whole arm.
EXECUTION_CAMERA = ([0.22, -0.16, 0.20], [0.02, 0.0, 0.01])


def add_parser(sub) -> None:
    p = sub.add_parser(
        "execute", help="run the learned skill on the simulated arm (process monitor, event path planner, "
                        "discrete event controller, hybrid force/position controller)",
        description="Load a skill file (from `pbd-drake learn --out FILE`) and run one whole execution: the "
                    "event path planner gives the preset's event path, the process monitor (learned, or the "
                    "true-geometry oracle with --monitor oracle) reports contact states from the noisy pose and "
                    "wrench sensors, the discrete event controller plays out the learned P(t), F(t) of each state "
                    "on the path, and the Raibert-Craig hybrid controller drives a 5-DOF Scorbot-like arm holding "
                    "the spindle through a compliant grasp. Prints whether the goal was reached, the task time, "
                    "the visited states, why the run stopped, and the computation time per HDS system.")
    add_geometry_option(p)
    add_skill_options(p, "the process monitor: the skill's learned one (default) or the true geometry's oracle")
    p.add_argument("--preset", default=None,
                   help="which preset's event path to follow: time, reliability, effort, demonstrations, even "
                        "(default), custom if the skill was learned with --weights, or avoided (the "
                        "demonstrated route no preset selected, run as a control)")
    p.add_argument("--seed", type=seed_type, default=0, help="seed of the sensor noise (default: 0)")
    p.add_argument("--max-duration", type=positive_type, default=None, metavar="S",
                   help="longest simulated run [s] (default: 120)")
    p.add_argument("--replan", action="store_true",
                   help="on an unexpected state, go on along the event path planner's least-cost path from it "
                        "when A_D has one (the thesis's robot stopped there)")
    add_lift_off_option(p)
    add_config_options(p)
    p.add_argument("--html", metavar="FILE", type=Path, default=None,
                   help="write a self-contained Meshcat replay of the run (opens with no network)")
    add_meshcat_host_option(p)
    add_json_option(p, "the result on one line (so that several runs make a JSON Lines file)")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..inputs import check_output_file

    check_output_file(args.html, "--html")
    check_host(args.meshcat_host)
    from ..execution.config import ExecutionConfig

    config = resolve_config(args, ExecutionConfig())
    task, skill = load_skill(args)
    if config.preset not in skill.routes:
        raise InputError(f"no preset {config.preset!r} in this skill (it has {', '.join(skill.routes)})",
                         source="--preset")
    doc, result = execute_once(skill, task, config, seed=args.seed, html=args.html, meshcat_host=args.meshcat_host)
    if args.json:
        print_json(doc, indent=None)
        return 0
    print(f"preset {config.preset}: path {'-'.join(map(str, result.path))}")
    print(f"  {'reached the goal' if result.success else 'did not reach the goal'} after {result.task_time_s:.1f} s "
          f"({result.stop_reason})")
    print(f"  states reported: {'-'.join(map(str, result.state_sequence))}")
    if result.replanned_path:
        print(f"  replanned; the path in force at the end: {'-'.join(map(str, result.replanned_path))}")
    print(f"  wall time {result.wall_time_s:.1f} s, real-time factor {result.real_time_factor:.2f}")
    print("  computation: " + ", ".join(f"{k} {v:.2f} s" for k, v in result.computation_s.items()))
    if "html" in doc:
        print(f"wrote {doc['html']}")
    return 0


def execute_once(skill, task, config=None, *, seed: int = 0, html: Path | None = None,
                 meshcat_host: str = DEFAULT_HOST):
    """One execution as ``config`` says (an :class:`..execution.config.ExecutionConfig`; ``None``: its
    defaults), with a self-contained Meshcat replay written to ``html`` if given:
    ``(result document, ExecutionResult)``; the document records the resolved configuration and,
    when the configuration perturbs the world, what the seed drew. Progress goes to stderr.

    The replay's Meshcat server listens on ``meshcat_host`` (loopback by default) and is dropped
    once the replay is written; pydrake keeps it up as long as the execution diagram, i.e. to the
    end of the process, so a long-lived caller runs this through :func:`..replay.isolated`."""
    from ..configuration import config_dict
    from ..execution.config import ExecutionConfig
    from ..execution.run import simulate_execution

    config = config or ExecutionConfig()
    with Replay(meshcat_host) if html is not None else contextlib.nullcontext() as replay:
        if replay is not None:
            replay.meshcat.SetProperty("/Axes", "visible", False)
            replay.meshcat.SetCameraPose(camera_in_world=EXECUTION_CAMERA[0], target_in_world=EXECUTION_CAMERA[1])
        print(f"executing preset {config.preset} ({config.monitor} process monitor) ...", file=sys.stderr, flush=True)
        result = simulate_execution(skill, task, config, seed=seed, meshcat=None if replay is None else replay.meshcat)
        doc = {"preset": config.preset, "monitor": config.monitor, "seed": seed, **result.to_dict()}
        if config.perturbation.scale or any(result.perturbation.left_support + result.perturbation.right_support):
            doc["perturbation"] = result.perturbation.to_dict()
        doc["config"] = config_dict(config)
        if replay is not None:
            doc["html"] = str(replay.write(html))
    return doc, result
