"""The report: one Markdown file with PNG figures, every table beside the thesis's own values.

:func:`write_report` takes the learning document (what ``pbd-drake learn --json`` prints, with
ground truth), the in-memory learning (for the command figures, which need the roadmaps) and
any number of evaluation documents (what ``pbd-drake evaluate --json`` prints, e.g. one without
and one with perturbation), and writes ``report.md`` and its figures into one folder:

=============================  ==============================================================
file                           thesis analog
=============================  ==============================================================
``fig_3_1_automaton.png``      Fig. 3.1: A_D with each state's learned constraint labels
``fig_4_8_demonstrated.png``   Fig. 4.8: a demonstrated path and the command derived from it
``fig_4_9_undemonstrated.png`` Fig. 4.9: an undemonstrated command
``fig_4_11_force.png``         Fig. 4.11: F(t): measured, projected, final
``fig_5_1_paths.png``          Fig. 5.1: the selected event paths drawn on A_D
``process_monitor.png``        §5.4.2: the process monitor's held-out accuracy and confusion
``table_5_2_success.png``      Table 5.2: success rates with 95 % intervals
=============================  ==============================================================

Every comparison sentence is computed from the two sets of numbers (the thesis's from
:mod:`.thesis`); where they differ the report says by how much and gives the reason that the data
show (nothing is tuned to match). The Table 5.2 section is in :mod:`.report_table_5_2`, the
Markdown helpers in :mod:`.report_markdown`, the figures in :mod:`.report_figures`.

The entry points (:func:`write_report`, :func:`render_report`, :func:`write_figures`,
:func:`table_5_2`) take the documents as plain dicts and read them once into typed, checked
results (:class:`.report_documents.LearnResults`, :class:`.report_evaluations.EvaluationResults`);
the sections read those. A missing or mistyped field is an :class:`~pbd_drake.errors.InputError`
naming it (``learn document: identification.true_constraints: missing``).
"""

from __future__ import annotations

import datetime as _dt
from collections.abc import Mapping
from pathlib import Path

from .. import __version__
from . import thesis
from .monte_carlo import emphasis_of
from .report_documents import (DemonstratedRoute, LearnResults, ProcessMonitorScores, RecordingRow,
                               SurfaceParams)
from .report_evaluations import EvaluationResults, evaluations_of
from .report_markdown import md_event, md_name, md_path, md_table, md_verdict
from .report_table_5_2 import command_length, table_5_2

__all__ = ["REPORT_NAME", "command_length", "normals_within", "render_report", "table_5_2", "write_figures",
           "write_report"]

REPORT_NAME = "report.md"


def _learn_results(doc) -> LearnResults:
    """The learn document typed (read once, at the entry points; a typed one passes through)."""
    return doc if isinstance(doc, LearnResults) else LearnResults.from_doc(doc)


# ---------------------------------------------------------------------------------------
# sections
# ---------------------------------------------------------------------------------------

