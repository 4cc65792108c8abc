"""``pbd-drake report``: every table and figure of the thesis regenerated, beside the thesis's values."""

from __future__ import annotations

import sys
from pathlib import Path

from ..errors import InputError
from . import (JSON_SCHEMA_VERSION, add_demos_option, add_geometry_option, add_jobs_option, add_json_option,
               backend_of, count_type, print_json)
from .evaluate import scales_type

#: The perturbation scales a report evaluates when it runs its own trials (none and the default).
SCALES = (0.0, 1.0)


def add_parser(sub) -> None:
    p = sub.add_parser(
        "report", help="write the Markdown report: Fig. 3.1, Tables 3.2, 3.3, 4.1, 5.2, Figs. 4.8, 4.9, 4.11, 5.1 "
                       "and the process monitor's figures, each beside the thesis's values",
        description="Learn from the recordings (as `pbd-drake learn` does, seed 0), score everything against the "
                    "ground truth the recordings and the geometry file carry, and write one Markdown report with "
                    "PNG figures. Table 5.2 comes from the trial files given with --trials (written by "
                    "`pbd-drake evaluate --out`, for a skill learned from the same recordings with the same "
                    "parameters); without them, the report writes the skill it learned next to itself and runs "
                    "--runs trials per event path under each --perturbation-scale (by default once without and once "
                    "with the perturbation model).")
    add_geometry_option(p)
    add_demos_option(p)
    p.add_argument("--out", metavar="DIR", type=Path, default=Path("out/report"),
                   help="folder for report.md and its figures (default: out/report)")
    p.add_argument("--trials", metavar="FILE", type=Path, action="append", default=None,
                   help="a trials file from `pbd-drake evaluate --out` (repeat for several)")
    p.add_argument("--runs", type=count_type, default=4, metavar="N",
                   help="without --trials: trials per event path and perturbation setting (default: 4)")
    p.add_argument("--perturbation-scale", type=scales_type, default=list(SCALES), metavar="K[,K...]",
                   help="without --trials: the perturbation scales to run, each the default model's spreads "
                        "times K (default: 0,1, none and the default; e.g. 0,0.5,1,2 for a sweep, which the "
                        "report draws as success against scale)")
    add_jobs_option(p)
    add_json_option(p, "where the report and its figures are")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..demonstration.recording import load_recordings
    from ..inputs import check_output_dir
    from ..task import load_task

    check_output_dir(args.out, "--out")
    backend = backend_of(args)
    trial_docs = [read_trials(path) for path in args.trials or []]
    recordings = load_recordings(args.demos)
    for path, t in zip(args.trials or [], trial_docs, strict=True):   # before the learning's minute and a half
        check_trials_recordings(path, t, recordings)
        check_trials_presets(path, t)
    task = load_task(args.geometry)
    doc, learning = learn_for_report(recordings, task)
    for path, t in zip(args.trials or [], trial_docs, strict=True):
        check_trials_parameters(path, t, learning.skill)
    evaluations = trial_docs
    if not trial_docs:
        evaluations = run_evaluations(learning.skill, task, args.out, trials=args.runs, backend=backend,
                                      scales=args.perturbation_scale, geometry=args.geometry)
    path = write(args.out, doc, evaluations, learning, task, command="pbd-drake " + " ".join(sys.argv[1:]))
    if args.json:
        print_json({"report": str(path), "figures": sorted(str(p) for p in path.parent.glob("*.png"))})
    else:
        print(f"wrote {path}")
    return 0


def learn_for_report(recordings, task):
    """``(learn document, learning)``; the recordings must carry ground truth to be scored."""
    from .learn import learn_document

    if not all(r.truth_contacts is not None for r in recordings):
        missing = next(r.metadata.name for r in recordings if r.truth_contacts is None)
        raise InputError("has no ground truth (true contacts), which the report scores against; "
                         "use recordings from `pbd-drake demonstrate`", source=missing, field="truth_contacts")
    doc, _, learning = learn_document(recordings, task)
    return doc, learning


