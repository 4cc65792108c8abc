"""``SupportRegistration``: where the supports really are, estimated online from contact.

Beyond the thesis. A skill's C-surfaces are learned where the demonstrations were made; a
fixture placed by hand is a millimetre and half a degree off that. While the process monitor
reports a contact state, the learned C-surfaces of that state's constraints must hold at the
measured pose: each contact with a support is a scalar measurement of that support's planar
displacement ``(Δy, Δz, Δθ)``. An extended Kalman filter per support combines them with a
prior that matches how far off a fixture may be.

The displacement is a rigid motion of the support in the base-board plane about a centre
``c`` taken from the skill alone (:func:`support_centres`): ``q ↦ R(Δθ)(q − c) + c + (Δy, Δz)``.
It maps onto a learned constraint's parameters analytically (:func:`displaced_params`):

- ``*ve`` (moving vertex on a support edge): the edge's normal turns, ``n' = R n``, and its
  offset becomes ``b' = b + n'·(c + t) − n·c``;
- ``*ev`` (support vertex on a moving edge): the vertex moves, ``v' = R (v − c) + c + t``.

Which support a constraint belongs to comes from its learned type (``hev``, ``hve``: the left
support; ``bev``, ``bve``: the right; ``*_left``/``*_right`` say so). Nothing here reads the
true geometry or the drawn perturbation.

A translation moves every learned C-surface exactly, whatever its fit. A rotation does only
where the fit locates the contact: a contact felt over a millimetre or two leaves the vertex
unidentified along the edge it touched (thesis §3.5.3; its ``conditioning`` near 0), and
turning a vertex placed metres off about ``c`` would move its surface by metres. So only
constraints whose conditioning reaches :data:`ROTATION_CONDITIONING` carry the rotation; the
others move with the translation alone, which at their contacts stands for the rotation's
local effect (half a degree turns a point 3 cm from the centre by a quarter of a millimetre).
A support seen only through such constraints keeps its rotation at the prior.

The filter (:class:`RegistrationFilter`) is stateless like the process monitor's classifiers:
a memo of mean and covariance goes in and a new one comes out, kept in the system's state.
Each sample updates with every constraint of the reported state once the state has been
reported for ``settle_s``; a measurement whose innovation is beyond ``gate`` standard
deviations is dropped (a misreported state, or a contact not yet made).

Input ports: ``pose`` (4: ``[y, z, θ, δ]`` [m, m, rad, m], measured), ``contact_state`` (1:
the monitor's state id), and, optionally, ``wrench`` (3: measured ``[Fy, Fz, T]`` [N, N, N m])
and ``path_states`` (2: the state the controller holds the run to be in on its path, and the
next; 0 for none): only samples where the monitor agrees with the controller count, and a
load felt along a contact the next state gains counts as that contact, before the monitor,
whose C-surfaces the displacement has moved, can recognise it; with ``left_wrench`` and
``right_wrench`` (3 each: what each support's own force sensor reads, the spindle's push on
it), a push on a support along a contact it is not yet registered along, in any state; and a
contact counts only while its support's sensor shows its push (:meth:`RegistrationFilter.carried`).
Output ports: ``support_displacement`` (6: ``[Δy, Δz, Δθ]`` of the left support then the right
[m, m, rad]), ``displacement_sigma`` (6: their standard deviations, the same units),
``unregistered_sigma`` (6: those of a support no measurement has been used of yet, zeros for
one that has).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from ..learning.cspace import CSpaceModel
from ..task.contacts import CSurfaceParams, phi, phi_gradient
from ..task.contacts import support_of_type as support_of
from ..configuration import yaml_schema
from . import timed
from .support_contacts import (  # noqa: F401 (importable from here, as before)
    PARALLEL_ANGLE,
    ROTATION_CONDITIONING,
    rotation,
    SUPPORTS,
    carried_loads,
    displaced_params,
    pushes_along,
    rotates,
    support_centres,
)

@yaml_schema
@dataclass
class RegistrationConfig:
    """The filter's prior and gates.

    Attributes
    ----------
    prior_sigma : (3,) [m, m, rad]
        Of each support's ``(Δy, Δz, Δθ)`` before any contact (a fixture placed by hand: a
        millimetre, half a degree).
    pose_sigma : (4,) [m, m, rad, m]
        The measured pose's noise per sample (the rig's sensor).
    model_sigma : float [m]
        Added to each constraint's own fit RMSE: how far a learned C-surface may be off the
        true one where it was not demonstrated.
    settle_s : float [s]
        How long the monitor must have reported a state before its samples count.
    gate : float
        Largest innovation kept, in standard deviations.
    felt_load : float [N]
        Least unexplained load that counts as an expected contact felt (:meth:`RegistrationFilter.felt`).
    felt_angle : float [rad]
        Largest angle between that load and the expected constraint's normal (friction tilts it).
    felt_samples : int
        Samples in a row the load must be felt for.
    support_load : float [N]
        With each support's own force sensor: a constraint with a support counts only while it
        carries at least this load by that sensor (:meth:`RegistrationFilter.carried`: a contact
        pushes on its support along its normal; a monitor that reports one a millimetre short
        of it, in a world moved by as much, or the neighbouring contact instead, must not
        register the support there). 0: no such gate.
    every : int
        The execution cell updates the filter at every ``every``-th sensor sample (2: at 60 Hz,
        which halves its cost; the measurements are noise-limited, so this costs √2 in σ).
    reopen_after : int
        Filter updates in a row in which every measurement of a support, each carried by its
        support's sensor, was gated out before that support's estimate is taken for wrong and
        its covariance reopened to the prior (its mean kept): one misread contact, e.g. the lip
        on the head's side taken for the head's vertex on the rebate bottom, can make the
        estimate confident of a wrong place, and the gate then drops every true contact after
        it. 0: never.
    used_downstream : bool
        The execution cell feeds the estimate to the process monitor and the discrete event
        controller (``False``: it only observes, for comparison).
    uncertainty_downstream : bool
        With ``used_downstream``, the process monitor also takes the standard deviations of
        each support not yet registered (``unregistered_sigma``: the prior's, until a first
        contact with it has been used) and weighs that support's C-surface residuals by them
        (:func:`..learning.process_monitor.effective_sigma`): the first touch of a support is
        then told by the force rather than by a pose a millimetre off. Off by default: under the
        default perturbation it changed which runs fail, not how many
        (docs/guarded-transitions.md); ``False``: the residuals as if the estimate were exact.
    """

    prior_sigma: list[float] = (1.5e-3, 1.5e-3, float(np.radians(0.75)))
    pose_sigma: list[float] = (2.5e-4, 2.5e-4, 2.6e-3, 2.5e-4)
    model_sigma: float = 1e-4
    settle_s: float = 0.1
    gate: float = 4.0
    felt_load: float = 1.0
    felt_angle: float = float(np.radians(35.0))
    felt_samples: int = 6
    support_load: float = 0.3
    every: int = 2
    reopen_after: int = 12
    used_downstream: bool = True
    uncertainty_downstream: bool = False


@dataclass(frozen=True)
class RegistrationMemo:
    """The filter's state: mean (6,), covariance (6, 6), the reported state and since when, counts
    of measurements used and rejected, for how many samples an expected contact has been felt, and
    which supports (left, right) a measurement has been used of."""

    mean: np.ndarray
    cov: np.ndarray
    state: int = -1
    since: float = 0.0
    used: int = 0
    rejected: int = 0
    felt: int = 0
    touched: tuple = (False, False)
    gated: tuple = (0, 0)
    reopened: int = 0

    def __deepcopy__(self, memo) -> RegistrationMemo:
        """Itself: the filter replaces a memo (with new arrays) rather than changes it."""
        return self


#: Standard deviation [m] along an expected contact's normal above which its support's force sensor
#: may tell that the contact is made before the monitor recognises it
#: (:meth:`RegistrationFilter.felt_on_supports`): a third of the prior.
FELT_SIGMA = 5e-4


class RegistrationFilter:
    """The extended Kalman filter over both supports' displacements (see the module docstring).

    Parameters
    ----------
    cspace : CSpaceModel
        The skill's learned C-space (its states' constraints and their parameters).
    config : RegistrationConfig
    """

    def __init__(self, cspace: CSpaceModel, config: RegistrationConfig | None = None):
        self.cspace, self.config = cspace, RegistrationConfig() if config is None else config
        self.centres = support_centres(cspace)
        self._support = {lab: SUPPORTS.index(support_of(c.params.type)) for lab, c in cspace.constraints.items()}
        self._rotates = {lab: rotates(c) for lab, c in cspace.constraints.items()}

    def start(self) -> RegistrationMemo:
        var = np.square(np.asarray(self.config.prior_sigma, dtype=float))
        return RegistrationMemo(np.zeros(6), np.diag(np.concatenate([var, var])))

    def params(self, label: str, mean) -> CSurfaceParams:
        """The learned constraint ``label`` with its support displaced by ``mean`` (6,)."""
        i = self._support[label]
        dy, dz, dth = mean[3 * i:3 * i + 3]
        return displaced_params(self.cspace.constraints[label].params, (dy, dz, dth if self._rotates[label] else 0.0),
                                self.centres[SUPPORTS[i]])

    def shift_at(self, support: str, point, mean) -> np.ndarray:
        """How far ``mean`` (6,) moves ``point`` (2,) [m] of ``support``: ``R(Δθ)(q − c) + c + t − q``."""
        i = SUPPORTS.index(support)
        dy, dz, dth = mean[3 * i:3 * i + 3]
        q, c = np.asarray(point, dtype=float), self.centres[support]
        return rotation(dth) @ (q - c) + c + np.array([dy, dz]) - q

    def displaced(self, mean) -> CSpaceModel:
        """The whole learned C-space with both supports displaced by ``mean`` (6,)."""
        constraints = {lab: replace(c, params=self.params(lab, mean)) for lab, c in self.cspace.constraints.items()}
        return replace(self.cspace, constraints=constraints)

    def update(self, memo: RegistrationMemo, time: float, state: int, x, w=None,
               expected: int | None = None, on_path: int | None = None, support_loads=None) -> RegistrationMemo:
        """The memo after one sample: measured pose ``x`` (4,) while the monitor reports ``state``.

        With ``on_path``, the state the controller holds the run to be in on its path, only
        samples where the monitor agrees with it count: a state the monitor reports for a moment
        (a flicker, a brush the controller lets pass) may hold constraints learned from a few
        samples, and one such moment moved a support by a millimetre in the unperturbed world.
        A state that holds ``on_path``'s constraints and more (a brush) counts as ``on_path``,
        with its constraints only. With ``support_loads``, a state that holds fewer (the free
        state while the controller has felt the contact) counts as ``on_path`` with the
        monitor's constraints, and ``on_path``'s others are expected (with those ``expected``
        gains when it holds ``on_path``'s): each counts once its support's sensor feels it
        (:meth:`felt_on_supports`).

        With the state the controller expects next, ``expected``, a contact felt but not yet
        recognised counts as the expected one, so that a support met early or late is registered
        from its first touch: with ``support_loads`` ``(2, 3)`` (each support's own force sensor,
        ``[Fy, Fz, T]`` the spindle applies on it [N, N, N m]), a load on a support not yet
        registered (:meth:`felt_on_supports`); else, with the spindle's wrench ``w`` (3,), in
        the free state only (:meth:`felt`: in contact, the load the held contacts do not explain
        includes their friction, and reading it as the next contact took 1 of 6 unperturbed runs
        of the time path off the goal).
        """
        labels = list(self.cspace.states.get(int(state), []))
        if on_path is not None and state != on_path:
            if self._brushes(int(state), int(on_path)):
                state, labels = on_path, list(self.cspace.states[on_path])   # one more contact brushing
            elif support_loads is not None and self._brushes(int(on_path), int(state)):
                # the controller holds contacts the monitor does not see (their supports' sensors
                # may show them): the path's state, its missing contacts expected, and the next
                # state's when it holds them (the body met on the rebate's wall instead of its
                # bottom, pushing on it while the monitor, the support not yet registered, sees
                # neither)
                grows = expected is not None and self._brushes(int(expected), int(on_path))
                state, expected = on_path, expected if grows else on_path
        if state != memo.state:
            return replace(memo, state=int(state), since=float(time), felt=0)
        if time - memo.since < self.config.settle_s or (on_path is not None and state != on_path):
            return memo
        felt, probes = memo.felt, []
        if expected is not None and (support_loads is not None or (w is not None and not labels)):
            # probes: felt contacts the estimate already places; they check it, never move it
            check = self.config.reopen_after > 0
            new, probes = (self.felt_split(labels, expected, x, support_loads, memo.mean, memo.cov, probes=check)
                           if support_loads is not None else (self.felt(labels, expected, x, w), []))
            felt = felt + 1 if new else 0
            if felt >= self.config.felt_samples:
                labels += new
                if support_loads is not None and check and new:   # weighed with the new ones held
                    probes = self.felt_on_supports(labels, expected, x, support_loads, memo.mean, memo.cov,
                                                   registered=True)
        if not labels and not probes:
            return replace(memo, felt=felt)
        return self._measure(replace(memo, felt=felt), labels, probes, x, support_loads)

    def _measure(self, memo: RegistrationMemo, labels: list[str], probes: list[str], x,
                 support_loads) -> RegistrationMemo:
        """The memo after the measurements of ``labels`` at pose ``x`` (each kept within the gate,
        and, with ``support_loads``, only while its support's sensor shows its push), with the
        ``probes`` checking the estimate without moving it; a support gated out for
        ``reopen_after`` updates in a row has its covariance reopened."""
        mean, cov = memo.mean.copy(), memo.cov.copy()
        used, rejected, touched = memo.used, memo.rejected, list(memo.touched)
        kept, dropped = [False, False], [False, False]
        x = np.atleast_2d(np.asarray(x, dtype=float))
        pose_var = np.square(np.asarray(self.config.pose_sigma, dtype=float))
        carried = self.carried(labels, x, support_loads) if support_loads is not None else None
        for lab in probes:
            i = self._support[lab]
            residual, H, g = self._linearised(lab, i, mean, x)
            if residual * residual > self.config.gate ** 2 * self._innovation_var(lab, H, g, cov, pose_var):
                dropped[i] = True                  # (one within the gate may be a parallel neighbour's)
        for lab in labels:
            i = self._support[lab]
            if carried is not None and carried[lab] < self.config.support_load:
                continue                           # its support's sensor shows no push along it
            residual, H, g = self._linearised(lab, i, mean, x)
            S = self._innovation_var(lab, H, g, cov, pose_var)
            if residual * residual > self.config.gate ** 2 * S:
                rejected += 1
                dropped[i] = True
                continue
            kept[i] = True
            K = cov @ H / S
            mean = mean - K * residual
            cov = cov - np.outer(K, H @ cov)
            cov = 0.5 * (cov + cov.T)
            used += 1
            touched[i] = True
        gated, reopened = list(memo.gated), memo.reopened
        for i in range(2):
            gated[i] = 0 if kept[i] else gated[i] + dropped[i]
            if self.config.reopen_after > 0 and gated[i] >= self.config.reopen_after:
                cov = self._reopened(cov, i)
                gated[i], reopened = 0, reopened + 1
        return replace(memo, mean=mean, cov=cov, used=used, rejected=rejected, touched=tuple(touched),
                       gated=tuple(gated), reopened=reopened)

    def _innovation_var(self, lab: str, H, g, cov, pose_var) -> float:
        """The innovation's variance [m²] of constraint ``lab``'s measurement: the estimate's,
        the pose noise's through ``g`` (``∂φ/∂x``) and the learned surface's own error."""
        r = float(g @ (pose_var * g)) + (self.cspace.constraints[lab].rmse + self.config.model_sigma) ** 2
        return float(H @ cov @ H) + r

    def _reopened(self, cov, i: int) -> np.ndarray:
        """``cov`` with support ``i``'s block back at the prior and its cross terms nil."""
        cov = cov.copy()
        block = slice(3 * i, 3 * i + 3)
        cov[block, :] = 0.0
        cov[:, block] = 0.0
        cov[block, block] = np.diag(np.square(np.asarray(self.config.prior_sigma, dtype=float)))
        return cov

    def carried(self, labels: list[str], x, loads) -> dict[str, float]:
        """:func:`carried_loads` of the skill's constraints ``labels``."""
        return carried_loads(self.cspace, labels, x, loads, share_parallel=False)

    def _brushes(self, state: int, on_path: int) -> bool:
        """``state``'s learned constraints strictly contain ``on_path``'s: the controller counts
        the process as in ``on_path`` with a contact brushing, and so does the filter, with
        ``on_path``'s constraints alone."""
        held, more = self.cspace.states.get(on_path), self.cspace.states.get(state)
        return held is not None and more is not None and set(held) < set(more)

    def felt(self, labels: list[str], expected: int, x, w) -> list[str]:
        """The expected state's new constraints that a felt, unexplained load points along.

        The supports' reaction on the spindle, ``−(Fy, Fz)``, less what the current state's
        constraints can carry (its least-squares part along their normals), must exceed
        ``felt_load`` and lie within ``felt_angle`` of a new constraint's normal (the direction
        of ``∇φ`` in ``(y, z)``, towards the free side); those constraints are returned.
        """
        ahead = [lab for lab in self.cspace.states.get(int(expected), []) if lab not in labels]
        if not ahead:
            return []
        x = np.atleast_2d(np.asarray(x, dtype=float))
        load = -np.asarray(w, dtype=float)[:2]
        if labels:
            N = np.array([phi_gradient(self.cspace.constraints[lab].params, x)[0][:2] for lab in labels])
            load = load - N.T @ np.linalg.lstsq(N.T, load, rcond=None)[0]
        size = float(np.linalg.norm(load))
        if size < self.config.felt_load:
            return []
        out = []
        for lab in ahead:
            n = phi_gradient(self.cspace.constraints[lab].params, x)[0][:2]
            if n @ load > np.cos(self.config.felt_angle) * size * np.linalg.norm(n):
                out.append(lab)
        return out

    def felt_on_supports(self, labels: list[str], expected: int, x, loads, mean, cov,
                         registered: bool = False) -> list[str]:
        """The expected state's new constraints that their support's own force sensor feels
        before they are registered.

        A new constraint counts when the displacement ``(mean, cov)`` leaves its surface
        uncertain (its standard deviation along the normal above :data:`FELT_SIGMA`: the support
        was not touched, or only along other directions, e.g. a rebate's back wall registers
        its depth and not its height), and its support's reaction on the spindle (the negated
        sensor force), less what the current state's constraints with that support carry (the
        least-squares part along their normals), is at least ``felt_load`` and within
        ``felt_angle`` of the constraint's normal; with such constraints held, it must also be at
        least their load, which bounds the friction they carry across their normals (a
        coefficient under 1: a vertex sliding along a wall drags it sideways with a fraction of
        its push).

        ``registered``: instead, those felt so although the displacement already places their
        surface to within :data:`FELT_SIGMA` (the filter's consistency check, ``reopen_after``).
        Both lists at once: :meth:`felt_split`.
        """
        return self.felt_split(labels, expected, x, loads, mean, cov, probes=registered)[1 if registered else 0]

    def felt_split(self, labels: list[str], expected: int, x, loads, mean, cov,
                   probes: bool = True) -> tuple[list[str], list[str]]:
        """:meth:`felt_on_supports`'s two lists from one pass over the expected constraints: those
        felt and not yet registered along their normal, and (with ``probes``) those felt and
        registered already."""
        ahead = [lab for lab in self.cspace.states.get(int(expected), []) if lab not in labels]
        new, known = [], []
        if not ahead:
            return new, known
        x = np.atleast_2d(np.asarray(x, dtype=float))
        for lab in ahead:
            _, H, _ = self._linearised(lab, self._support[lab], mean, x)
            placed = float(H @ cov @ H) < FELT_SIGMA ** 2    # registered along this contact's normal
            if placed and not probes:
                continue
            if pushes_along(self.cspace, labels, lab, x, loads, self.config.felt_load, self.config.felt_angle):
                (known if placed else new).append(lab)
        return new, known

    def _linearised(self, lab: str, i: int, mean, x):
        """``(φ, ∂φ/∂mean (6,), ∂φ/∂x (4,))`` of constraint ``lab`` (support ``i``) at pose ``x`` (1, 4).

        Moving a support by ``t`` is moving the spindle by ``−t``, for both kinds of contact, so
        a translation needs no new parameters: ``φ(x − t)``, and ``∂φ/∂t = −∂φ/∂(y, z)``. A
        constraint that carries the rotation is displaced in full and differentiated numerically.
        """
        params = self.cspace.constraints[lab].params
        H = np.zeros(6)
        if not self._rotates[lab]:
            xs = x - np.array([mean[3 * i], mean[3 * i + 1], 0.0, 0.0])
            g = phi_gradient(params, xs)[0]
            H[3 * i:3 * i + 2] = -g[:2]
            return float(phi(params, xs)[0]), H, g
        p = self.params(lab, mean)
        residual = float(phi(p, x)[0])
        step = 1e-6
        for j in range(3):
            moved = mean.copy()
            moved[3 * i + j] += step
            H[3 * i + j] = (float(phi(self.params(lab, moved), x)[0]) - residual) / step
        return residual, H, phi_gradient(p, x)[0]


class SupportRegistration(LeafSystem):
    """See the module docstring.

    Parameters
    ----------
    cspace : CSpaceModel
    config : RegistrationConfig
    rate : float [Hz]
        Sample rate (the pose sensor's, 120 Hz).
    """

    def __init__(self, cspace: CSpaceModel, config: RegistrationConfig | None = None, rate: float = 120.0):
        super().__init__()
        self._filter = RegistrationFilter(cspace, config)
        self._pose_port = self.DeclareVectorInputPort(name="pose", size=4)
        self._state_port = self.DeclareVectorInputPort(name="contact_state", size=1)
        self._wrench_port = self.DeclareVectorInputPort(name="wrench", size=3)
        self._left_port = self.DeclareVectorInputPort(name="left_wrench", size=3)
        self._right_port = self.DeclareVectorInputPort(name="right_wrench", size=3)
        self._path_port = self.DeclareVectorInputPort(name="path_states", size=2)
        self._memo_index = self.DeclareAbstractState(AbstractValue.Make(self._filter.start()))
        self.DeclareInitializationUnrestrictedUpdateEvent(self._initialise)
        self.DeclarePeriodicUnrestrictedUpdateEvent(period_sec=1.0 / rate, offset_sec=0.0, update=self._sample)
        self.DeclareVectorOutputPort(name="support_displacement", size=6, calc=self._calc_mean,
                                     prerequisites_of_calc={self.abstract_state_ticket(self._memo_index)})
        self.DeclareVectorOutputPort(name="displacement_sigma", size=6, calc=self._calc_sigma,
                                     prerequisites_of_calc={self.abstract_state_ticket(self._memo_index)})
        self.DeclareVectorOutputPort(name="unregistered_sigma", size=6, calc=self._calc_unregistered_sigma,
                                     prerequisites_of_calc={self.abstract_state_ticket(self._memo_index)})

    @property
    def filter(self) -> RegistrationFilter:
        return self._filter

    def memo(self, context) -> RegistrationMemo:
        """The filter's state in ``context`` (this system's context)."""
        return context.get_abstract_state(self._memo_index).get_value()

    def _initialise(self, context, state):
        state.get_mutable_abstract_state(self._memo_index).set_value(self._filter.start())

    @timed
    def _sample(self, context, state):
        w = self._wrench_port.Eval(context) if self._wrench_port.HasValue(context) else None
        on_path = expected = None
        if self._path_port.HasValue(context):
            on_path, expected = (round(v) for v in self._path_port.Eval(context))
        loads = None
        if self._left_port.HasValue(context) and self._right_port.HasValue(context):
            loads = (self._left_port.Eval(context), self._right_port.Eval(context))
        memo = self._filter.update(self.memo(context), context.get_time(), round(self._state_port.Eval(context)[0]),
                                   self._pose_port.Eval(context), w, expected or None, on_path, loads)
        state.get_mutable_abstract_state(self._memo_index).set_value(memo)

    def _calc_mean(self, context, output: BasicVector):
        output.SetFromVector(self.memo(context).mean)

    def _calc_sigma(self, context, output: BasicVector):
        output.SetFromVector(np.sqrt(np.clip(np.diag(self.memo(context).cov), 0.0, None)))

    def _calc_unregistered_sigma(self, context, output: BasicVector):
        memo = self.memo(context)
        sigma = np.sqrt(np.clip(np.diag(memo.cov), 0.0, None))
        output.SetFromVector(sigma * np.repeat([0.0 if t else 1.0 for t in memo.touched], 3))
