"""``ContactEvidence``: what the force sensors say about a contact change the monitor reports.

The discrete event controller (:mod:`.discrete_event_controller`) takes the process monitor's
word for the contact state, unless the forces belie it. These checks are that evidence, as pure
functions of the measured values (beyond the thesis, whose controller took the monitor's word):

- :meth:`felt`: the spindle wrench shows a load where a contact is reported made, none where all
  are reported lost (``contact_load``);
- :meth:`confirmed`: each contact an event gains carries load by its own support's sensor
  (``confirm_load``);
- :meth:`held_by_force`: the contacts a reported state lacks of the current one still push their
  supports (``felt_event_s``): the monitor misses them, the sensors do not;
- :meth:`felt_next`: the contacts the next event makes push their supports, while the monitor
  does not see them yet (``felt_event_s``), or the spindle has stopped on them (for the goal,
  and with ``stall_events`` for any event that makes contacts).

In a world a millimetre off the demonstrated one, the learned monitor reads the pose against
C-surfaces that are that far off: it reports contacts short of where they are made and misses
contacts the sensors plainly feel. ``loads`` is ``(2, 3)``: each support's own sensor,
``[Fy, Fz, T]`` [N, N, N m], left then right; ``pose`` the measured ``[y, z, θ, δ]``.
"""

from __future__ import annotations

import numpy as np

from ..task.contact_type import ContactType
from .controller_config import ControllerConfig
from .support_registration import carried_loads, pushes_along


class ContactEvidence:
    """The force checks of one controller: its states' learned constraint ``sets`` (state →
    frozenset of labels), the learned ``cspace`` (``None``: no check needs it) and its ``config``."""

    def __init__(self, sets: dict, cspace, config: ControllerConfig):
        self.sets, self.cspace, self.config = sets, cspace, config
        self.support_index = {lab: 0 if ContactType.of_label(lab).support == "left_support" else 1
                              for v in sets.values() for lab in v}

    def felt(self, current: int, now: int, wrench) -> bool:
        """With ``contact_load`` and the spindle ``wrench`` (3,) (``None``: not measured): whether it
        bears out a change between the free state (no learned contacts) and a state with contacts.
        Out of the free state, a load of at least ``contact_load`` must show; into it, none may.
        Every other change is the monitor's word."""
        if self.config.contact_load <= 0 or wrench is None:
            return True
        free_now, free_before = not self.sets.get(now), not self.sets.get(current)
        if free_now == free_before or now not in self.sets or current not in self.sets:
            return True
        loaded = float(np.linalg.norm(np.asarray(wrench)[:2])) >= self.config.contact_load
        return loaded if free_before else not loaded

    def confirmed(self, current: int, now: int, pose, loads) -> bool:
        """With ``confirm_load`` and the supports' ``loads`` (``None``: not measured): whether every
        learned constraint ``now`` gains over ``current`` carries at least ``confirm_load`` of its
        support's push, split along the normals of ``now``'s constraints with that support
        (:func:`.support_registration.carried_loads`). The learned monitor reports a contact a
        millimetre short of a support that far off its demonstrated place, where nothing pushes."""
        if self.config.confirm_load <= 0 or self.cspace is None or loads is None:
            return True
        if now == current or now not in self.sets:
            return True
        gained = sorted(self.sets[now] - self.sets.get(current, frozenset()))
        if not gained:
            return True
        carried = carried_loads(self.cspace, sorted(self.sets[now]), pose, loads)
        return all(carried[lab] >= self.config.confirm_load for lab in gained)

    def held_by_force(self, now: int, current: int, pose, loads) -> bool:
        """With ``felt_event_s``: ``now``'s learned constraints are some of ``current``'s (one at
        least), and every one it lacks still pushes its support along its normal beyond what
        ``now``'s contacts with that support explain: the monitor misses a contact the sensors
        feel, e.g. one taken by force (:meth:`felt_next`) before the registration moved its
        C-surface."""
        sets = self.sets
        if (self.config.felt_event_s <= 0 or self.cspace is None or now not in sets or current not in sets
                or not sets[now] or not sets[now] < sets[current] or loads is None):
            return False
        return self.all_push(sets[now], sorted(sets[current] - sets[now]), pose, loads)

    def all_push(self, held, labels, pose, loads) -> bool:
        """Every constraint of ``labels`` pushes its support along its normal by ``felt_load``,
        within ``felt_angle``, beyond what the ``held`` ones with that support explain
        (:func:`.support_registration.pushes_along`)."""
        if not self.loaded(labels, loads):
            return False
        c = self.config
        return all(pushes_along(self.cspace, sorted(held), lab, pose, loads, c.felt_load, c.felt_angle)
                   for lab in labels)

    def loaded(self, labels, loads) -> bool:
        """Every support of ``labels`` reads at least ``felt_load`` (a cheap test before
        :func:`.support_registration.pushes_along`, which asks at least that of part of it)."""
        return all(float(np.hypot(*loads[self.support_index[lab]][:2])) >= self.config.felt_load for lab in labels)

    def felt_next(self, current: int, following: int | None, goal: int, pose, loads, stopped) -> bool:
        """With ``felt_event_s``: whether every contact the event ``current`` → ``following`` makes
        pushes its support along its learned normal (:meth:`all_push`), for an event that makes
        contacts and breaks none; with ``stall_events``, or the spindle stopped on the guarded
        command's way and each new contact carrying ``felt_load`` (:meth:`blocked`: two parallel
        contacts with one support share one push, so :meth:`all_push` cannot show the second).
        For the goal (``following == goal``) only the latter. ``stopped(unknown)`` is asked only
        then; ``unknown`` is its answer for a command that is not guarded (``True`` for the goal's,
        as before, ``False`` for any other)."""
        sets = self.sets
        if (following is None or self.cspace is None or current not in sets or following not in sets
                or not sets[current] < sets[following] or loads is None):
            return False
        gained = sorted(sets[following] - sets[current])
        if following == goal:
            return self.loaded(gained, loads) and self.blocked(current, following, pose, loads, lambda: stopped(True))
        return self.all_push(sets[current], gained, pose, loads) or (
            self.config.stall_events and self.loaded(gained, loads)
            and self.blocked(current, following, pose, loads, lambda: stopped(False)))

    def blocked(self, current: int, goal: int, pose, loads, stopped) -> bool:
        """With ``goal_lag``: ``stopped()`` and each contact the event ``current`` → ``goal`` (the goal,
        or with ``stall_events`` any event that makes contacts) makes carries at least ``felt_load``
        of its support's push along its normal (:func:`.support_registration.carried_loads`)."""
        if self.config.goal_lag <= 0 or not stopped():
            return False
        carried = carried_loads(self.cspace, sorted(self.sets[goal]), pose, loads)
        return all(carried[lab] >= self.config.felt_load for lab in sorted(self.sets[goal] - self.sets[current]))
