"""Chapter 3 scored against ground truth: the analogs of Fig. 3.1 and Tables 3.2 and 3.3.

Uses the recordings' ``truth_contact`` and the task geometry's true C-surfaces; learning
itself never sees either.
"""

from __future__ import annotations

import numpy as np

from ..learning.partial_cspace import CSpaceLearning, pose_noise
from ..learning.refinement import why_apart
from ..learning.regression import expected_noise
from ..task.contacts import true_parameters
from .coverage import COMPARABLE, coverage
from .truth import score

#: Acceptance bounds for a constraint whose data cover its surface (issue: Chapter 3).
NORMAL_TOLERANCE = 0.02
VERTEX_OFFSET_TOLERANCE = 0.002

#: Below this, the data's θ range does not separate a constraint's vertex from its offset.
MIN_CONDITIONING = 1e-3


def _truth_of(learning_ident, recordings) -> dict[str, list[str]]:
    return score(learning_ident, recordings)["label_truths"]


def cspace_report(learning: CSpaceLearning, recordings, task) -> dict:
    """Identification and regression results beside the truth (JSON-ready)."""
    thesis = score(learning.thesis, recordings)
    refined = score(learning.refined, recordings)
    truths = sorted(set(thesis["truth_labels"]) | set(refined["truth_labels"]))
    table_3_2 = [{"true_constraint": t, "type": task.oracle.type_of(t),
                  "thesis_labels": thesis["truth_labels"].get(t, []),
                  "refined_labels": refined["truth_labels"].get(t, [])} for t in truths]
    sigma = pose_noise(recordings)
    split = [(row, sorted(row["refined_labels"])) for row in table_3_2 if len(row["refined_labels"]) > 1]
    pairs = [(a, b) for _, labels in split for i, a in enumerate(labels) for b in labels[i + 1:]]
    reasons = (why_apart(learning.refined, recordings, sigma, pairs, data=learning.data, fits=learning.fits)
               if pairs else {})
    for row, labels in split:
        row["apart"] = [{"a": a, "b": b, "why": reasons[(a, b)]}
                        for i, a in enumerate(labels) for b in labels[i + 1:]]
    label_truths = refined["label_truths"]
    constraints = []
    for label, fit in sorted(learning.fits.items()):
        row = {"label": label, "type": fit.params.type, "params": fit.params.as_dict(), "rmse": fit.rmse,
               "samples": fit.samples, "conditioning": fit.conditioning,
               "states": sorted({f"{d}:{s}" for d, s in learning.data[label].states}),
               "noise_rmse": expected_noise(fit.params, learning.data[label].X, sigma)}
        truth = label_truths.get(label, [])
        row["true_constraint"] = truth[0] if len(truth) == 1 else truth
        if len(truth) == 1:
            tp = true_parameters(task.geometry, task.oracle.by_label[truth[0]])
            p = fit.params
            row["true_params"] = tp.as_dict()
            row["normal_error"] = float(np.hypot(p.e - tp.e, p.f - tp.f))
            row["vertex_error"] = float(np.hypot(p.c - tp.c, p.d - tp.d))
            row["offset_error"] = float(abs(p.b - tp.b))
            p0 = learning.position_fits.get(label, fit).params   # the position regression alone
            row["normal_error_position_only"] = float(np.hypot(p0.e - tp.e, p0.f - tp.f))
            row["vertex_error_position_only"] = float(np.hypot(p0.c - tp.c, p0.d - tp.d))
        if learning.force is not None and label in learning.force.constraints:
            fa = learning.force.constraints[label]
            row["force_samples"] = fa.force_samples
            row["sign_flipped_by_force"] = fa.sign_flipped
        enough_range = fit.conditioning >= MIN_CONDITIONING
        row["enough_range"] = bool(enough_range)
        notes = []
        row["rmse_ok"] = bool(fit.rmse <= 2 * row["noise_rmse"])
        if len(truth) == 1:
            data = learning.data[label]
            X = np.array([(recordings[i].true_pose if recordings[i].true_pose is not None else recordings[i].pose)[j]
                          for i, j in data.source]) if len(data.source) else np.zeros((0, 4))
            cov = coverage(task.geometry, task.oracle.by_label[truth[0]], task.oracle, X)
            row["coverage"] = cov.as_dict()
            row["normal_ok"] = bool(row["normal_error"] <= NORMAL_TOLERANCE)
            row["vertex_offset_ok"] = bool(row["vertex_error"] <= VERTEX_OFFSET_TOLERANCE
                                           and row["offset_error"] <= VERTEX_OFFSET_TOLERANCE)
            mm = 1e3
            if not cov.known:
                notes.append("its true surface has no extent on the sampling grid (a vertex meeting a corner)")
            elif not cov.comparable:
                notes.append(f"data cover {cov.u_span * mm:.1f} of the {cov.u_extent * mm:.1f} mm the contact can "
                             f"travel along its edge and {cov.theta_span:.2f} of its {cov.theta_extent:.2f} rad "
                             f"in θ (a comparable range is {COMPARABLE:.0%} of both): too little range to fix the "
                             "surface (thesis §3.5.3)")
        elif not enough_range:
            notes.append("too little range in θ to separate vertex from offset (thesis §3.5.3)")
        if not row["rmse_ok"]:
            notes.append("RMSE above twice the pose noise's effect on φ")
        if fit.sign_from == 0:
            notes.append("no gain or loss to fix the normal's sign: the fit's guess")
        row["note"] = "; ".join(notes)
        constraints.append(row)
    states = {int(s): [sorted(v) for v in sets] for s, sets in sorted(learning.refined.state_sets().items())}
    scored = [c for c in constraints if "coverage" in c]
    covered = [c for c in scored if c["coverage"]["comparable"]]
    regression = {
        "constraints": len(constraints),
        "comparable_range": len(covered),
        "comparable_range_meeting_bounds": sum(c["normal_ok"] and c["vertex_offset_ok"] for c in covered),
        "normal_within_tolerance": sum(c["normal_ok"] for c in scored),
        "normal_within_tolerance_position_only": sum(c["normal_error_position_only"] <= NORMAL_TOLERANCE
                                                     for c in scored),
        "normals_worse_with_force": sum(c["normal_error"] > c["normal_error_position_only"] + 0.01 for c in scored),
        "force_aided_labels": sum(c.get("force_samples", 0) > 0 for c in constraints),
        "friction": learning.force.friction if learning.force is not None else None,
        "rmse_within_twice_noise": sum(c["rmse_ok"] for c in constraints),
        "normal_tolerance": NORMAL_TOLERANCE, "vertex_offset_tolerance_m": VERTEX_OFFSET_TOLERANCE,
        "comparable_fraction": COMPARABLE,
    }
    return {
        "identification": {
            "sound": bool(thesis["sound"] and refined["sound"]),
            "sound_thesis": bool(thesis["sound"]), "sound_refined": bool(refined["sound"]),
            "true_constraints": refined["true_constraints"],
            "consistent_thesis": thesis["consistent"], "consistent_refined": refined["consistent"],
            "labels_thesis": len(learning.thesis.constraints()), "labels_refined": len(learning.refined.constraints()),
            "table_3_2": table_3_2,
            "refinements": [{"a": d.a, "b": d.b, "reason": d.reason, "normal_angle": d.normal_angle,
                             "cross_rmse": d.cross_rmse, "bias": d.bias, "near": d.near, "noise": d.noise}
                            for d in learning.decisions],
        },
        "states": {str(k): v for k, v in states.items()},
        "constraints": constraints,
        "regression": regression,
    }


