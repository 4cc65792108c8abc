"""Chapter 3 end to end: recordings → constraint labels → C-surface fits → a C-space model."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import datasets
from .cspace import CSpaceModel, LearnedConstraint
from .force_regression import ForceRegression, force_aided_fits
from .identification import Identification, demo_triples_from_recording, label_type, merge, number
from .refinement import Decision, RefinementConfig, refine
from .regression import Fit, tls_fit

#: Fewest samples a constraint needs for its own fit.
MIN_FIT_SAMPLES = 5


@dataclass
class CSpaceLearning:
    """Everything Chapter 3 learned, kept for reports.

    Attributes
    ----------
    thesis : Identification
        Labels from the sequences alone (§3.4).
    refined : Identification
        With correspondences settled from pose data (:mod:`.refinement`).
    decisions : list of Decision
    data : dict of str → DataSet
        Of the refined labels.
    fits : dict of str → Fit
        The fits the model holds: force-aided where the force took part (:mod:`.force_regression`).
    model : CSpaceModel
    position_fits : dict of str → Fit
        The position regression's fits alone (§3.5), for the with/without comparison.
    force : ForceRegression or None
        What the force-aided regression found (``None`` when it was not run).
    """

    thesis: Identification
    refined: Identification
    decisions: list[Decision]
    data: dict
    fits: dict[str, Fit]
    model: CSpaceModel
    position_fits: dict[str, Fit] = field(default_factory=dict)
    force: ForceRegression | None = None

    @property
    def state_labels(self) -> dict[int, list[str]]:
        """Every demonstrated state's refined labels, also of states the model leaves out."""
        out: dict[int, list[str]] = {}
        for sets, ids in zip(self.refined.sets(), self.refined.numbered.states, strict=True):
            for labels, state in zip(sets, ids, strict=True):
                out.setdefault(int(state), sorted(labels))
        return out


def pose_noise(recordings) -> np.ndarray:
    """The pose sensor's stated noise ``[σy, σz, σθ, σδ]`` (largest over the recordings)."""
    values = [r.metadata.pose_noise for r in recordings if r.metadata.pose_noise]
    if not values:
        return np.array([2.5e-4, 2.5e-4, 2.6e-3, 2.5e-4])
    return np.max(np.array(values, dtype=float), axis=0)


def learn_cspace(recordings, *, refine_with_poses: bool = True, trim: int = datasets.DEFAULT_TRIM,
                 characteristic_length: float = 0.09,
                 refinement: RefinementConfig | None = None, force_aided: bool = True) -> CSpaceLearning:
    """Learn the partial C-space of thesis Chapter 3 from ``recordings`` alone.

    ``force_aided``: refine the position fits with the contact forces (thesis §6.3.1,
    :mod:`.force_regression`); without it the model holds the position regression's fits.
    """
    recordings = list(recordings)
    refinement = refinement or RefinementConfig()
    numbered = number([demo_triples_from_recording(r) for r in recordings])
    thesis = merge(numbered)
    if refine_with_poses:
        refined, decisions = refine(numbered, recordings, pose_noise(recordings), refinement, trim)
    else:
        refined, decisions = thesis, []
    data = datasets.build(refined, recordings, trim=trim)
    position_fits = {lab: tls_fit(label_type(lab), d.X, d.motions) for lab, d in data.items()
                     if len(d.X) >= MIN_FIT_SAMPLES}
    fits, force = position_fits, None
    if force_aided and position_fits:
        fits, force = force_aided_fits(position_fits, data, recordings, pose_noise(recordings),
                                       rho=characteristic_length)
    states: dict[int, list[str]] = {}
    for sets, ids in zip(refined.sets(), numbered.states, strict=True):
        for s, state in zip(sets, ids, strict=True):
            states.setdefault(state, sorted(s))
    constraints = {
        lab: LearnedConstraint(lab, f.params, f.rmse, f.samples, f.conditioning,
                               sorted({s for _, s in data[lab].states}))
        for lab, f in fits.items()
    }
    # states whose constraints could not all be fitted keep their labels; the model marks them
    model = CSpaceModel(constraints, {s: labs for s, labs in states.items() if all(lab in constraints for lab in labs)},
                        free_state=int(recordings[0].metadata.free_state),
                        goal_state=int(recordings[0].metadata.goal_state),
                        characteristic_length=characteristic_length)
    return CSpaceLearning(thesis, refined, decisions, data, fits, model, position_fits, force)
