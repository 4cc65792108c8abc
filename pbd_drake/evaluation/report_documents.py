"""The learn document as the report reads it, typed: :class:`LearnResults` and its parts.

:meth:`LearnResults.from_doc` reads what ``pbd-drake learn --json`` prints (of recordings with
ground truth) into frozen dataclasses, checking every field the report reads
(:mod:`.document_fields`): a missing or mistyped one is an :class:`~pbd_drake.errors.InputError`
naming it (``learn document: identification.true_constraints: missing``). Keys the report reads
only where present are optional fields with defaults. Lengths are in metres of the C-space
metric (the report prints millimetres), times in seconds; numbers are kept as the document gives
them. The evaluation documents are in :mod:`.report_evaluations`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from .document_fields import derived, fail, parse

#: The name errors give the learn document (it need not be a file).
LEARN_SOURCE = "learn document"

StatePath = tuple[int, ...]     # an event path: its states, start to goal


@dataclass(frozen=True)
class ApartPair:
    """Two labels of one true constraint the refined step kept apart."""
    a: str                      #: one label
    b: str                      #: the other
    why: str                    #: the pose evidence that kept them apart, in words


@dataclass(frozen=True)
class TrueConstraintRow:
    """One row of the Table 3.2 analog: a true constraint and the labels given it."""
    true_constraint: str        #: the true constraint's name (from the geometry)
    type: str                   #: its contact type (``hve``, ``bev`` ...)
    thesis_labels: tuple[str, ...]     #: labels from the event sequences alone
    refined_labels: tuple[str, ...]    #: labels after refinement with poses
    apart: tuple[ApartPair, ...] = ()  #: label pairs kept apart, with why


@dataclass(frozen=True)
class Identification:
    """How the learned labels match the true constraints (the Table 3.2 analog)."""
    sound: bool                 #: no label stands for two true constraints
    true_constraints: int       #: true constraints the demonstrations touch
    consistent_thesis: int      #: of those, given one label throughout from the sequences alone
    consistent_refined: int     #: ... after refinement with poses
    table_3_2: tuple[TrueConstraintRow, ...]   #: one row per true constraint


@dataclass(frozen=True)
class Regression:
    """The C-surface regression scored against the truth (the Table 3.3 analog)."""
    normal_tolerance: float     #: tolerance on the normal (e, f), unitless
    normal_within_tolerance: int    #: constraints with normals within it, with our sign
    rmse_within_twice_noise: int    #: constraints whose fit RMSE is within twice the noise's effect
    constraints: int            #: constraints scored
    comparable_fraction: float  #: share of a surface's extent the data must cover to compare (0-1)
    friction: float | None = None   #: Coulomb μ of the force-aided regression (None: none ran)
    force_aided_labels: int | None = None          #: labels the force refined (with ``friction``)
    normal_within_tolerance_position_only: int | None = None   #: normals within it without force
    normals_worse_with_force: int | None = None    #: normals worse by more than 0.01 with force

    def check(self, source: str, at: str) -> None:
        if self.friction is None:
            return
        for key in ("force_aided_labels", "normal_within_tolerance_position_only", "normals_worse_with_force"):
            if getattr(self, key) is None:
                fail("missing (the regression has a friction)", source, f"{at}.{key}")


@dataclass(frozen=True)
class SurfaceParams:
    """A C-surface's parameters: b, c, d in metres, e, f (the edge's normal) unitless."""
    b: float
    c: float
    d: float
    e: float
    f: float


@dataclass(frozen=True)
class Coverage:
    """How much of the true surface a label's data cover."""
    comparable: bool            #: the data cover a comparable range (``comparable_fraction``)


@dataclass(frozen=True)
class ConstraintRow:
    """One learned constraint (a Table 3.3 analog row)."""
    label: str                  #: the learned label
    params: SurfaceParams       #: the estimated parameters
    rmse: float                 #: RMSE of φ over its data [m]
    noise_rmse: float           #: the pose noise's own effect on φ [m]
    states: tuple[str, ...]     #: the ``demonstration:state`` visits in its data set
    #: the true constraint(s) its data touch: a name, or a list of names (none or several)
    true_constraint: str | tuple[str, ...] | None = None
    true_params: SurfaceParams | None = None       #: the true parameters (one true constraint)
    normal_error: float | None = None              #: |Δn| of the normal, unitless
    normal_error_position_only: float | None = None    #: |Δn| without the force
    force_samples: int = 0      #: samples the force-aided regression used
    coverage: Coverage | None = None               #: coverage of the true surface (one true constraint)
    note: str = ""              #: why the fit may be less accurate, in words

    def true_text(self) -> str:
        """The true constraint as the report's table cell: ``-`` for none given, a list as Python prints it."""
        t = self.true_constraint
        return "-" if t is None else t if isinstance(t, str) else str(list(t))


@dataclass(frozen=True)
class StrayState:
    """A state a command's path strays into."""
    state: int                  #: its id
    fraction: float             #: share of the scored points in it (0-1)
    extra_contacts: tuple[str, ...]     #: true contacts it has beyond the intended state's
    missing_contacts: tuple[str, ...]   #: true contacts of the intended state it lacks


