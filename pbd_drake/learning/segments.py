"""A state's demonstrated segments for Chapter 4 (thesis §4.3.3, §4.3.5): interior and boundary.

A state's *interior segments* are its own demonstrated spans, smoothed along time and
projected onto its learned C-surface, each end projected onto the boundary it meets; its
*boundary segments* are the spans of its boundary states projected onto theirs.
:func:`trimmed_across` (beyond the thesis) cuts an interior segment's end where the event
there breaks a contact and the last samples already lie across a known boundary.
:mod:`.position_commands` builds its roadmap from them.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .bounded_region import BoundedRegion, boundary_states
from .cspace import CSpaceModel
from .likely_free import projected_near
from .paths import Span
from .state_surface import StateSurface


@dataclass
class Segment:
    """A cleaned demonstrated segment in metric coordinates, with where it came from."""

    span: Span
    X: np.ndarray  # (N, 4) configurations on the surface
    M: np.ndarray  # (N, 4) metric coordinates


def _smooth(X: np.ndarray, window: int) -> np.ndarray:
    if window <= 1 or len(X) < 5:
        return X.copy()
    w = min(window, len(X) if len(X) % 2 else len(X) - 1)
    from scipy.signal import savgol_filter  # here: an execution imports this module, never smooths

    return savgol_filter(X, w, 2, axis=0) if w >= 5 else X.copy()


def interior_segments(surface: StateSurface, spans: list[Span], model: CSpaceModel, window: int) -> list[Segment]:
    """``γ``'s spans, smoothed, projected; each end projected onto the boundary it meets."""
    out = []
    for sp in spans:
        if len(sp.X) == 0:
            continue
        X = surface.project(_smooth(sp.X, window))
        for end, other in ((0, sp.previous), (-1, sp.next)):
            if other is not None and other in model.states and set(model.states[surface.state]) < set(
                    model.states[other]):
                X[end] = StateSurface(model, other).project(X[end])[0]
        out.append(Segment(sp, X, surface.metric(X)))
    return out


def trimmed_across(segment: Segment, region: BoundedRegion, model: CSpaceModel, trees: dict | None = None,
                   radius: float = 0.0) -> Segment:
    """``segment`` without its last points where they lie across a known boundary that neither the
    state nor the next state holds (:meth:`.BoundedRegion.across`; with ``trees``, only within
    ``radius`` of that boundary's data), with its span's samples cut alike, when the event at its
    end breaks a contact (the next state's constraints a strict subset of its own); as it is
    otherwise, or if fewer than two points would remain.

    Only that end: where the event makes a contact the end is the demonstrated approach to it
    (cut, a command stops short of the contact it should make), and a start's point projected
    onto the state it was entered from is what joins the segment to the roadmap (cut, the ways
    in can fall apart). docs/chapter4-commands.md has the cases.

    A demonstration's label changes once the contact is outside the oracle's tolerance, so the
    last samples of a face's visit may already be turning off it, and projected back onto the
    face they are pushed into a support that the demonstrator had turned away from, beyond the
    learned boundary of that support's contact.
    """
    sp = segment.span
    if sp.instant or len(segment.X) < 3:
        return segment
    own = set(model.states[sp.state])
    held = set(model.states.get(sp.next, ())) if sp.next is not None else set()
    if sp.next is None or not held < own:   # only an end where the event breaks a contact is cut
        return segment
    tail = region.across(segment.X, held, trees, radius)
    b = len(segment.X)
    while b > 0 and tail[b - 1]:
        b -= 1
    if b == len(segment.X) or b < 2:
        return segment
    cut = dataclasses.replace(sp, X=sp.X[:b], W=sp.W[:b], t=sp.t[:b])
    return Segment(cut, segment.X[:b], segment.M[:b])


def boundary_segments(model: CSpaceModel, state: int, spans_by_state: dict[int, list[Span]], window: int):
    """Every boundary state's spans projected onto its own C-surface (the points whose
    projection ran off dropped, :func:`projected_near`)."""
    out = []
    for b in boundary_states(model, state):
        surf = StateSurface(model, b)
        for sp in spans_by_state.get(b, []):
            if len(sp.X) < 2:
                continue
            X, near = projected_near(surf, _smooth(sp.X, window))
            if near.sum() >= 2:
                out.append(Segment(sp, X[near], surf.metric(X[near])))
    return out
