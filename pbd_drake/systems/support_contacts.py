"""The supports as a learned skill knows them: which learned constraints touch which support, the
supports' centres, how a support's planar displacement moves a learned C-surface, and what load
each contact carries by its support's own force sensor.

Shared by the online registration (:mod:`.support_registration`) and the discrete event
controller's force evidence (:mod:`.contact_evidence`). Nothing here reads the true geometry.
``loads`` is ``(2, 3)``: each support's sensor ``[Fy, Fz, T]`` [N, N, N m], left then right.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..learning.cspace import CSpaceModel
from ..task.contact_type import ContactType
from ..task.contacts import CSurfaceParams, phi_gradient
from ..task.contacts import support_of_type as support_of
from ..task.geometry import rotation


#: The supports, in the order of the output ports.
SUPPORTS = ("left_support", "right_support")
#: Conditioning (:attr:`..learning.cspace.LearnedConstraint.conditioning`) from which a learned
#: constraint locates its contact well enough to carry a support's rotation.
ROTATION_CONDITIONING = 0.05


def displaced_params(p: CSurfaceParams, displacement, centre) -> CSurfaceParams:
    """``p``'s C-surface with its support moved by ``displacement`` ``(Δy, Δz, Δθ)`` about ``centre`` (2,)."""
    dy, dz, dth = (float(v) for v in displacement)
    R, c, t = rotation(dth), np.asarray(centre, dtype=float), np.array([dy, dz])
    if ContactType.parse(p.type, any_suffix=True).kind == "ve":
        n = np.array([p.e, p.f])
        n2 = R @ n
        return replace(p, e=float(n2[0]), f=float(n2[1]), b=float(p.b + n2 @ (c + t) - n @ c))
    v = R @ (np.array([p.c, p.d]) - c) + c + t
    return replace(p, c=float(v[0]), d=float(v[1]))


def carried_loads(cspace: CSpaceModel, labels, x, loads, share_parallel: bool = True) -> dict[str, float]:
    """Per learned constraint of ``labels``, the load [N] it carries by its support's own sensor:
    that support's reaction on the spindle (the negated sensor force; ``loads`` ``(2, 3)``, the
    left support's ``[Fy, Fz, T]`` then the right's [N, N, N m]) split by least squares along
    the unit normals (``∇φ`` in ``(y, z)`` at the pose ``x`` (4,)) of ``labels``' constraints
    with it. A contact pushes along its normal: one whose share is nil (e.g. a body vertex taken
    for its neighbour on a wall at right angles, or a lip a millimetre short of the head) is not
    the contact being made.

    Constraints whose normals are within :data:`PARALLEL_ANGLE` of each other (e.g. two vertices
    of the head on one rebate bottom) cannot be told apart by the force: they share one normal
    and each is given the load of the pair (a least-squares split of nearly parallel normals
    gives each a thousand newtons of opposite sign)."""
    x = np.atleast_2d(np.asarray(x, dtype=float))
    out = {}
    for i, support in enumerate(SUPPORTS):
        mine = [lab for lab in labels if support_of(cspace.constraints[lab].params.type) == support]
        if not mine:
            continue
        N = np.array([phi_gradient(cspace.constraints[lab].params, x)[0][:2] for lab in mine])
        N = N / np.maximum(np.linalg.norm(N, axis=1, keepdims=True), 1e-12)
        group, shared = [], []                   # each constraint's group; each group's normal
        for n in N:
            k = next((j for j, m in enumerate(shared) if n @ m > np.cos(PARALLEL_ANGLE)), None)
            if k is None:
                k = len(shared)
                shared.append(n)
            group.append(k)
        if not share_parallel:
            shared, group = list(N), list(range(len(N)))
        lam = np.linalg.lstsq(np.array(shared).T, -np.asarray(loads[i], dtype=float)[:2], rcond=None)[0]
        out.update({lab: float(lam[k]) for lab, k in zip(mine, group, strict=True)})
    return out


def pushes_along(cspace: CSpaceModel, held, label: str, x, loads, least: float, angle: float) -> bool:
    """Whether the support of learned constraint ``label`` is pushed along its normal by more than
    the contacts ``held`` with that support explain.

    The support's reaction on the spindle (the negated sensor force; ``loads`` ``(2, 3)`` as
    :func:`carried_loads`'s), less its least-squares part along the normals (``∇φ`` in ``(y, z)``
    at the pose ``x``) of the ``held`` constraints with that support, must be at least ``least``
    [N] and within ``angle`` [rad] of ``label``'s normal; with such constraints held, it must also
    be at least their load, which bounds the friction they carry across their normals (a
    coefficient under 1: a vertex sliding along a wall drags it sideways with a fraction of its
    push)."""
    x = np.atleast_2d(np.asarray(x, dtype=float))
    support = support_of(cspace.constraints[label].params.type)
    i = SUPPORTS.index(support)
    reaction = -np.asarray(loads[i], dtype=float)[:2]
    mine = [k for k in held if support_of(cspace.constraints[k].params.type) == support]
    if mine:
        N = np.array([phi_gradient(cspace.constraints[k].params, x)[0][:2] for k in mine])
        explained = N.T @ np.linalg.lstsq(N.T, reaction, rcond=None)[0]
        reaction = reaction - explained
        least = max(least, float(np.linalg.norm(explained)))
    size = float(np.linalg.norm(reaction))
    n = phi_gradient(cspace.constraints[label].params, x)[0][:2]
    return bool(size >= least and n @ reaction > np.cos(angle) * size * np.linalg.norm(n))


#: Largest angle between two constraints' normals for :func:`carried_loads` to take them as one.
PARALLEL_ANGLE = float(np.radians(10.0))


def rotates(constraint) -> bool:
    """Whether a learned constraint carries its support's rotation (:data:`ROTATION_CONDITIONING`)."""
    return constraint.conditioning >= ROTATION_CONDITIONING


def support_centres(cspace: CSpaceModel) -> dict[str, np.ndarray]:
    """Each support's centre of rotation (2,) [m], from the skill: the mean of its learned
    vertices (``*ev`` constraints that carry the rotation), else the feet of those constraints'
    edge lines from the other support's vertices' mean (a point on the support near where it is
    touched), else the origin (no constraint of it carries the rotation, which then stays at
    the prior whatever the centre)."""
    vertices = {s: [] for s in SUPPORTS}
    lines = {s: [] for s in SUPPORTS}
    for c in cspace.constraints.values():
        if not rotates(c):
            continue
        p, s = c.params, support_of(c.params.type)
        if ContactType.parse(p.type, any_suffix=True).kind == "ev":
            vertices[s].append([p.c, p.d])
        else:
            lines[s].append((np.array([p.e, p.f]), p.b))
    everything = [v for s in SUPPORTS for v in vertices[s]]
    anchor = np.mean(everything, axis=0) if everything else np.zeros(2)
    out = {}
    for s in SUPPORTS:
        if vertices[s]:
            out[s] = np.mean(vertices[s], axis=0)
        elif lines[s]:
            out[s] = np.mean([anchor - (n @ anchor - b) * n for n, b in lines[s]], axis=0)
        else:
            out[s] = anchor
    return out