def run_evaluations(skill, task, out_dir: Path, *, trials: int, jobs: int | None = None, backend=None,
                    scales=SCALES, geometry: Path | None = None) -> list[dict]:
    """Save ``skill`` to ``out_dir/skill.json`` and evaluate every route under each perturbation
    scale (:meth:`..evaluation.monte_carlo.PerturbationModel.scaled`), in the world of the
    ``geometry`` file (``None``: the bundled one), on ``backend`` (``None``: ``jobs`` local
    processes); each result is also written as ``out_dir/trials_<perturbation>.json``
    (``none``, ``default``, ``x2`` …)."""
    from ..jsonfile import write_json
    from .evaluate import evaluate, format_table, trials_document

    out_dir.mkdir(parents=True, exist_ok=True)
    skill_path = skill.save(out_dir / "skill.json")
    docs = []
    for scale in scales:
        doc, rows = evaluate(skill_path, skill, skill.routes, trials=trials, scales=[scale], jobs=jobs,
                             backend=backend, geometry=geometry)
        write_json(out_dir / f"trials_{doc['perturbation']}.json", trials_document(doc, rows), indent=1)
        print(format_table(doc), file=sys.stderr, flush=True)
        docs.append(doc)
    return docs


def read_trials(path: Path) -> dict:
    """A trials file (``pbd_drake.trials``), checked for its format and every field the report reads
    (types and ranges: counts are integers, rates and times finite, ``successes ≤ trials``)."""
    from ..jsonfile import check_format, read_json
    from .evaluate import TRIALS_FORMAT

    d = read_json(path)
    if not isinstance(d, dict):
        raise InputError("not a trials file (expected a JSON object)", source=path)
    check_format(d, TRIALS_FORMAT, JSON_SCHEMA_VERSION, path)
    check = _TrialsChecks(path)
    check.top_level(d)
    if d["perturbation"] != "none":  # the report describes the model's draws
        check.perturbation_model(d["perturbation_model"])
    for name, p in d["presets"].items():
        check.preset(f"presets.{name}", p)
    recordings = d["skill_provenance"].get("recordings", [])
    if not isinstance(recordings, list) or not all(isinstance(r, dict) for r in recordings):
        check.fail("expected a list of {name, sha256}", "skill_provenance.recordings")
    return d


#: The top-level fields of a trials file the report reads ...
_TRIALS_FIELDS = ("presets", "perturbation", "perturbation_model", "trials_per_preset", "monitor", "skill_provenance")
#: ... and the JSON type of those that are not numbers.
_TRIALS_TYPES = (("presets", dict, "an object"), ("skill_provenance", dict, "an object"),
                 ("perturbation_model", dict, "an object"), ("perturbation", str, "a string"),
                 ("monitor", str, "a string"))
#: The fields of each preset's summary.
_PRESET_FIELDS = ("path", "weights", "trials", "successes", "success_ci95", "mean_task_time_s",
                  "mean_computation_s", "failures")


