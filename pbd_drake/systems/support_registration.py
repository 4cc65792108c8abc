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

The filter (:class:`RegistrationFilter`) is stateless like the process monitor's classifiers:
a memo of mean and covariance goes in and a new one comes out, kept in the system's state.
Each sample updates with every constraint of the reported state once the state has been
reported for ``settle_s``; a measurement whose innovation is beyond ``gate`` standard
deviations is dropped (a misreported state, or a contact not yet made).

Input ports: ``pose`` (4: ``[y, z, θ, δ]`` [m, m, rad, m], measured), ``contact_state`` (1:
the monitor's state id). Output ports: ``support_displacement`` (6: ``[Δy, Δz, Δθ]`` of the
left support then the right [m, m, rad]), ``displacement_sigma`` (6: their standard
deviations, the same units).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from ..learning.cspace import CSpaceModel
from ..task.contacts import CSurfaceParams, phi, phi_gradient
from . import timed

#: The supports, in the order of the output ports.
SUPPORTS = ("left_support", "right_support")


def support_of(ctype: str) -> str:
    """The support of a constraint type (``hve`` → ``left_support``, ``bve_left`` → ``left_support``)."""
    if ctype.endswith("_left"):
        return "left_support"
    if ctype.endswith("_right"):
        return "right_support"
    return "left_support" if ctype.startswith("h") else "right_support"


def _rotation(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s], [s, c]])


def displaced_params(p: CSurfaceParams, displacement, centre) -> CSurfaceParams:
    """``p``'s C-surface with its support moved by ``displacement`` ``(Δy, Δz, Δθ)`` about ``centre`` (2,)."""
    dy, dz, dth = (float(v) for v in displacement)
    R, c, t = _rotation(dth), np.asarray(centre, dtype=float), np.array([dy, dz])
    if p.type[1:3] == "ve":
        n = np.array([p.e, p.f])
        n2 = R @ n
        return replace(p, e=float(n2[0]), f=float(n2[1]), b=float(p.b + n2 @ (c + t) - n @ c))
    v = R @ (np.array([p.c, p.d]) - c) + c + t
    return replace(p, c=float(v[0]), d=float(v[1]))


def support_centres(cspace: CSpaceModel) -> dict[str, np.ndarray]:
    """Each support's centre of rotation (2,) [m], from the skill: the mean of its learned
    vertices (``*ev`` constraints), else of the feet of its learned edge lines from the other
    support's vertices' mean (a point on the support near where it is touched)."""
    vertices = {s: [] for s in SUPPORTS}
    lines = {s: [] for s in SUPPORTS}
    for c in cspace.constraints.values():
        p, s = c.params, support_of(c.params.type)
        if p.type[1:3] == "ev":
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


@dataclass(frozen=True)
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
    """

    prior_sigma: tuple[float, float, float] = (1.5e-3, 1.5e-3, float(np.radians(0.75)))
    pose_sigma: tuple[float, float, float, float] = (2.5e-4, 2.5e-4, 2.6e-3, 2.5e-4)
    model_sigma: float = 1e-4
    settle_s: float = 0.1
    gate: float = 4.0


@dataclass(frozen=True)
class RegistrationMemo:
    """The filter's state: mean (6,), covariance (6, 6), the reported state and since when, counts."""

    mean: np.ndarray
    cov: np.ndarray
    state: int = -1
    since: float = 0.0
    used: int = 0
    rejected: int = 0


