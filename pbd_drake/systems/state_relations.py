"""``StateRelations``: how a state the monitor reports stands to the path's states, by their learned
constraint sets (the discrete event controller's brushes, partial events and alternates).

The controller (:mod:`.discrete_event_controller`) compares the states the process monitor
reports with the states of its path through the learned constraint labels of each
(``CSpaceModel.states``): a state whose set strictly contains another's holds that state's
contacts and one more (a brush, or an event made together with a brush), one whose set is part
of the next state's has made part of the next event, and an off-path state for which the skill
holds a command toward the path's next state can take a state's place (another demonstrated
route).
"""

from __future__ import annotations

from .controller_config import ControllerConfig
from .controller_state import Progress


class StateSets(dict):
    """State → frozenset of learned constraint labels: the skill's states (``sets``,
    ``CSpaceModel.states``) and, with ``decode`` (state → frozenset, or ``None`` for a state it
    cannot name), the states the skill never learned that the monitor reports in its words (the
    oracle monitor's, :meth:`.skill_vocabulary.SkillVocabulary.decode`). ``in``, ``get`` and
    indexing ask ``decode`` for a state not among ``sets`` (and keep its answer)."""

    def __init__(self, sets: dict | None = None, decode=None):
        super().__init__({int(k): frozenset(v) for k, v in (sets or {}).items()})
        self.decode = decode

    def __missing__(self, state):
        value = None if self.decode is None else self.decode(int(state))
        if value is None:
            raise KeyError(state)
        self[state] = value = frozenset(value)
        return value

    def __contains__(self, state) -> bool:
        return self.get(state) is not None

    def get(self, state, default=None):
        try:
            return self[state]
        except KeyError:
            return default


class StateRelations:
    """The relations of one controller: its states' learned constraint ``sets`` (state → frozenset
    of labels) and its ``config`` (``alternates``, ``max_replans``, ``confirm_load``)."""

    def __init__(self, sets: dict, config: ControllerConfig):
        self.sets, self.config = sets, config

    def alternate(self, table: dict, path, p: Progress, now: int) -> int | None:
        """With ``alternates``: the index on ``path`` whose state the off-path state ``now`` can
        stand in for, or ``None``. ``now`` stands in for the current state when the skill holds
        a command of ``now`` entered from the previous state toward the next (e.g. on the way
        5 → 1203 → 36634, the body's vertex on the right rebate's wall, 916, instead of on its
        bottom, 1203: the command 916 → 36634 of another demonstrated route), and for the next
        state when it holds one of ``now`` entered from the current state toward the state
        after the next. Its command then plays toward the same state as the one it replaces.
        A state the monitor reports with a contact not felt never gets here (``confirm_load``)."""
        c = self.config
        if not c.alternates or p.alternates >= c.max_replans or now in path or not self.sets.get(now):
            return None
        w = p.index
        after = [(w, (now, path[w - 1] if w > 0 else None, path[w + 1]))] if w + 1 < len(path) else []
        if w + 2 < len(path):
            after.append((w + 1, (now, path[w], path[w + 2])))
        return next((slot for slot, key in after if key in table), None)

    def partial(self, now: int, current: int, following: int | None) -> bool:
        """``now``'s learned constraints are some of ``following``'s, one at least that ``current``
        lacks: part of the next event made, a contact of the current state left on the way (e.g.
        the body's front corner on the right rebate's wall a moment before its back corner is
        seen still on the rebate bottom). The process counts as in ``current``, the command plays
        on; only with ``confirm_load`` (the new contact felt on its support's sensor)."""
        sets = self.sets
        if self.config.confirm_load <= 0 or following is None or now not in sets or following not in sets:
            return False
        mine = sets[now]
        return bool(mine) and mine < sets[following] and not mine <= sets.get(current, frozenset())

    def contains(self, now: int, state: int | None, path) -> bool:
        """``now``'s learned constraints strictly contain ``state``'s (never for the goal)."""
        sets = self.sets
        if state is None or state == path[-1] or now not in sets or state not in sets:
            return False
        return bool(sets[state]) and sets[state] < sets[now]
