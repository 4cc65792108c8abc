"""The evaluation documents as the report reads them, typed: :class:`EvaluationResults` and its parts.

:meth:`EvaluationResults.from_doc` reads what ``pbd-drake evaluate --json`` prints (or a trials
file of ``pbd-drake evaluate --out``, which :func:`pbd_drake.commands.report.read_trials` has
checked further) into frozen dataclasses (:mod:`.document_fields`); a missing or mistyped field
the report reads is an :class:`~pbd_drake.errors.InputError` naming it. :class:`Table52Learning`
is the little of the learn document the Table 5.2 section reads, for callers that hand it only
that (:class:`.report_documents.LearnResults` has the same attributes). Times are in seconds,
rates and intervals in 0-1; numbers are kept as the document gives them.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from .document_fields import fail, parse
from .report_documents import StatePath

#: The name errors give an evaluation document (it need not be a file).
EVALUATION_SOURCE = "evaluation document"


@dataclass(frozen=True)
class PresetTrials:
    """The trials of one preset's event path (one Table 5.2 row)."""
    path: StatePath             #: the states of the path it ran
    weights: Mapping[str, float] | None     #: area → weight (None: the avoided route, a control)
    trials: int                 #: trials run (≥ 1)
    successes: int              #: of those, reaching the goal
    success_ci95: tuple[float, float]   #: 95 % Wilson interval of the success rate (0-1)
    mean_task_time_s: float | None      #: mean simulated time to the goal of the successes [s] (None: none)
    mean_computation_s: Mapping[str, float]     #: HDS system → its mean wall time per run [s]
    failures: Mapping[str, int]         #: what stopped a failed run, in words → how many runs

    @property
    def rate(self) -> float:
        """The share of successful trials (0-1)."""
        return self.successes / self.trials

    def check(self, source: str, at: str) -> None:
        if self.trials < 1:
            fail(f"must be ≥ 1, got {self.trials}", source, f"{at}.trials")


@dataclass(frozen=True)
class PerturbationModel:
    """The spreads of the world's perturbation each trial draws from (all None: the nominal world)."""
    support_offset: float | None = None     #: σ of the supports' offset [m]
    support_rotation: float | None = None   #: σ of the supports' rotation [rad]
    grasp_offset: float | None = None       #: σ of the grasp's offset [m]
    grasp_stiffness: tuple[float, float] | None = None  #: range of the grasp stiffness's factor
    backlash: tuple[float, float] | None = None         #: range of the gear backlash's factor
    scale: float | None = None  #: the default model's spreads times this (None: a file from before scales)


@dataclass(frozen=True)
class EvaluationResults:
    """What the report reads of an evaluation document: one perturbation setting's trials."""
    perturbation: str           #: ``none``, ``default``, ``x2`` ...
    perturbation_model: PerturbationModel
    trials_per_preset: int      #: trials per event path
    monitor: str                #: the process monitor run (``learned`` ...)
    presets: Mapping[str, PresetTrials]     #: preset name (and ``avoided``) → its trials
    replan: bool = False        #: the runs replanned from unexpected states
    monitor_agreement: float | None = None  #: share of samples the monitor reported the true state at (0-1)

    @property
    def scale(self) -> float:
        """The perturbation scale (files from before scales: none 0, default 1)."""
        s = self.perturbation_model.scale
        return float(s if s is not None else 0.0 if self.perturbation == "none" else 1.0)

    def check(self, source: str, at: str) -> None:
        if self.perturbation == "none":      # the report describes the model's draws
            return
        for key in ("support_offset", "support_rotation", "grasp_offset", "grasp_stiffness", "backlash"):
            if getattr(self.perturbation_model, key) is None:
                fail("missing", source, f"perturbation_model.{key}")

    @classmethod
    def from_doc(cls, doc: dict, source: str = EVALUATION_SOURCE) -> EvaluationResults:
        """The evaluation document ``doc`` read and checked (an :class:`InputError` naming a bad field)."""
        return parse(cls, doc, source)


def evaluations_of(docs) -> list[EvaluationResults]:
    """Evaluation documents (or already typed ones) as :class:`EvaluationResults`, each named by its place."""
    return [d if isinstance(d, EvaluationResults) else
            EvaluationResults.from_doc(d, f"{EVALUATION_SOURCE} {k + 1}" if len(docs) > 1 else EVALUATION_SOURCE)
            for k, d in enumerate(docs)]


@dataclass(frozen=True)
class StartState:
    """Where A_D's paths start."""
    start: int                  #: the free state


@dataclass(frozen=True)
class CostedPath:
    """A preset's (or the control's) predicted costs."""
    costs: Mapping[str, float] = field(default_factory=dict)    #: area → cost


@dataclass(frozen=True)
class CommandLength:
    """A derived command's place and length."""
    state: int                  #: the state it runs in
    incoming: int | None        #: the state it is entered from (None: the start)
    outgoing: int               #: the state it leads to
    length: float               #: its length [m, C-space metric]


@dataclass(frozen=True)
class Table52Learning:
    """What the Table 5.2 section reads of the learn document (a subset of
    :class:`.report_documents.LearnResults`'s attributes, with the same names)."""
    automaton: StartState
    presets: Mapping[str, CostedPath]   #: preset name → its predicted costs
    commands: tuple[CommandLength, ...] = ()
    avoided: CostedPath | None = None

    @classmethod
    def from_doc(cls, doc: dict) -> Table52Learning:
        from .report_documents import LEARN_SOURCE

        return parse(cls, doc, LEARN_SOURCE)