def _summary(doc: LearnResults, evaluations: list[EvaluationResults]) -> list[str]:
    i = doc.identification
    t_cons, t_all = thesis.table_3_2_consistent()
    g = doc.regression
    t_norm, t_rows = thesis.table_3_3_normals_within(g.normal_tolerance)
    ours_norm, ours_rows = normals_within(doc, g.normal_tolerance)
    s = doc.commands_summary
    t41 = thesis.TABLE_4_1
    ratios = [c.length_ratio for c in doc.commands if c.demonstrated and c.length_ratio is not None
              and c.obstacle_free and (c.demonstrated_length or 0) >= 0.01]
    pm = doc.process_monitor
    rows = [
        ["Ch. 3", "true constraints given one label throughout (sequences alone / refined with poses)",
         f"{i.consistent_thesis}/{i.true_constraints} / {i.consistent_refined}/{i.true_constraints}",
         f"{t_cons}/{t_all} (sequences alone)"],
        ["Ch. 3", f"C-surface normals within {g.normal_tolerance} of the truth (either sign)",
         f"{ours_norm}/{ours_rows}", f"{t_norm}/{t_rows} (from Table 3.3's values)"],
        ["Ch. 3", "fit RMSE within twice the pose noise's effect", f"{g.rmse_within_twice_noise}/{g.constraints}",
         "not reported"],
        ["Ch. 4", "commands needed by the executed paths: found / undemonstrated",
         f"{s.found} / {s.undemonstrated} (+{s.failed} not found)",
         f"{len(t41)} / {sum(not r[2] for r in t41)}"],
        ["Ch. 4", "of those, obstacle-free by ground truth", f"{s.obstacle_free}/{s.found}",
         f"{sum(r[4] for r in t41)}/{len(t41)}"],
        ["Ch. 4", "shortest obstacle-free demonstrated command (demonstration ≥ 10 mm), share of its demonstration",
         f"{min(ratios):.0%}" if ratios else "-", f"{thesis.FIG_4_8_LENGTH_RATIO:.0%} (P(t) {thesis.FIG_4_8_COMMAND})"],
        ["Ch. 5", "distinct event paths over the five presets", str(doc.distinct_paths),
         str(thesis.fig_5_1_distinct_paths())],
    ]
    if pm is not None:
        rows.append(["§5.4.2", "process monitor: held-out samples labelled right", f"{pm.sample_accuracy:.3f}",
                     f"{thesis.PROCESS_MONITOR_ACCURACY:.2f}"])
    t_w = sum(v[0] for v in thesis.TABLE_5_2_ROWS.values())
    t_n = sum(v[1] for v in thesis.TABLE_5_2_ROWS.values())
    for e in evaluations:
        runs = {p.path: p for p in e.presets.values()}    # presets on one path share its runs
        wins = sum(p.successes for p in runs.values())
        n = sum(p.trials for p in runs.values())
        rows.append(["Table 5.2", f"successful executions over the {len(runs)} distinct paths, "
                                  f"{e.perturbation} perturbation",
                     f"{wins}/{n} ({wins / n:.0%})",
                     f"{t_w}/{t_n} ({t_w / t_n:.0%}, {len(thesis.TABLE_5_2_ROWS)} paths on the robot)"])
    return ["## Summary", "", *md_table(["where", "result", "here", "thesis"], rows), ""]


def normals_within(doc: LearnResults | dict, tolerance: float) -> tuple[int, int]:
    """How many learned constraints' normals (e, f) lie within ``tolerance`` of the truth, either
    sign (the measure :func:`.thesis.table_3_3_normals_within` applies to the thesis's table);
    ``doc``: the learn document (typed, or a dict)."""
    doc = _learn_results(doc)
    rows = [c for c in doc.constraints if c.true_params is not None]
    n = sum(thesis.normal_error((c.params.e, c.params.f),
                                (c.true_params.e, c.true_params.f)) <= tolerance for c in rows)
    return n, len(rows)


def _estimate_and_truth(params: SurfaceParams, truth: SurfaceParams | None, key: str, scale: float) -> str:
    """One Table 3.3 cell: the estimated parameter ``key`` over its true value (when known), in mm
    (``scale`` 1e3) or unitless (``scale`` 1)."""
    def shown(v):
        return f"{v * scale:.2f}" if scale != 1 else f"{v:.3f}"

    ours = shown(getattr(params, key))
    return ours if truth is None else ours + "<br>" + shown(getattr(truth, key))


