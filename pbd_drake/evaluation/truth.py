"""Which true contact each constraint label stands for (scoring only; uses ground truth).

The simulated recordings carry ``truth_contact``: the vertex–edge pair behind each triple.
Replaying the numbering's own decisions with it says which true contact every numbering
label refers to; a renumbering's fresh labels take the remaining true contacts of their type
in canonical order (they are interchangeable).
"""

from __future__ import annotations

from ..learning.identification import Identification


def label_truth(identification: Identification, recordings) -> dict[str, set[str]]:
    """Numbering label → the set of true contacts it was ever used for (one, if sound)."""
    numbered = identification.numbered
    out: dict[str, set[str]] = {}
    for p, rec in enumerate(recordings):
        if rec.truth_contacts is None:
            raise ValueError(f"{rec.metadata.name} has no ground truth")
        current: dict[str, str] = {}  # label -> true contact
        true_set: set[str] = set()
        renum = {(rn.step): rn for rn in numbered.renumberings if rn.demo == p}
        for r, (gl, truth) in enumerate(zip(rec.triple_gl, rec.truth_contacts, strict=True), start=1):
            truth = str(truth)
            if gl > 0:
                true_set.add(truth)
                label = numbered.gained[(p, r)]
                current[label] = truth
            else:
                true_set.discard(truth)
                if r in renum:
                    rn = renum[r]
                    for old in rn.old:
                        current.pop(old, None)
                    remaining = sorted(t for t in true_set if t not in current.values()
                                       and _same_type(rec, t, rn.type))
                    # the fresh labels take the type's remaining true constraints in order; where the
                    # truth holds more or fewer of them than the PM's counts, the surplus stays unpaired
                    for label, t in zip(rn.new, remaining, strict=False):
                        current[label] = t
                else:
                    for label, t in list(current.items()):
                        if t == truth:
                            del current[label]
            for label, t in current.items():
                out.setdefault(label, set()).add(t)
    return out


def _same_type(rec, truth: str, ctype: str) -> bool:
    """Whether true contact ``truth`` has type ``ctype`` (from the recording's own triples)."""
    for c, t in zip(rec.truth_contacts, rec.triple_types, strict=True):
        if str(c) == truth:
            return str(t) == ctype
    return False


def score(identification: Identification, recordings) -> dict:
    """Soundness and consistency (thesis Table 3.2) of an identification.

    Returns ``sound`` (no merged label stands for two true contacts), ``true_constraints``,
    ``consistent`` (true contacts with exactly one merged label) and the tables
    ``truth_labels`` (true contact → merged labels) and ``label_truths``.
    """
    per_label = label_truth(identification, recordings)
    merged: dict[str, set[str]] = {}
    truth_labels: dict[str, set[str]] = {}
    for label, truths in per_label.items():
        m = identification.canonical[label]
        merged.setdefault(m, set()).update(truths)
        for t in truths:
            truth_labels.setdefault(t, set()).add(m)
    sound = all(len(t) == 1 for t in merged.values())
    return {
        "sound": sound,
        "true_constraints": len(truth_labels),
        "consistent": sum(1 for labels in truth_labels.values() if len(labels) == 1),
        "truth_labels": {t: sorted(v) for t, v in sorted(truth_labels.items())},
        "label_truths": {m: sorted(v) for m, v in sorted(merged.items())},
    }