class RegistrationFilter:
    """The extended Kalman filter over both supports' displacements (see the module docstring).

    Parameters
    ----------
    cspace : CSpaceModel
        The skill's learned C-space (its states' constraints and their parameters).
    config : RegistrationConfig
    """

    def __init__(self, cspace: CSpaceModel, config: RegistrationConfig = RegistrationConfig()):
        self.cspace, self.config = cspace, config
        self.centres = support_centres(cspace)
        self._support = {lab: SUPPORTS.index(support_of(c.params.type)) for lab, c in cspace.constraints.items()}

    def start(self) -> RegistrationMemo:
        var = np.square(np.asarray(self.config.prior_sigma, dtype=float))
        return RegistrationMemo(np.zeros(6), np.diag(np.concatenate([var, var])))

    def params(self, label: str, mean) -> CSurfaceParams:
        """The learned constraint ``label`` with its support displaced by ``mean`` (6,)."""
        i = self._support[label]
        return displaced_params(self.cspace.constraints[label].params, mean[3 * i:3 * i + 3],
                                self.centres[SUPPORTS[i]])

    def displaced(self, mean) -> CSpaceModel:
        """The whole learned C-space with both supports displaced by ``mean`` (6,)."""
        constraints = {lab: replace(c, params=self.params(lab, mean)) for lab, c in self.cspace.constraints.items()}
        return replace(self.cspace, constraints=constraints)

    def update(self, memo: RegistrationMemo, time: float, state: int, x) -> RegistrationMemo:
        """The memo after one sample: measured pose ``x`` (4,) while the monitor reports ``state``."""
        if state != memo.state:
            return replace(memo, state=int(state), since=float(time))
        labels = self.cspace.states.get(int(state), [])
        if not labels or time - memo.since < self.config.settle_s:
            return memo
        mean, cov = memo.mean.copy(), memo.cov.copy()
        used, rejected = memo.used, memo.rejected
        x = np.atleast_2d(np.asarray(x, dtype=float))
        pose_var = np.square(np.asarray(self.config.pose_sigma, dtype=float))
        h = 1e-6
        for lab in labels:
            i = self._support[lab]
            p = self.params(lab, mean)
            residual = float(phi(p, x)[0])
            H = np.zeros(6)
            for j in range(3):
                step = mean.copy()
                step[3 * i + j] += h
                H[3 * i + j] = (float(phi(self.params(lab, step), x)[0]) - residual) / h
            g = phi_gradient(p, x)[0]
            r = float(g @ (pose_var * g)) + (self.cspace.constraints[lab].rmse + self.config.model_sigma) ** 2
            S = float(H @ cov @ H) + r
            if residual * residual > self.config.gate ** 2 * S:
                rejected += 1
                continue
            K = cov @ H / S
            mean = mean - K * residual
            cov = cov - np.outer(K, H @ cov)
            cov = 0.5 * (cov + cov.T)
            used += 1
        return replace(memo, mean=mean, cov=cov, used=used, rejected=rejected)


class SupportRegistration(LeafSystem):
    """See the module docstring.

    Parameters
    ----------
    cspace : CSpaceModel
    config : RegistrationConfig
    rate : float [Hz]
        Sample rate (the pose sensor's, 120 Hz).
    """

    def __init__(self, cspace: CSpaceModel, config: RegistrationConfig = RegistrationConfig(), rate: float = 120.0):
        super().__init__()
        self._filter = RegistrationFilter(cspace, config)
        self._pose_port = self.DeclareVectorInputPort(name="pose", size=4)
        self._state_port = self.DeclareVectorInputPort(name="contact_state", size=1)
        self._memo_index = self.DeclareAbstractState(AbstractValue.Make(self._filter.start()))
        self.DeclareInitializationUnrestrictedUpdateEvent(self._initialise)
        self.DeclarePeriodicUnrestrictedUpdateEvent(period_sec=1.0 / rate, offset_sec=0.0, update=self._sample)
        self.DeclareVectorOutputPort(name="support_displacement", size=6, calc=self._calc_mean,
                                     prerequisites_of_calc={self.abstract_state_ticket(self._memo_index)})
        self.DeclareVectorOutputPort(name="displacement_sigma", size=6, calc=self._calc_sigma,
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
        memo = self._filter.update(self.memo(context), context.get_time(),
                                   round(self._state_port.Eval(context)[0]), self._pose_port.Eval(context))
        state.get_mutable_abstract_state(self._memo_index).set_value(memo)

    def _calc_mean(self, context, output: BasicVector):
        output.SetFromVector(self.memo(context).mean)

    def _calc_sigma(self, context, output: BasicVector):
        output.SetFromVector(np.sqrt(np.clip(np.diag(self.memo(context).cov), 0.0, None)))