def _chapter_3(doc: LearnResults, figures: dict) -> list[str]:
    i = doc.identification
    t_cons, t_all = thesis.table_3_2_consistent()
    out = ["## Chapter 3: the partial C-space", "",
           "### Fig. 3.1 analog: each demonstrated state's learned constraint set", ""]
    if "fig_3_1" in figures:
        out += [f"![Fig. 3.1 analog]({figures['fig_3_1'].name})", ""]
    out += [f"{len(doc.states)} demonstrated states (the thesis's Fig. 3.1 has {thesis.FIG_3_1_STATES}). "
            "Labels are the refined ones; a state with several label sets had them differ between visits.", ""]
    out += md_table(["state", "constraint labels"],
                  [[s, " \\| ".join("{" + ", ".join(x) + "}" for x in sets)] for s, sets in doc.states.items()])
    out += ["", "### Table 3.2 analog: true constraints and the labels given them", "",
            f"Every label sound (never two true constraints): **{'yes' if i.sound else 'NO'}**. "
            f"From the PM triples alone (the thesis's gnm-process) {i.consistent_thesis} of "
            f"{i.true_constraints} true constraints keep one label throughout; settling correspondences and "
            f"repeat estimates with pose data gives {i.consistent_refined} of {i.true_constraints}. "
            f"The thesis's Table 3.2: {t_cons} of {t_all}, with repeat estimates for "
            + ", ".join(f"{k} ({', '.join(v)})" for k, v in thesis.TABLE_3_2.items() if len(v) > 1) + ".", ""]
    share, t_share = i.consistent_thesis / i.true_constraints, t_cons / t_all
    out += [f"Share identified consistently from the sequences alone: {share:.0%} here, {t_share:.0%} in the "
            f"thesis ({md_verdict(abs(share - t_share) < 0.1)}). Our demonstrations touch {i.true_constraints} "
            f"distinct contacts (the thesis's {t_all}), many of them brushed in a single visit, where the "
            "sequences give merging nothing to ratify (§3.4.4's own explanation of its repeat estimates).", ""]
    rows = []
    for r in i.table_3_2:
        rows.append([r.true_constraint, r.type, ", ".join(r.thesis_labels), ", ".join(r.refined_labels),
                     "yes" if len(r.refined_labels) == 1 else "no"])
    out += md_table(["true", "type", "labels (sequences alone)", "labels (refined)", "one label"], rows)
    split = [r for r in i.table_3_2 if r.apart]
    if split:
        out += ["", "Why the refined step kept apart labels that the truth says are one constraint (the pose "
                    "evidence it had; a merge needs both labels' fits determined, and a label must never stand for "
                    "two constraints):", ""]
        out += [f"- {r.true_constraint}: {p.a} / {p.b}: {p.why}" for r in split for p in r.apart]
    g = doc.regression
    t_norm, t_rows = thesis.table_3_3_normals_within(g.normal_tolerance)
    out += ["", "### Table 3.3 analog: regression of each C-surface", "",
            "Total least squares on each label's data set (eqs. 3.3–3.11). Parameters in mm (b, c, d) and "
            "unitless (e, f: the edge's normal); upper value estimated, lower value true (from the geometry, "
            "used only here). RMSE is of φ in mm beside the pose noise's own effect on φ.", ""]
    rows = []
    mm = 1e3
    for c in doc.constraints:
        p, t = c.params, c.true_params
        rows.append([c.label, c.true_text(),
                     *(_estimate_and_truth(p, t, k, mm) for k in "bcd"),
                     *(_estimate_and_truth(p, t, k, 1) for k in "ef"),
                     f"{c.rmse * mm:.3f} / {c.noise_rmse * mm:.3f}",
                     f"{c.normal_error:.3f}" if c.normal_error is not None else "-",
                     f"{c.normal_error_position_only:.3f}" if c.normal_error_position_only is not None else "-",
                     str(c.force_samples), ", ".join(c.states), c.note])
    out += md_table(["label", "true", "b", "c", "d", "e", "f", "RMSE / noise [mm]", "\\|Δn\\|",
                   "\\|Δn\\| without force", "force samples", "states in data set", "note"], rows)
    short = sum(1 for c in doc.constraints if c.coverage is not None and not c.coverage.comparable)
    ours, rows_n = normals_within(doc, g.normal_tolerance)
    out += ["", f"Normals within {g.normal_tolerance} of the truth: {g.normal_within_tolerance} of "
                f"{g.constraints} here with the sign our fits fix (from the events, or from the force where it "
                f"took part); {ours} of {rows_n} "
                f"({ours / rows_n:.0%}) either sign, as the thesis's table can be read (its sign convention differs "
                f"row to row): {t_norm} of {t_rows} ({t_norm / t_rows:.0%}) from Table 3.3's printed values "
                f"({md_verdict(abs(ours / rows_n - t_norm / t_rows) < 0.15)}). RMSE within twice the noise: "
                f"{g.rmse_within_twice_noise} of {g.constraints}. {short} of our constraints have data over "
                f"less than {g.comparable_fraction:.0%} of their surface's extent along the edge or in θ: "
                "the thesis's §3.5.3 reason for its less accurate rows (a surface visited briefly, or one the "
                "task's geometry lets the spindle move over only a little). Those fits describe the surface "
                "where it was demonstrated, not beyond; the note column says which.", ""]
    if g.friction is not None:
        out += [f"The force-aided regression (thesis §6.3.1) refined the {g.force_aided_labels} labels felt alone "
                f"under load: the contact force, less Coulomb friction (μ = {g.friction:.2f} estimated from the "
                f"sliding samples), fixes the normal's sign and the force's line of action the vertex. Normals within "
                f"{g.normal_tolerance}: {g.normal_within_tolerance_position_only} without force, "
                f"{g.normal_within_tolerance} with; {g.normals_worse_with_force} worse by more than 0.01.", ""]
    return out


