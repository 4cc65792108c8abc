"""The parameters of the position commands (thesis §4.3.7) and the pipeline's overrides.

:class:`PositionParameters` holds the thesis's rules as defaults, each of them overridable, and
the options beyond the thesis switched off; :data:`KEEP_CLEAR` is what ``pbd-drake learn`` plans
with (:mod:`.position_commands` uses them).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PositionParameters:
    """Parameters of :func:`.position_commands.plan_position_command` (§4.3.7 rules as defaults).

    Attributes
    ----------
    md_factor : float
        ``md`` of a likely free region = this × its boundary segment's length.
    eps_factor : float
        ``eps_k`` = this × the RMSE of boundary constraint ``k``.
    mcd_l_factor : float
        ``mcd_l`` = this × the mean ``md`` of the surface's regions (§4.3.7) ...
    mcd_l_neighbours : int
        ... but at least the median distance from a region point to its this-many-th nearest
        region point. With a few hundred points per region (the thesis does not say how
        many), 5 % of ``md`` is far below their spacing and ``L`` falls apart into single
        points; this keeps it a connected roadmap (0: the thesis's rule alone).
    mcd_d : float or None [m]
        Interior-segment crossing distance; ``None``: the largest spacing between
        consecutive points of an interior segment (§4.3.7).
    points_per_region : int
        Points generated in each likely free region.
    line_checks : int
        At least this many intermediate points are tested on each straight line of ``L`` ...
    line_check_step : float [m]
        ... and beyond the thesis, so many that they lie at most this far apart (metric), on
        every arc of ``K`` with a region point at either end (interior–region arcs too). A fixed
        count lets a long line of a sparse roadmap jump across a support between two tested
        points (docs/chapter4-commands.md). 0 (this class's default, the thesis's):
        ``line_checks`` points on lines of ``L`` only.
    roadmap_neighbours : int
        Beyond the thesis: each node is joined to at most this many of its nearest nodes within
        ``mcd_l`` (a k-nearest PRM), not to every node within it: in free space the region
        points are sparse, ``mcd_l`` grows to hundreds of millimetres, and every pair within it
        would be an arc to check. 0 (the thesis's): every pair.
    seen_radius : float [m]
        Beyond the thesis: within this metric distance of a boundary's demonstrated
        configurations, a point of the bounded region must lie on its free side
        (:attr:`BoundedRegion.seen`); 0 (the thesis's): the sign patterns alone.
    smoothing_window : int
        Samples in the Savitzky–Golay window applied to interior segments before projection
        (1: none). The pose sensor's noise along the surface would otherwise stay in the
        command; the thesis's projection removes only the part across it.
    step : float [m]
        Spacing (metric) of the spline points between via points; along an interior
        segment the path keeps the demonstrated samples.
    min_boundary_conditioning : float
        Known boundaries whose learned fit is worse conditioned than this are left out of
        the bounded region (beyond the thesis; 0 keeps every boundary, as the thesis does).
    clearance : float [m]
        Beyond the thesis: a node of ``K`` closer than this (metric) to a demonstrated
        configuration of a boundary state other than the command's own two states is
        *close*: there the demonstrator touched a contact the command must not make. Such
        places are where a learned boundary, fitted from little range, is least to be
        trusted, so the search keeps away from them if it can. A node within ``eps`` of a
        known boundary that neither of the command's two states holds is close too (the
        bounded region's test, which the thesis applies to region points only, applied to
        the demonstrated points as well), unless ``clearance_exempts_demonstrations``.
    clearance_penalty : float
        An arc with a close end costs this many times its length (1, this class's default:
        the thesis's plain least length, and the clearance is unused; the learning pipeline
        plans with :data:`KEEP_CLEAR`'s 10).
    clearance_exempts_demonstrations : bool
        The points of a demonstration of the command's own pair of events are never close:
        the demonstrator went that way from one event to the other. (Without this exception
        the penalty can move a command's end to another demonstration's exit, which the arm
        may never reach: docs/chapter4-commands.md.)
    clear_ends : bool
        Beyond the thesis: requirement 3 of §4.3.1 (the path keeps within every boundary but
        the two it starts and ends on) applied to the choice of its start and end among the
        demonstrated ones (:func:`.position_commands._clear_ends`): a start within ``eps`` of the next state's
        boundary, or an end beyond a boundary the next state does not hold, is passed over
        when another demonstration's is clear.
    bridge_factor : float
        Beyond the thesis: components of ``K`` left apart are joined by their shortest free
        arcs up to this × the mean ``md`` long (:func:`.roadmap_bridge.bridge_components`; 0, this
        class's default: not joined, the thesis's graph).
    corridor : float [m]
        Beyond the thesis: a likely free region's point farther than this (metric) from every
        demonstrated configuration, of any state, is dropped. A boundary segment the
        demonstrator slid along for 50 mm grows a region 150 mm wide by §4.3.7's rule, and an
        unknown boundary (a support no demonstration touched from this state) can lie inside
        it, and a command through the region then into that support (docs/chapter4-commands.md).
        What the demonstrator passed through is free, and so, likely, is its near
        neighbourhood. 0 (this class's default, the thesis's): no such limit.
    trim_radius : float [m]
        Beyond the thesis: where an interior segment's event breaks a contact, its last points
        that lie across a known boundary neither the state nor the next state holds, within this
        (metric) of where that boundary's contact was demonstrated, are cut off
        (:func:`.segments.trimmed_across`): near its data a learned line's far side is inside
        the contact, far from it the far side means nothing (docs/chapter4-commands.md). 0 (this
        class's default, the thesis's): every demonstrated point is kept.
    """

    md_factor: float = 3.0
    eps_factor: float = 3.0
    mcd_l_factor: float = 0.05
    mcd_l_neighbours: int = 8
    mcd_d: float | None = None
    points_per_region: int = 300
    line_checks: int = 4
    line_check_step: float = 0.0
    roadmap_neighbours: int = 0
    seen_radius: float = 0.0
    smoothing_window: int = 15
    step: float = 0.0005
    min_boundary_conditioning: float = 1e-5
    clearance: float = 0.001
    clearance_penalty: float = 1.0
    clearance_exempts_demonstrations: bool = True
    clear_ends: bool = False
    bridge_factor: float = 0.0
    corridor: float = 0.0
    trim_radius: float = 0.0


#: Overrides of :class:`PositionParameters` that keep the commands clear of every contact but
#: their own two states': the learning pipeline's default (``pbd-drake learn``; ``--least-length``
#: plans by the thesis's rule alone). A command's end can then be where a demonstrator lifted the
#: head off an edge: held there, the arm stays on it, so the execution goes on past the end off
#: that contact (``ExecutionConfig.overrun``, :mod:`.lift_off`). Every arc of ``K`` with a region
#: point is checked at most 1 mm apart, and each node joined to its 12 nearest region points
#: (``line_check_step``, ``roadmap_neighbours``). What each override changes on the bundled and
#: other demonstrations is measured in docs/chapter4-commands.md.
KEEP_CLEAR = {"clearance_penalty": 10.0, "clearance_exempts_demonstrations": False, "clear_ends": True,
              "line_check_step": 0.001, "roadmap_neighbours": 12, "bridge_factor": 1.0, "corridor": 0.002,
              "trim_radius": 0.005}