def format_report(report: dict) -> str:
    """The report as text: Fig. 3.1, Table 3.2 and Table 3.3 analogs."""
    mm = 1e3
    out = ["Fig. 3.1 analog: each demonstrated state's constraint set (refined labels)"]
    for state, sets in report["states"].items():
        out.append(f"  {state:>10}  " + " | ".join("{" + ", ".join(s) + "}" for s in sets))
    i = report["identification"]
    out += ["", f"Table 3.2 analog: {i['true_constraints']} true constraints; identified consistently: "
                f"{i['consistent_thesis']} from the sequences alone (thesis), {i['consistent_refined']} refined "
                f"with pose data; every label sound: {'yes' if i['sound'] else 'NO'}",
            "  true      type   thesis labels                 refined labels"]
    for row in i["table_3_2"]:
        out.append(f"  {row['true_constraint']:<9} {row['type']:<6} {', '.join(row['thesis_labels']):<29} "
                   f"{', '.join(row['refined_labels'])}")
    split = [row for row in i["table_3_2"] if row.get("apart")]
    if split:
        out += ["", "  Why the refined step kept apart labels that the truth says are one constraint (pose evidence):"]
        for row in split:
            for p in row["apart"]:
                out.append(f"  {row['true_constraint']:<9} {p['a']} / {p['b']}: {p['why']}")
    out += ["", "Table 3.3 analog: estimated (upper) and true (lower) parameters [mm]; RMSE vs the pose noise's effect",
            "  label    true       b        c        d        e       f      RMSE  noise  samples  note"]
    for c in report["constraints"]:
        p = c["params"]
        out.append(f"  {c['label']:<8} {str(c['true_constraint']):<8} {p['b'] * mm:8.2f} {p['c'] * mm:8.2f} "
                   f"{p['d'] * mm:8.2f} {p['e']:7.3f} {p['f']:7.3f} {c['rmse'] * mm:6.3f} {c['noise_rmse'] * mm:6.3f}"
                   f" {c['samples']:7d}  {c['note']}")
        if "true_params" in c:
            t = c["true_params"]
            cov = c["coverage"]
            out.append(f"  {'':<17} {t['b'] * mm:8.2f} {t['c'] * mm:8.2f} {t['d'] * mm:8.2f} {t['e']:7.3f} "
                       f"{t['f']:7.3f}  covers {cov['u_span'] * mm:.1f}/{cov['u_extent'] * mm:.1f} mm along the "
                       f"edge, {cov['theta_span']:.2f}/{cov['theta_extent']:.2f} rad")
    g = report["regression"]
    out += ["", f"  {g['comparable_range']} of {g['constraints']} constraints have data over a range comparable to "
                f"their surface's extent (at least {g['comparable_fraction']:.0%} along the edge and in θ); "
                f"{g['comparable_range_meeting_bounds']} of those meet |Δn| <= {g['normal_tolerance']} and "
                f"vertex/offset within {g['vertex_offset_tolerance_m'] * mm:.0f} mm.",
            f"  Over all constraints: |Δn| <= {g['normal_tolerance']} for {g['normal_within_tolerance']}; RMSE within "
            f"twice the pose noise's effect on φ for {g['rmse_within_twice_noise']} of {g['constraints']}."]
    if g.get("friction") is not None:
        out += ["", "Force-aided regression (thesis §6.3.1): |Δn| without force -> with force, for the labels "
                    "the force took part in (loaded samples felt alone)"]
        for c in report["constraints"]:
            if c.get("force_samples") and "normal_error" in c:
                out.append(f"  {c['label']:<10} {c['normal_error_position_only']:.3f} -> {c['normal_error']:.3f}   "
                           f"vertex {c['vertex_error_position_only'] * mm:.1f} -> {c['vertex_error'] * mm:.1f} mm   "
                           f"{c['force_samples']} samples"
                           + ("; sign turned by the force" if c.get("sign_flipped_by_force") else ""))
        out.append(f"  |Δn| <= {g['normal_tolerance']}: {g['normal_within_tolerance_position_only']} without force, "
                   f"{g['normal_within_tolerance']} with; worse by more than 0.01 with force: "
                   f"{g['normals_worse_with_force']}; friction coefficient estimated from sliding samples: "
                   f"{g['friction']:.2f}")
    return "\n".join(out)