def _chapter_4(doc: LearnResults, figures: dict) -> list[str]:
    s = doc.commands_summary
    t41 = thesis.TABLE_4_1
    mm = 1e3
    out = ["## Chapter 4: position and force commands", "",
           "### Table 4.1 analog: the commands the executed event paths need", ""]
    rows = []
    for r in doc.commands:
        ratio = f"{r.length_ratio:.0%}" if r.length_ratio is not None else "n/a"
        rows.append([r.number, r.state, md_event(r.incoming), r.outgoing,
                     "dem" if r.demonstrated else "undem", f"{r.length * mm:.1f}",
                     f"{r.demonstrated_length * mm:.1f}" if r.demonstrated_length is not None else "-",
                     ratio, r.verdict])
    out += md_table(["P(t)", "state", "from", "to", "dem/undem", "length [C-space mm]", "demonstrated", "ratio",
                   "obstacle-free (truth)"], rows)
    t_und = sum(not r[2] for r in t41)
    t_yes = sum(r[3] == "yes" for r in t41)
    t_free = sum(r[4] for r in t41)
    short = s.demonstrated_at_most_70_percent
    out += ["", f"Here: {s.found} commands ({s.demonstrated} demonstrated, {s.undemonstrated} "
                f"undemonstrated), {s.failed} pairs the roadmaps could not connect, {s.obstacle_free} "
                f"obstacle-free by ground truth. {short} demonstrated commands are at most 70 % of their "
                f"demonstration's length; of {s.detours} demonstrated paths with a loop, retreat or detour, "
                f"{s.detours_shortened} were shortened.",
            f"Thesis (Table 4.1): {len(t41)} commands ({len(t41) - t_und} demonstrated, {t_und} "
            f"undemonstrated), noise removed in {t_yes}, every one obstacle-free ({t_free}/{len(t41)}).", ""]
    bad = [r for r in doc.commands if not r.obstacle_free]
    out += [f"Obstacle-free: {s.obstacle_free}/{s.found} here against {t_free}/{len(t41)} in the thesis "
            f"({md_verdict(not bad and not s.failed)})."]
    if bad:
        out += [" The ones that are not, and why (checked on a dense resampling against the true geometry):", ""]
        out += [f"- P(t) {r.number} in state {r.state} ({md_event(r.incoming)} → {r.outgoing}): "
                f"{r.verdict[4:]}" for r in bad]
        out += ["", "The thesis's demonstrated commands that removed no noise followed their demonstrated "
                    "path, which is obstacle-free by construction; ours are planned on learned C-surfaces, and "
                    "Table 3.3's notes show how little of each surface near the rebates the demonstrations "
                    "cover. The check here is against the true geometry with the oracle's 0.3 mm tolerance; "
                    "the thesis judged its commands on the robot."]
    if doc.command_failures:
        out += ["", "Pairs without a command:", ""] + [f"- {f.reason}" for f in doc.command_failures]
    hf = s.smoothing_high_frequency_ratio_min
    out += ["", "### Figs. 4.8, 4.9 and 4.11 analogs", ""]
    for key, caption in (("fig_4_8", "Fig. 4.8 analog: a demonstrated (noisy) path and the command derived "
                                     f"from it; the thesis's P(t) {thesis.FIG_4_8_COMMAND} kept "
                                     f"{thesis.FIG_4_8_LENGTH_RATIO:.0%} of its "
                                     "demonstration."),
                         ("fig_4_9", "Fig. 4.9 analog: an undemonstrated command, between events no "
                                     "demonstration joined directly."),
                         ("fig_4_11", "Fig. 4.11 analog: F(t): the measured wrench, its projection onto the "
                                      "span of the C-surface gradients, and the smoothed, interpolated command.")):
        if key in figures:
            out += [f"![{caption}]({figures[key].name})", "", caption, ""]
    out += [f"F(t) along the surface: largest tangential share {s.force_tangential_max:.1e} of the magnitude; "
            "smoothing lowers the power above 10 Hz by at least "
            + (f"{hf:.0f}×" if hf is not None else "(no segment long enough)")
            + f" over {s.smoothing_segments} demonstrated segments. The thesis shows the same three curves "
              f"for P(t) {thesis.FIG_4_8_COMMAND} and reports a smooth, continuous F(t) for every command; it gives "
              "no figure.", ""]
    return out


