"""The demonstrator's task-level strategies (thesis Table 5.1) as phases of sub-goals.

A demonstration is a head-insertion strategy and a body-insertion strategy, then seating:

========================  ===============================================================
head insertion
``direct-head``           the head goes straight into the left rebate, the spindle tilted so
                          its body end passes in front of the right support
``guided``                the body's back side first finds the right support's front corner
                          and slides along it while the head is steered into the rebate
``delayed``               the head is pressed against the left support's lip and held there,
                          compressed, while the body goes in; only then does it slide into
                          its rebate
body insertion
``direct-body``           pivoting about the head, the body end swings through the gap and
                          drops straight to the base of the right rebate
``push-forward``          the body end is swung past the rebate onto the inner face behind
                          it, then pushed forward along that face until it drops in, guided
                          by the rebate's back wall
``creep-over``            the body end is put down on the front lip and crept over it into
                          the rebate
========================  ===============================================================

Every sub-goal is a configuration ``[y, z, θ, δ]`` built from named features
(:class:`.features.TaskFeatures`) at the time the phase starts, from where the spindle is
then. The phase's ``done`` check is what the person feels and knows of the arm's pose; a
failed check makes the person back out and try the phase again.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .features import TaskFeatures

HEAD_STRATEGIES = ("direct-head", "guided", "delayed")
BODY_STRATEGIES = ("direct-body", "push-forward", "creep-over")


@dataclass
class Waypoint:
    """One sub-goal of the hand.

    Attributes
    ----------
    x : ndarray, shape (4,)
        Desired spindle configuration ``[y, z, θ, δ]``; ``δ`` is the compression the person
        means to hold (they push along the axis as hard as the spring needs).
    duration : float [s]
        Time to move there (minimum-jerk).
    free : bool
        A move in free space: the person may overshoot or detour.
    until_force : float or None [N]
        Stop the move early once a contact force this large is felt.
    gain : float
        Hand stiffness at the end of the move, relative to the full grip (0 = let go).
    push : bool
        Push along the axis against the spring for the compression ``δ`` (False once both
        ends rest on the supports, which then carry the spring).
    """

    x: np.ndarray
    duration: float
    free: bool = False
    until_force: float | None = None
    gain: float = 1.0
    push: bool = True
    note: str = ""


@dataclass
class Phase:
    """A list of waypoints with a success check and a way to back out."""

    name: str
    waypoints: list[Waypoint]
    done: Callable[[np.ndarray], bool] | None = None
    retreat: list[Waypoint] = field(default_factory=list)


# ---------------------------------------------------------------------------------------
# checks (proprioception: where the person's hand tells them the spindle is)
# ---------------------------------------------------------------------------------------

def head_in_rebate(F: TaskFeatures, x) -> bool:
    tip = F.tip_of(x)
    r = F.left
    return r.inward * (tip[1] - r.inner_z) > 0.003 and r.mouth[0] - 0.002 < tip[0] < r.mouth[1] + 0.002


def body_in_rebate(F: TaskFeatures, x) -> bool:
    end = F.end_of(x)
    r = F.right
    return r.inward * (end[1] - r.inner_z) > 0.003 and r.mouth[0] - 0.002 < end[0] < r.mouth[1] + 0.002


def _press_tip(F: TaskFeatures, y: float, into: float = 0.001) -> np.ndarray:
    """A point on the left rebate's bottom at ``y``, pushed ``into`` metres into it."""
    return np.array([y, F.left.bottom_z(y) + F.left.inward * into])


def _hold_tip(F: TaskFeatures, x_now) -> np.ndarray:
    tip = F.tip_of(x_now)
    y = float(np.clip(tip[0], F.left.mouth[0] + F.head_half_width, F.left.mouth[1] - F.head_half_width))
    return _press_tip(F, y)


# ---------------------------------------------------------------------------------------
# head insertion
# ---------------------------------------------------------------------------------------

def start_configuration(F: TaskFeatures, rng: np.random.Generator, tilt: float) -> np.ndarray:
    """Free, in front of the supports, tilted by ``tilt``, head toward the left support."""
    tip = np.array([F.left.front_y - 0.045 + rng.normal(0, 0.004), F.left.inner_z - 0.03 + rng.normal(0, 0.004)])
    return F.from_tip(tip, tilt + rng.normal(0, 0.02), 0.0)