class _TrialsChecks:
    """The checks of :func:`read_trials`, each failure an :class:`InputError` naming the file and the field."""

    def __init__(self, path: Path):
        self.path = path

    def fail(self, message: str, field: str):
        raise InputError(message, source=self.path, field=field)

    def number(self, value, field: str, **limits) -> float:
        from ..inputs import finite_float

        return finite_float(value, source=self.path, field=field, **limits)

    def count(self, value, field: str, **limits) -> int:
        from ..inputs import integer

        return integer(value, source=self.path, field=field, **limits)

    def top_level(self, d: dict) -> None:
        for key in _TRIALS_FIELDS:
            if key not in d:
                self.fail("missing (written by an older pbd-drake evaluate? run it again)", key)
        for key, kind, name in _TRIALS_TYPES:
            if not isinstance(d[key], kind):
                self.fail(f"expected {name}, got {type(d[key]).__name__}", key)
        self.count(d["trials_per_preset"], "trials_per_preset", lo=1)
        if not isinstance(d.get("replan", False), bool):
            self.fail("expected true or false", "replan")

    def perturbation_model(self, pm: dict) -> None:
        from ..inputs import finite_array

        for key in ("support_offset", "support_rotation", "grasp_offset", "grasp_stiffness", "backlash"):
            if key not in pm:
                self.fail("missing", f"perturbation_model.{key}")
        for key in ("support_offset", "support_rotation", "grasp_offset"):
            self.number(pm[key], f"perturbation_model.{key}", lo=0.0)
        for key in ("grasp_stiffness", "backlash"):
            finite_array(pm[key], source=self.path, field=f"perturbation_model.{key}", shape=(2,))

    def preset(self, at: str, p) -> None:
        from ..learning.cspace import state_id

        if not isinstance(p, dict):
            self.fail("expected an object", at)
        for key in _PRESET_FIELDS:
            if key not in p:
                self.fail("missing", f"{at}.{key}")
        if not isinstance(p["path"], list) or not p["path"]:
            self.fail("expected a list of states", f"{at}.path")
        for i, s in enumerate(p["path"]):
            state_id(s, source=self.path, field=f"{at}.path[{i}]")
        if p["weights"] is not None:   # null: the avoided route, which no weights selected
            self.weights(p["weights"], f"{at}.weights")
        trials = self.count(p["trials"], f"{at}.trials", lo=1)
        self.count(p["successes"], f"{at}.successes", lo=0, hi=trials)
        ci = p["success_ci95"]
        if not isinstance(ci, list) or len(ci) != 2:
            self.fail("expected [low, high]", f"{at}.success_ci95")
        low = self.number(ci[0], f"{at}.success_ci95[0]", lo=0.0, hi=1.0)
        self.number(ci[1], f"{at}.success_ci95[1]", lo=low, hi=1.0)
        if p["mean_task_time_s"] is not None:
            self.number(p["mean_task_time_s"], f"{at}.mean_task_time_s", lo=0.0)
        for key, read, lo in (("mean_computation_s", self.number, 0.0), ("failures", self.count, 0)):
            if not isinstance(p[key], dict):
                self.fail("expected an object", f"{at}.{key}")
            for k, v in p[key].items():
                read(v, f"{at}.{key}.{k}", lo=lo)

    def weights(self, w, at: str) -> None:
        from ..learning.strategy import AREAS

        if not isinstance(w, dict) or set(w) != set(AREAS):
            self.fail(f"expected null or the weights of {', '.join(AREAS)}", at)
        for a in AREAS:
            self.number(w[a], f"{at}.{a}", lo=0.0)


def check_trials_presets(path: Path, trials: dict) -> None:
    """Refuse trials without a preset to compare (the avoided route alone is only a control)."""
    if not set(trials["presets"]) - {"avoided"}:
        raise InputError("no preset's trials (the report compares the presets, with the avoided route as a "
                         "control)", source=path, field="presets")


def check_trials_recordings(path: Path, trials: dict, recordings) -> None:
    """Refuse trials of a skill learned from other recordings than ``recordings``."""
    from ..learning.skill import recording_digest

    theirs = [r.get("sha256") for r in trials["skill_provenance"].get("recordings", [])]
    if theirs != [recording_digest(r) for r in recordings]:
        raise InputError("these trials ran a skill learned from other recordings than --demos", source=path,
                         field="skill_provenance.recordings")


def check_trials_parameters(path: Path, trials: dict, skill) -> None:
    """Refuse trials of a skill learned with other parameters than ``skill``'s."""
    import json

    theirs = trials["skill_provenance"]
    if theirs.get("parameters") != json.loads(json.dumps(skill.provenance.parameters)):
        raise InputError("these trials ran a skill learned with other parameters than the report's (seed 0, "
                         "presets' commands)", source=path, field="skill_provenance.parameters")


def write(out_dir: Path, doc: dict, evaluations: list[dict], learning, task, command: str = "") -> Path:
    """Write the report and its figures into ``out_dir``."""
    from ..evaluation.report import write_report

    print(f"writing the report to {out_dir} ...", file=sys.stderr, flush=True)
    return write_report(out_dir, doc, evaluations, learning=learning, task=task, command=command)