def _chapter_5(doc: LearnResults, figures: dict) -> list[str]:
    out = ["## Chapter 5: strategies and the process monitor", "", "### Fig. 5.1 analog: the selected event paths", ""]
    if "fig_5_1" in figures:
        out += [f"![Fig. 5.1 analog]({figures['fig_5_1'].name})", ""]
    out += _fig_5_1_table(doc)
    out += _paths_compared(doc)
    out += _control_and_routes(doc)
    if doc.process_monitor is not None:
        out += _process_monitor(doc.process_monitor, figures)
    return out


def _fig_5_1_table(doc: LearnResults) -> list[str]:
    """Each preset's (and the control's) events, costs and path, beside the thesis's path."""
    areas = doc.automaton.areas
    rows = []
    for name, p in doc.presets.items():
        rows.append([name, emphasis_of(p.weights), p.events, *[f"{p.costs[a]:.1f}" for a in areas],
                     md_path(p.path), md_path(thesis.FIG_5_1.get(name, [])) or "-"])
    a = doc.avoided
    if a is not None:
        rows.append(["avoided (control)", "n/a", a.events, *[f"{a.costs[k]:.1f}" for k in areas],
                     md_path(a.path), md_path(thesis.TABLE_5_2_AVOIDED_PATH) + " (delayed)"])
    return md_table(["preset", "emphasis", "events", *[f"{x} cost" for x in areas], "path here",
                     "path in the thesis"], rows)


def _paths_compared(doc: LearnResults) -> list[str]:
    """How many distinct paths, beside the thesis's; presets sharing one; how many any weights could
    select; and, with fewer than the thesis's, the states the demonstrated routes share."""
    n, t_n = doc.distinct_paths, thesis.fig_5_1_distinct_paths()
    out = ["", f"{n} distinct paths here, {t_n} in the thesis ({md_verdict(n == t_n)}). "
               "(Time and reliability costs use lengths in mm, as the thesis's did.)"]
    groups: dict[tuple, list[str]] = {}
    for name, p in doc.presets.items():
        groups.setdefault(p.path, []).append(name)
    for path, names in groups.items():
        if len(names) > 1:
            out += [f" {', '.join(names)} select the same path {md_path(path)}: it is the least-cost route of A_D in "
                    f"each of those areas on its own."]
    sel = doc.selectable_paths
    if sel is not None and sel.complete:
        k = len(sel.paths)
        out += [f" Of the {sel.simple_paths} simple paths from the start to the goal in A_D, {k} "
                f"{'is' if k == 1 else 'are'} the least-cost path for some weights (a linear program over the "
                f"weights, per path): no presets could select more than {k} distinct paths on these "
                "demonstrations" + (f", fewer than the thesis's {t_n}." if k < t_n else ".")]
    routes = doc.demonstrated_routes
    if routes and n < t_n:
        out += _shared_states(doc, routes)
    return out


def _shared_states(doc: LearnResults, routes: tuple[DemonstratedRoute, ...]) -> list[str]:
    """The states (other than the start and goal) that all demonstrated routes but one pass through."""
    ends = {doc.automaton.start, doc.automaton.goal}
    counts: dict[int, int] = {}
    for r in routes:
        for st in set(r.path) - ends:
            counts[st] = counts.get(st, 0) + 1
    shared = sorted(st for st, k in counts.items() if k >= len(routes) - 1)
    if not shared:
        return []
    return [f" At least {len(routes) - 1} of the {len(routes)} demonstrated routes (loops cut out) pass "
            f"through state{'s' if len(shared) > 1 else ''} {', '.join(map(str, shared))}, so the routes "
            f"A_D offers differ only in short stretches; the thesis's demonstrator used "
            f"{_number_word(thesis.TABLE_5_1_HEAD_INSERTION_STRATEGIES)} head-insertion strategies that reached "
            "the goal through different states (its Table 5.1)."]


