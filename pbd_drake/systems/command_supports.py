"""Which supports a command of the skill moves with, and which contacts its event makes.

With the online registration connected (``support_displacement``), the discrete event
controller moves each command with the supports its state touches: by the share of the state's
learned constraints on each support (the free state's commands with the next state's), so that it
keeps its place relative to them. With ``made_shift``, a command whose event makes contacts and
breaks none moves, as it is played out, toward the share of the contacts it makes: its end is
where they are made (e.g. the body's corner down the right rebate's wall while the head, held on
the left support by force, takes that support's move in its spring).

A command is keyed ``(state, incoming, outgoing)``; ``sets`` maps a state to the frozenset of its
learned constraint labels (``CSpaceModel.states``).
"""

from __future__ import annotations

import numpy as np

from ..task.contact_type import ContactType
from ..task.contacts import phi_gradient


def makes_contacts_only(sets: dict, key: tuple) -> bool:
    """The event of command ``key`` makes contacts and breaks none, by the learned constraint
    ``sets`` (never for a state without one)."""
    state, outgoing = key[0], key[2]
    if state not in sets or outgoing not in sets:
        return False
    return sets[state] < sets[outgoing]


def left_share(labels) -> float:
    """The share of ``labels`` (learned constraint labels, not empty) with the left support."""
    return float(np.mean([ContactType.of_label(lab).support == "left_support" for lab in labels]))


class SupportShares:
    """Per state and per command, the share of the left support in how it moves (the right's is
    the rest); ``made``: with ``made_shift``."""

    def __init__(self, sets: dict, keys, made: bool):
        self.state_share = {k: left_share(v) for k, v in sets.items() if v}
        self.made_share = {k: left_share(sets[k[2]] - sets[k[0]]) for k in keys
                           if made and makes_contacts_only(sets, k)}

    def left(self, key: tuple, played) -> float | None:
        """The left support's share for command ``key`` (``None``: its states touch neither);
        ``played()`` (asked only with ``made_shift``) is how much of it is played out, 0 to 1 or
        ``None``."""
        share = self.state_share.get(key[0])
        if share is None and key[2] is not None:
            share = self.state_share.get(key[2])
        if share is None:
            return None
        made = self.made_share.get(key)
        if made is not None:
            u = played()
            if u is not None:
                share += u * (made - share)
        return share


def contact_normals_of(cspace, commands) -> dict:
    """For each command of ``commands`` (a :class:`..learning.command_set.CommandSet`) whose event
    makes contacts and breaks none (by ``cspace``'s learned constraint sets), ``∇φ`` ``(k, 3)`` in
    ``(y, z, θ)`` of the learned constraints it makes, at the command's last point."""
    out = {}
    for key, c in commands.commands.items():
        state, outgoing = key[0], key[2]
        if state not in cspace.states or outgoing not in cspace.states:
            continue
        new = sorted(set(cspace.states[outgoing]) - set(cspace.states[state]))
        if not new or not set(cspace.states[state]) < set(cspace.states[outgoing]):
            continue
        x = np.atleast_2d(c.position.X[-1])
        out[key] = np.array([phi_gradient(cspace.constraints[lab].params, x)[0][:3] for lab in new])
    return out