def direct_head(F: TaskFeatures, rng, x_now, attempt: int = 0) -> Phase:
    th = -0.28 + rng.normal(0, 0.015)
    mid = F.left.mouth_mid + rng.normal(0, 0.0008)
    outside = F.from_tip([mid, F.left.inner_z - F.left.inward * 0.008], th, 0.0)
    return Phase("head insertion (direct-head)", [
        Waypoint(outside, 1.6, free=True, note="aim at the left rebate"),
        Waypoint(F.from_tip(_press_tip(F, mid, -0.0015), th, 0.0), 1.0, note="head into the rebate"),
        Waypoint(F.from_tip(_press_tip(F, mid), th, 0.012), 0.8, note="press on the rebate bottom"),
    ], done=lambda x: head_in_rebate(F, x), retreat=[Waypoint(outside, 1.0, note="back out")])


def _backside_through(F: TaskFeatures, tip, point, press: float) -> float:
    """θ with the tip centre at ``tip`` and the body's back side passing ``press`` m into ``point``."""
    from scipy.optimize import brentq

    offset = F.body_half_width - press

    def side(th):  # signed distance of point from the back-side line
        n = np.array([np.cos(th), np.sin(th)])
        return float((np.asarray(point) - np.asarray(tip)) @ n - offset)

    return brentq(side, -0.6, 0.3)


def guided(F: TaskFeatures, rng, x_now, attempt: int = 0) -> Phase:
    corner = np.array([F.right.front_y, F.right.inner_z])  # the right support's front-inner corner
    mid = F.left.mouth_mid + rng.normal(0, 0.0008)
    th0 = -0.22 + rng.normal(0, 0.015)
    s = F.end + 0.045 + rng.normal(0, 0.005)  # where along the body the corner is met

    def touching(gap: float, th: float) -> np.ndarray:  # back side `gap` m in front of the corner
        p = corner - np.array([gap, 0.0]) - np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]]) @ [
            F.body_half_width, s]
        return np.array([p[0], p[1], th, 0.0])

    tip_in = np.array([mid, F.left.inner_z + F.left.inward * 0.004])
    th_slide = _backside_through(F, tip_in, corner, press=0.0015)
    slide = F.from_tip(tip_in, th_slide, 0.0)
    return Phase("head insertion (guided)", [
        Waypoint(touching(0.010, th0), 1.5, free=True, note="toward the right support's front corner"),
        Waypoint(touching(-0.002, th0), 1.2, until_force=0.4, note="feel the corner on the body's side"),
        Waypoint(slide, 2.2, note="slide along the corner, head into the rebate"),
        Waypoint(F.from_tip(_press_tip(F, mid, -0.0015), th_slide - 0.04, 0.0), 0.9, note="head down, off the corner"),
        Waypoint(F.from_tip(_press_tip(F, mid), th_slide - 0.04, 0.012), 0.8, note="press on the rebate bottom"),
    ], done=lambda x: head_in_rebate(F, x), retreat=[Waypoint(touching(0.010, th0), 1.2, note="back out")])


def delayed_hold(F: TaskFeatures, rng, x_now, attempt: int = 0) -> Phase:
    th = -0.20 + rng.normal(0, 0.015)
    y_lip = F.left.mouth[0] - F.head_half_width - 0.003 + rng.normal(0, 0.0007)
    front = F.from_tip([y_lip, F.left.inner_z - F.left.inward * 0.010], th, 0.0)
    on_lip = np.array([y_lip, F.left.inner_z + F.left.inward * 0.001])
    return Phase("head held against the left lip (delayed)", [
        Waypoint(front, 1.6, free=True, note="head toward the left lip"),
        Waypoint(F.from_tip(on_lip, th, 0.008), 1.0, until_force=0.6, note="press the head on the lip"),
        Waypoint(F.from_tip(on_lip, th, 0.033), 1.0, note="compress the head against the lip"),
    ], done=lambda x: x[3] > 0.025, retreat=[Waypoint(front, 1.0, note="back off")])


def end_over_rebate(F: TaskFeatures, x) -> bool:
    """The body end's centre is over the right rebate with both corners clear of its mouth."""
    end = F.end_of(x)
    r = F.right
    return r.mouth[0] + F.body_half_width + 0.0005 < end[0] < r.mouth[1] - F.body_half_width + 0.002


def delayed_swing(F: TaskFeatures, rng, x_now, attempt: int = 0) -> Phase:
    tip = F.tip_of(x_now)
    tip = np.array([tip[0], F.left.inner_z + F.left.inward * 0.001])
    # each retry aims further back: the person pushes harder when the end fell short
    mid = F.right.mouth_mid + 0.002 + 0.003 * attempt + rng.normal(0, 0.0008)
    above = np.array([mid, F.right.inner_z - F.right.inward * 0.004])
    return Phase("swing the body end over its rebate, head held (delayed)", [
        Waypoint(F.from_tip_and_end(tip, above), 2.0, note="swing the body end over its rebate"),
    ], done=lambda x: end_over_rebate(F, x))