def _number_word(n: int) -> str:
    return {2: "two", 3: "three", 4: "four", 5: "five"}.get(n, str(n))


def _control_and_routes(doc: LearnResults) -> list[str]:
    """Which demonstrated route the control is, and each demonstration's own route with its costs."""
    out = []
    a = doc.avoided
    if a is not None:
        out += ["", f"The control is {md_name(a.demonstration)}'s route, the costliest demonstrated route (under "
                    "even weights) that no preset selected and whose every command can be planned; the thesis ran "
                    f"its delayed path, demonstrated once ({thesis.TABLE_5_2_AVOIDED_DEMONSTRATION}), the same way."]
    routes = doc.demonstrated_routes
    if routes:
        areas = doc.automaton.areas
        out += ["", "Each demonstration's own route, loops cut out:", ""]
        out += md_table(["demonstration", "events", *[f"{x} cost" for x in areas], "route"],
                        [[md_name(r.demonstration), r.events, *[f"{r.costs[k]:.1f}" for k in areas],
                          md_path(r.path)] for r in routes])
    return out


def _process_monitor(pm: ProcessMonitorScores, figures: dict) -> list[str]:
    """The process monitor's held-out scores beside the thesis's monitor, with the baselines."""
    out = ["", "### The process monitor (§5.4.2)", ""]
    if "process_monitor" in figures:
        out += [f"![process monitor]({figures['process_monitor'].name})", ""]
    acc, thesis_acc = pm.sample_accuracy, thesis.PROCESS_MONITOR_ACCURACY
    out += [f"Trained on the demonstrations, scored {pm.protocol}: {acc:.3f} of samples labelled right "
            f"(per demonstration: " + ", ".join(f"{md_name(k)} {v:.3f}" for k, v in pm.per_demo.items()) + "); "
            f"{pm.recognised} of {pm.events} events recognised, {pm.events_within_50ms} within 50 ms. "
            f"The thesis's monitor (an MLP by Hovland and McCarragher) reached "
            f"{thesis_acc:.0%} ({md_verdict(acc >= thesis_acc)})."]
    if pm.oracle_reference_accuracy is not None:
        ref = pm.oracle_reference_accuracy
        out += [f" For reference, the true geometry's contact oracle applied to the same averaged measured "
                f"poses gets {ref:.3f}: with this pose noise, no pose-only monitor reaches "
                f"{thesis_acc:.0%}, and our learned surfaces cost another "
                f"{max(ref - acc, 0):.3f}. The thesis's monitor also read the force in the frequency domain "
                "and only had to tell apart the events on its selected paths."]
    rows = [["deployed (learned C-surfaces, force evidence, filter over A_D)", f"{acc:.3f}",
             f"{pm.recognised}/{pm.events}", pm.events_within_50ms]]
    rows += [["the thesis's MLP (pose and the wrench's spectrum in, one output per state)" if name == "mlp" else
              md_name(name), f"{b.sample_accuracy:.3f}", f"{b.recognised}/{b.events}",
              b.events_within_50ms]
             for name, b in pm.baselines.items()]
    if pm.oracle_reference_accuracy is not None:
        rows.append(["the true geometry's oracle on the same averaged poses (reference)",
                     f"{pm.oracle_reference_accuracy:.3f}", "", ""])
    out += ["", *md_table(["monitor (leave one demonstration out)", "samples right", "events recognised",
                           "within 50 ms"], rows)]
    return out + [""]


# ---------------------------------------------------------------------------------------
# the file
# ---------------------------------------------------------------------------------------

def write_figures(out_dir: Path, doc: dict, evaluations: list[dict], learning=None, task=None) -> dict:
    """Every figure of the report; name → path. ``doc`` and ``evaluations`` as for :func:`render_report`."""
    return _write_figures(out_dir, _learn_results(doc), evaluations_of(evaluations), doc, learning, task)