@dataclass(frozen=True)
class CommandRow:
    """One derived command (a Table 4.1 analog row)."""
    number: int                 #: its P(t) number
    state: int                  #: the state it runs in
    incoming: int | None        #: the state it is entered from (None: the start)
    outgoing: int               #: the state it leads to
    demonstrated: bool          #: derived from a demonstrated path (else planned)
    length: float               #: its length [m, C-space metric]
    demonstrated_length: float | None  #: the demonstrated path's length [m] (None: undemonstrated)
    length_ratio: float | None  #: length over demonstrated length (None: undemonstrated)
    obstacle_free: bool         #: free of the true obstacles (dense resampling)
    penetration: float          #: deepest penetration of the true geometry [m]
    wrong_state_fraction: float     #: share of the path in another contact state (0-1)
    other_states: tuple[StrayState, ...] | None = None  #: the states it strays into
    start_state: int | None = None  #: the state its first point is in, by the truth
    verdict: str = derived("")  #: ``yes``, or ``no:`` and why (:func:`.command_tables.obstacle_verdict`)

    def derive(self, doc: dict) -> dict:
        from .command_tables import obstacle_verdict

        return {"verdict": obstacle_verdict(doc)}


@dataclass(frozen=True)
class CommandFailure:
    """A (state, incoming, outgoing) the roadmaps could not connect."""
    reason: str                 #: why, in words


@dataclass(frozen=True)
class CommandsSummary:
    """Counts over the derived commands."""
    found: int                  #: commands derived
    demonstrated: int           #: of those, demonstrated
    undemonstrated: int         #: ... undemonstrated
    failed: int                 #: pairs without a command
    obstacle_free: int          #: commands obstacle-free by the truth
    demonstrated_at_most_70_percent: int   #: demonstrated commands at most 70 % of their demonstration
    detours: int                #: demonstrated paths with a loop, retreat or detour
    detours_shortened: int      #: of those, shortened
    force_tangential_max: float     #: largest tangential share of F(t) (0-1)
    smoothing_high_frequency_ratio_min: float | None   #: least power reduction above 10 Hz (None: no segment)
    smoothing_segments: int     #: demonstrated segments it is taken over


@dataclass(frozen=True)
class Arc:
    """An arc of A_D."""
    source: int                 #: the state it leaves
    target: int                 #: the state it enters
    count: int                  #: how many times it was demonstrated


@dataclass(frozen=True)
class Automaton:
    """A_D, the demonstrated event automaton."""
    areas: tuple[str, ...]      #: the cost areas (time, reliability, effort, demonstrations)
    start: int                  #: the free state, where every path starts
    goal: int                   #: the goal state
    arcs: tuple[Arc, ...]       #: its arcs (for the figures)


@dataclass(frozen=True)
class PresetPath:
    """A preset's selected event path (a Fig. 5.1 analog row)."""
    weights: Mapping[str, float]    #: area → weight
    events: int                 #: events along the path
    costs: Mapping[str, float]  #: area → the path's cost (time and reliability from lengths in mm)
    path: StatePath                  #: the states


@dataclass(frozen=True)
class DemonstratedRoute:
    """A demonstration's own route through A_D, loops cut out."""
    demonstration: str          #: the recording's name
    events: int                 #: events along it
    costs: Mapping[str, float]  #: area → cost
    path: StatePath                  #: the states


@dataclass(frozen=True)
class SelectablePaths:
    """The simple start-to-goal paths of A_D and those some weights select."""
    simple_paths: int           #: simple paths from the start to the goal
    complete: bool              #: every simple path was scored
    paths: tuple[dict, ...]     #: the paths some weights select (their path and costs)


@dataclass(frozen=True)
class MonitorScores:
    """One monitor's held-out scores."""
    sample_accuracy: float      #: share of samples labelled right (0-1)
    recognised: int             #: events recognised
    events: int                 #: events in the held-out data
    events_within_50ms: int     #: events recognised within 50 ms


@dataclass(frozen=True)
class ProcessMonitorScores:
    """The deployed process monitor's held-out scores (§5.4.2), beside its baselines."""
    protocol: str               #: how it was held out, in words
    sample_accuracy: float      #: share of held-out samples labelled right (0-1)
    per_demo: Mapping[str, float]   #: recording → its share right (0-1)
    recognised: int             #: events recognised
    events: int                 #: events in the held-out data
    events_within_50ms: int     #: events recognised within 50 ms
    confusion: tuple[tuple[int, int, int], ...]   #: (true state, reported state, samples)
    baselines: Mapping[str, MonitorScores] = field(default_factory=dict)   #: name → a baseline's scores
    oracle_reference_accuracy: float | None = None  #: the true geometry's oracle on the same poses (0-1)


@dataclass(frozen=True)
class RecordingRow:
    """A recording the skill was learned from."""
    name: str                   #: its name
    source: str | None = None   #: live, simulated, imported


@dataclass(frozen=True)
class AvoidedRoute(DemonstratedRoute):
    """The control: the costliest demonstrated route no preset selected."""


@dataclass(frozen=True)
class LearnResults:
    """What the report reads of a learn document."""
    demonstrations: tuple[str, ...]     #: the recordings' names
    identification: Identification
    regression: Regression
    constraints: tuple[ConstraintRow, ...]
    states: Mapping[Any, tuple[tuple[str, ...], ...]]   #: state → its label sets (differing between visits)
    automaton: Automaton
    presets: Mapping[str, PresetPath]   #: preset name → its path
    distinct_paths: int         #: distinct paths over the presets
    commands: tuple[CommandRow, ...]
    commands_summary: CommandsSummary
    command_failures: tuple[CommandFailure, ...] = ()
    avoided: AvoidedRoute | None = None
    selectable_paths: SelectablePaths | None = None
    demonstrated_routes: tuple[DemonstratedRoute, ...] = ()
    process_monitor: ProcessMonitorScores | None = None
    recordings: tuple[RecordingRow, ...] | None = None
    timings_s: Mapping[str, float] = field(default_factory=dict)   #: stage → its wall time [s]

    @classmethod
    def from_doc(cls, doc: dict) -> LearnResults:
        """The learn document ``doc`` read and checked (an :class:`InputError` naming a bad field)."""
        return parse(cls, doc, LEARN_SOURCE)