def delayed_body(F: TaskFeatures, rng, x_now, attempt: int = 0) -> Phase:
    tip = F.tip_of(x_now)
    tip = np.array([tip[0], F.left.inner_z + F.left.inward * 0.001])
    end = F.end_of(x_now)
    down = np.array([end[0], F.right.bottom_z(end[0]) + F.right.inward * 0.001])
    above = np.array([end[0], F.right.inner_z - F.right.inward * 0.004])
    return Phase("body end into its rebate, head held (delayed)", [
        Waypoint(F.from_tip_and_end(tip, down), 1.2, note="let the body end into its rebate"),
    ], done=lambda x: body_in_rebate(F, x), retreat=[Waypoint(F.from_tip_and_end(tip, above), 1.0)])


def delayed_head(F: TaskFeatures, rng, x_now, attempt: int = 0) -> Phase:
    end = F.end_of(x_now)
    end = np.array([end[0], F.right.bottom_z(end[0]) + F.right.inward * 0.001])
    mid = F.left.mouth_mid + rng.normal(0, 0.0008)
    return Phase("head slides into its rebate (delayed)", [
        Waypoint(F.from_tip_and_end([F.left.mouth[1] + 0.004, F.left.inner_z - F.left.inward * 0.001], end), 2.2,
                 push=False,
                 note="slide the head along the lip until it drops into the rebate"),
        Waypoint(F.from_tip_and_end(_press_tip(F, mid), end), 0.8, push=False, note="head down in its rebate"),
    ], done=lambda x: head_in_rebate(F, x))


# ---------------------------------------------------------------------------------------
# body insertion (the head is in the left rebate)
# ---------------------------------------------------------------------------------------

def _compress(F: TaskFeatures, x_now, rng) -> tuple[np.ndarray, Waypoint]:
    tip = _hold_tip(F, x_now)
    return tip, Waypoint(F.from_tip(tip, x_now[2], 0.026 + rng.normal(0, 0.001)), 1.0,
                         note="compress the head")


def direct_body(F: TaskFeatures, rng, x_now, attempt: int = 0) -> Phase:
    tip, squeeze = _compress(F, x_now, rng)
    mid = F.right.mouth_mid + 0.003 * attempt + rng.normal(0, 0.0008)  # further back after landing short
    above = np.array([mid, F.right.inner_z - F.right.inward * 0.004])
    down = np.array([mid, F.right.bottom_z(mid) + F.right.inward * 0.001])
    swing = F.from_tip(tip, 0.0 + rng.normal(0, 0.01), squeeze.x[3])
    return Phase("body insertion (direct-body)", [
        squeeze,
        Waypoint(swing, 2.0, note="swing the body end through the gap"),
        Waypoint(F.from_tip_and_end(tip, above), 1.0, note="over the rebate"),
        Waypoint(F.from_tip_and_end(tip, down), 1.4, note="straight down to the rebate's base"),
    ], done=lambda x: body_in_rebate(F, x), retreat=[Waypoint(swing, 1.2, note="lift the body end out")])


def _slide_in(F: TaskFeatures, name: str, tip, squeeze: Waypoint, start_y: float, slide_y: float, lift: float,
              press: float, durations, notes) -> Phase:
    """Body end lowered onto a face beside its rebate at ``start_y``, slid along it to ``slide_y``.

    Both push-forward (the face behind the rebate) and creep-over (the lip in front) are this
    move; ``lift`` and ``press`` [m] are how far above and into the face the end is aimed.
    """
    r = F.right
    lifted = np.array([start_y, r.inner_z - r.inward * lift])
    pressed = np.array([start_y, r.inner_z + r.inward * press])
    along = np.array([slide_y, r.inner_z + r.inward * 0.004])
    down = np.array([r.mouth_mid, r.bottom_z(r.mouth_mid) + r.inward * 0.001])
    t_over, t_press, t_slide = durations
    return Phase(name, [
        squeeze,
        Waypoint(F.from_tip_and_end(tip, lifted), t_over, note=notes[0]),
        Waypoint(F.from_tip_and_end(tip, pressed), t_press, until_force=0.5, note=notes[1]),
        Waypoint(F.from_tip_and_end(tip, along), t_slide, note=notes[2]),
        Waypoint(F.from_tip_and_end(tip, down), 1.0, note="onto the rebate's base"),
    ], done=lambda x: body_in_rebate(F, x), retreat=[Waypoint(F.from_tip_and_end(tip, lifted), 1.2)])