def _write_figures(out_dir: Path, doc: LearnResults, evaluations: list[EvaluationResults], raw, learning,
                   task) -> dict:
    """:func:`write_figures` of the typed documents; the command figures (with ``learning`` and
    ``task``) read the learn document as the dict ``raw``, as ``pbd-drake learn``'s do."""
    from .report_figures import automaton_figure, monitor_figure, scale_of, success_figure, sweep_figure

    figures: dict[str, Path] = {}
    labels = {int(s): "\n".join(", ".join(x) for x in sets) for s, sets in doc.states.items()}
    figures["fig_3_1"] = automaton_figure(doc.automaton, out_dir / "fig_3_1_automaton.png", labels=labels,
                                          title="Fig. 3.1 analog: A_D with each state's learned constraint labels")
    paths = {name: p.path for name, p in doc.presets.items()}
    if doc.avoided is not None:
        paths["avoided"] = doc.avoided.path
    figures["fig_5_1"] = automaton_figure(doc.automaton, out_dir / "fig_5_1_paths.png", paths=paths,
                                          title="Fig. 5.1 analog: the event paths selected on A_D (dashed: the "
                                                "avoided route, run as a control)")
    if doc.process_monitor is not None:
        figures["process_monitor"] = monitor_figure(doc.process_monitor, out_dir / "process_monitor.png",
                                                    thesis_accuracy=thesis.PROCESS_MONITOR_ACCURACY)
    if evaluations:
        figures["table_5_2"] = success_figure(evaluations, out_dir / "table_5_2_success.png",
                                              thesis=thesis.TABLE_5_2)
    if len({scale_of(e) for e in evaluations}) >= 2:
        figures["sweep"] = sweep_figure(evaluations, out_dir / "perturbation_sweep.png")
    if learning is not None and task is not None and isinstance(raw, Mapping):
        from .command_plots import write_command_plots

        keys = {"fig_4_8_demonstrated": "fig_4_8", "fig_4_9_undemonstrated": "fig_4_9", "fig_4_11_force": "fig_4_11"}
        for p in write_command_plots(task, learning.skill.commands, raw, learning.skill.cspace, out_dir):
            figures[keys[p.stem]] = p
    return figures


def _sources(doc: LearnResults) -> str:
    """Each recording's name and, where the document says, its source (live, simulated, imported)."""
    rows = doc.recordings or [RecordingRow(name=n) for n in doc.demonstrations]
    return ", ".join(md_name(r.name) + (f" ({md_name(r.source)})" if r.source else "") for r in rows)


def render_report(doc: dict, evaluations: list[dict], figures: dict, *, command: str = "") -> str:
    """The Markdown text (figures referenced by file name, next to the report).

    ``doc``: the learn document (a dict, or :class:`.report_documents.LearnResults`);
    ``evaluations``: evaluation documents (dicts, or :class:`.report_evaluations.EvaluationResults`).
    A missing or mistyped field the report reads is an :class:`~pbd_drake.errors.InputError` naming it.
    """
    doc, evaluations = _learn_results(doc), evaluations_of(evaluations)
    t = doc.timings_s
    head = ["# pbd_drake: results beside the thesis", "",
            f"pbd_drake {__version__}, {_dt.date.today().isoformat()}"
            + (f", made by `{command}`" if command else "") + ". "
            f"Learned from {len(doc.demonstrations)} demonstrations ({_sources(doc)}); "
            f"the thesis had {thesis.DEMONSTRATIONS}. Learning took "
            + ", ".join(f"{k} {v:.1f} s" for k, v in t.items()) + ".", "",
            "Ground truth (the geometry file, the recordings' true contacts) is used here only to score. "
            "Each table sets our figures beside the thesis's own; where they differ, the text says so and why.", ""]
    body = (_summary(doc, evaluations) + _chapter_3(doc, figures) + _chapter_4(doc, figures)
            + _chapter_5(doc, figures) + table_5_2(evaluations, figures, doc))
    return "\n".join(head + body) + "\n"


def write_report(out_dir, doc: dict, evaluations: list[dict], *, learning=None, task=None,
                 command: str = "") -> Path:
    """Write ``report.md`` and its figures to ``out_dir``; returns the report's path.

    ``doc`` must carry ground truth (the learn document of recordings with true contacts).
    """
    from ..jsonfile import write_text

    learn, typed = _learn_results(doc), evaluations_of(evaluations)    # before anything is written
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    figures = _write_figures(out_dir, learn, typed, doc, learning, task)
    return write_text(out_dir / REPORT_NAME, render_report(learn, typed, figures, command=command))
