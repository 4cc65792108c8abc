"""The report's Table 5.2 section: the executions of each path, and how they compare with the thesis's.

:func:`table_5_2` writes one table per evaluation document (a perturbation setting), the
success-against-scale sweep when there are several, and the sentences comparing the figures with
thesis Table 5.2 (:mod:`.thesis`), each computed from the two sets of numbers. It reads typed
documents (:mod:`.report_evaluations`); :func:`table_5_2` takes plain ones too.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from . import thesis
from .monte_carlo import emphasis_of
from .report_evaluations import EvaluationResults, Table52Learning, evaluations_of
from .report_markdown import md_path, md_table, md_verdict


def sweep(evaluations: list[EvaluationResults], figures: dict) -> list[str]:
    """Success of each distinct path against the perturbation scale: the figure and its table."""
    evaluations = sorted(evaluations, key=lambda e: e.scale)
    first: dict[tuple, str] = {}
    for e in evaluations:
        for name, s in e.presets.items():
            first.setdefault(s.path, name)
    rows = [[name, md_path(list(route))] + [f"{e.presets[name].successes}/{e.presets[name].trials}"
                                          if name in e.presets else "-" for e in evaluations]
            for route, name in first.items()]
    return (["### Success against the world's uncertainty", "",
             "Each column runs every path under the default perturbation model with its spreads times the "
             "scale (0: none); a seed draws the same perturbation at every scale, scaled. Presets on one path "
             "share its runs and are listed once.", "",
             f"![success against perturbation scale]({figures['sweep'].name})", ""]
            + md_table(["path", "states"] + [f"×{e.scale:g}" for e in evaluations], rows) + [""])


def table_5_2(evaluations: list, figures: dict, doc) -> list[str]:
    """The section's Markdown lines. ``evaluations``: evaluation documents (dicts, as ``pbd-drake
    evaluate --json`` prints them, or :class:`.report_evaluations.EvaluationResults`); ``doc``: the
    learn document (a dict with at least what :class:`.report_evaluations.Table52Learning` reads, or a
    typed :class:`.report_documents.LearnResults`)."""
    evaluations = evaluations_of(evaluations)
    if isinstance(doc, Mapping):
        doc = Table52Learning.from_doc(doc)
    out = ["## Table 5.2 analog: executions of each path", ""]
    if not evaluations:
        return out + ["No trials were run.", ""]
    if "table_5_2" in figures:
        out += [f"![Table 5.2 analog]({figures['table_5_2'].name})", ""]
    if "sweep" in figures:
        out += sweep(evaluations, figures)
    for e in evaluations:
        out += _evaluation_table(e)
        out += ["", *compare_5_2(e, doc), ""]
    out += ["Computation time is the wall time spent in the four HDS systems' updates per run, on this "
            "machine; the thesis's is of its PM, DEC and CC on a Motorola 68040 board, so only the ordering "
            "across paths compares. Execution time here is simulated time from the start to the goal.", ""]
    return out


def _described(e: EvaluationResults) -> str:
    """What each trial of ``e`` draws, in words."""
    pm = e.perturbation_model
    if e.perturbation == "none":
        return "the nominal world (only the sensor noise differs by seed)"
    return (f"supports moved by σ {pm.support_offset * 1e3:.1f} mm and σ "
            f"{math.degrees(pm.support_rotation):.1f}°, a grasp offset of σ {pm.grasp_offset * 1e3:.1f} "
            f"mm, grasp stiffness ×{pm.grasp_stiffness[0]}–{pm.grasp_stiffness[1]}, backlash "
            f"×{pm.backlash[0]}–{pm.backlash[1]}, and its own sensor noise")


def _evaluation_table(e: EvaluationResults) -> list[str]:
    """One evaluation's heading, its row per preset beside the thesis's, its failures and monitor agreement."""
    out = [f"### {e.perturbation} perturbation: {e.trials_per_preset} trials per path, {e.monitor} "
           f"process monitor" + (", replanning from unexpected states" if e.replan else ""), "",
           f"Each trial draws {_described(e)}.", ""]
    rows = []
    for name, s in e.presets.items():
        t = thesis.TABLE_5_2.get(name)
        lo, hi = s.success_ci95
        time_s = f"{s.mean_task_time_s:.1f}" if s.mean_task_time_s is not None else "-"
        rows.append([name, emphasis_of(s.weights), md_path(s.path), f"{s.successes}/{s.trials}",
                     f"[{lo:.2f}, {hi:.2f}]", time_s, f"{sum(s.mean_computation_s.values()):.2f}",
                     f"{t[0]}/{t[1]}, {t[2]:.1f} s, {t[3]:.2f} s" if t else "-"])
    out += md_table(["path", "emphasis", "states", "successes", "95 % interval", "time [s]", "computation [s]",
                     "thesis: successes, time, computation"], rows)
    fails = [(name, s.failures) for name, s in e.presets.items() if s.failures]
    if fails:
        out += ["", "What stopped the failures:", ""]
        out += [f"- {name}: " + "; ".join(f"{k} ×{v}" for k, v in f.items()) for name, f in fails]
    if e.monitor_agreement is not None:
        out += ["", f"The process monitor reported the true contact state (the oracle of the trial's own world) "
                    f"at {e.monitor_agreement:.1%} of the runs' samples."]
    return out


def command_length(doc, states) -> float | None:
    """Summed length [m] of the derived commands along an event path (``None`` if one is missing);
    ``doc``: the learn document (typed, or a dict)."""
    from ..learning.strategy import path_commands

    if isinstance(doc, Mapping):
        doc = Table52Learning.from_doc(doc)
    by_key = {(r.state, r.incoming, r.outgoing): r.length for r in doc.commands}
    lengths = [by_key.get(k) for k in path_commands(list(states))]
    return None if any(v is None for v in lengths) else float(sum(lengths))


def compare_5_2(e: EvaluationResults, doc) -> list[str]:
    """Sentences comparing one evaluation with the thesis's Table 5.2, from the numbers (``doc``:
    the typed learn document, :class:`.report_documents.LearnResults` or :class:`.Table52Learning`)."""
    p = e.presets
    out = []
    timed = {k: v.mean_task_time_s for k, v in p.items() if v.mean_task_time_s is not None}
    if timed:
        fastest = min(timed, key=timed.get)
        t_fastest, t_time = thesis.table_5_2_fastest()
        same = timed.get(t_fastest) is not None and timed[t_fastest] <= min(timed.values()) + 1e-9
        out.append(f"Fastest path here: {fastest} ({timed[fastest]:.1f} s); in the thesis the {t_fastest} path was "
                   f"fastest ({t_time:.1f} s) ({md_verdict(same)}).")
        if "avoided" in timed and "time" in timed and timed["avoided"] < timed["time"]:
            la, lt = command_length(doc, p["avoided"].path), command_length(doc, p["time"].path)
            ca = doc.avoided.costs.get("time") if doc.avoided is not None else None
            ct = doc.presets["time"].costs.get("time") if "time" in doc.presets else None
            if None not in (la, lt, ca, ct):
                out.append(f" The control route is faster here although its predicted time cost is higher "
                           f"({ca:.0f} against {ct:.0f}, eq. 5.1's mean demonstrated lengths): the commands derived "
                           f"along it are {la * 1e3:.0f} mm long in all against {lt * 1e3:.0f} mm for the time "
                           "path; the executed time follows the derived commands, the predicted cost the "
                           "demonstrations.")
    rates = {k: v.rate for k, v in p.items()}
    best = max(rates.values())
    t_best = max(v[0] / v[1] for v in thesis.TABLE_5_2.values())
    out.append(f" Success rates range {min(rates.values()):.0%}–{best:.0%} here, "
               f"{min(v[0] / v[1] for v in thesis.TABLE_5_2.values()):.0%}–{t_best:.0%} in the thesis.")
    runs = {v.path: v for v in p.values()}     # presets on one path share its runs
    failed = sum(v.trials - v.successes for v in runs.values())
    if failed:
        start = doc.automaton.start
        free = sum(n for v in runs.values() for cause, n in v.failures.items()
                   if cause.startswith("unexpected state") and f" in state {start} " in cause)
        here = (f"Here {free} of the {failed} failed runs met an unexpected contact while still in the free "
                f"state {start}, i.e. on the way to the first contact." if free else
                f"Here none of the {failed} failed runs stopped on an unexpected contact in the free state.")
        out.append(f" The thesis's time path failed on the robot as follows: {thesis.TABLE_5_2_TIME_FAILURES}. "
                   + here)
    if "avoided" in rates:
        others = [r for k, r in rates.items() if k != "avoided"]
        out.append(f" The control succeeded {rates['avoided']:.0%} against {min(others):.0%}–{max(others):.0%} for "
                   f"the presets; the thesis's delayed path had {100 * thesis.table_5_2_success('avoided'):.0f} %, "
                   "around the average.")
    if len({v.path for v in p.values()}) < len(p):
        out.append(" Presets that share an event path share its runs (the weights reach the execution only "
                   "through the path), so their rows are equal.")
    return out