def push_forward(F: TaskFeatures, rng, x_now, attempt: int = 0) -> Phase:
    tip, squeeze = _compress(F, x_now, rng)
    behind_y = F.right.mouth[1] + F.body_half_width + 0.004 + rng.normal(0, 0.001)
    # after a try that stuck, the person pushes further forward
    return _slide_in(F, "body insertion (push-forward)", tip, squeeze, behind_y,
                     F.right.mouth_mid - 0.002 - 0.003 * attempt, lift=0.006, press=0.002, durations=(2.2, 0.8, 2.4),
                     notes=("swing the body end past its rebate", "down onto the face behind",
                            "push forward along the face into the rebate"))


def creep_over(F: TaskFeatures, rng, x_now, attempt: int = 0) -> Phase:
    tip, squeeze = _compress(F, x_now, rng)
    lip_y = F.right.mouth[0] - 0.004 + rng.normal(0, 0.0008)
    # after a try that stuck on the lip, the person pushes further over it
    return _slide_in(F, "body insertion (creep-over)", tip, squeeze, lip_y,
                     F.right.mouth_mid + 0.002 + 0.003 * attempt, lift=0.004, press=0.003, durations=(2.0, 0.8, 2.2),
                     notes=("body end over the front lip", "down onto the lip", "creep over the lip into the rebate"))


# ---------------------------------------------------------------------------------------
# seating: both ends against the rebates' inside front edges, then let go
# ---------------------------------------------------------------------------------------

def seat(F: TaskFeatures, rng, x_now, attempt: int = 0) -> Phase:
    tip_now = F.tip_of(x_now)
    pull = rng.uniform(0.005, 0.009) + 0.003 * min(attempt, 3)  # pull harder after each failed seating
    end_y = F.right.mouth[0] + F.body_half_width - pull
    tip_y = F.left.mouth[0] + F.head_half_width - pull
    end = [end_y, F.right.bottom_z(end_y) + F.right.inward * 0.0005]
    tip = _press_tip(F, tip_y, 0.0005)
    x_end = F.from_tip_and_end(_press_tip(F, float(np.clip(tip_now[0], *F.left.mouth)), 0.0005), end)
    x = F.from_tip_and_end(tip, end)
    return Phase("seat against the front edges and let go", [
        Waypoint(x_end, 1.0, push=False, note="pull the body end forward"),
        Waypoint(x, 1.2, push=False, note="pull the head forward"),
        Waypoint(x, 0.4 + rng.uniform(0, 0.3), push=False, note="hold"),
        Waypoint(x, 0.6, gain=0.0, push=False, note="let go"),
        Waypoint(x, 0.8, gain=0.0, push=False, note="hands off"),
    ])


HEAD_PHASES = {
    "direct-head": (direct_head,),
    "guided": (guided,),
    "delayed": (delayed_hold, delayed_swing, delayed_body, delayed_head),
}
BODY_PHASES = {"direct-body": (direct_body,), "push-forward": (push_forward,), "creep-over": (creep_over,)}


def phase_plan(head: str, body: str) -> list[tuple[str, Callable]]:
    """The phases of a demonstration, in order, as ``(part, generator)``.

    ``part`` is ``"head"``, ``"body"`` or ``"seat"``; a generator takes
    ``(features, rng, x_now, attempt)`` and returns a :class:`Phase` (``attempt`` counts
    the retries, so a person can push further after falling short). ``delayed`` inserts the body
    while the head waits on the lip, and the body end then goes straight into its rebate,
    so it pairs only with ``direct-body``.
    """
    if head not in HEAD_PHASES:
        raise ValueError(f"unknown head strategy {head!r} (one of {', '.join(HEAD_STRATEGIES)})")
    if body not in BODY_PHASES:
        raise ValueError(f"unknown body strategy {body!r} (one of {', '.join(BODY_STRATEGIES)})")
    if head == "delayed":
        if body != "direct-body":
            raise ValueError("the delayed strategy inserts the body directly; pair it with direct-body")
        hold, swing, body_in, head_in = HEAD_PHASES[head]
        return [("head", hold), ("body", swing), ("body", body_in), ("head", head_in), ("seat", seat)]
    return [*(("head", g) for g in HEAD_PHASES[head]), *(("body", g) for g in BODY_PHASES[body]), ("seat", seat)]
