"""``EventPathPlanner``: the HDS's event path planner (thesis Fig. 2.3, Chapter 5) as a LeafSystem.

It holds A_D with its event costs and the weights, and outputs the desired event path σ: the
least-cost sequence of demonstrated events from the free state to the goal
(:func:`..learning.strategy.select_path`). A_D and the weights are parameters, so a study can
change the weights in a context without rebuilding the diagram.

``EventPathPlanner.fixed(automaton, states)`` instead outputs one given path of demonstrated
events, as the thesis imposed its "delayed" control path (Table 5.2).

Input port: ``from_state`` (1, optional): plan from this state instead of the free state
(0 or unconnected: from the free state), as the discrete event controller asks when the
process lands in an unexpected state; a fixed planner gives the rest of its route from there
(from a state off its route: nothing, or with ``commanded`` a path as below).
With ``commanded`` (the ``(state, next state)`` pairs the skill holds a command for), a path
from such a state goes only through those events: the controller plays a command of each
state toward the next, whatever the state it came from (beyond the thesis).
Output port: ``desired_path`` (abstract ``tuple`` of state ids, to the goal; empty when A_D
has no path from ``from_state``).

The paths from every state of A_D are planned once per A_D and weights, into a cache entry of the
context (``plans``): the controller's request changes with its state at every update, and each
context (e.g. of two simulations run alternately) keeps its own plans.
"""

from __future__ import annotations

from itertools import pairwise

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem, ValueProducer

from . import timed

from ..learning.strategy import Automaton, StrategyError, Weights, select_path


class EventPathPlanner(LeafSystem):
    """See the module docstring."""

    def __init__(self, automaton: Automaton, weights: Weights, route: tuple | None = None,
                 commanded=None):
        super().__init__()
        self._commanded = None if commanded is None else frozenset((int(a), int(b)) for a, b in commanded)
        self._automaton = self.DeclareAbstractParameter(AbstractValue.Make(automaton))
        self._weights = self.DeclareAbstractParameter(AbstractValue.Make(weights))
        self._route = None if route is None else tuple(int(s) for s in route)
        if self._route is None:
            select_path(automaton, weights)  # fail here, at construction, if there is no path
        else:
            bad = [e for e in pairwise(self._route) if e not in automaton.arcs]
            if bad or not self._route or self._route[0] != automaton.start or self._route[-1] != automaton.goal:
                raise ValueError(f"route {self._route} is not a demonstrated path from state {automaton.start} "
                                 f"to state {automaton.goal}" + (f" (events {bad} never demonstrated)" if bad else ""))
        self._from_port = self.DeclareVectorInputPort(name="from_state", size=1)
        self._plans = self.DeclareCacheEntry(
            description="the least-cost path from each state of A_D",
            value_producer=ValueProducer(allocate=lambda: AbstractValue.Make({}), calc=self._calc_plans),
            prerequisites_of_calc={self.all_parameters_ticket()})
        self.DeclareAbstractOutputPort("desired_path", lambda: AbstractValue.Make(()), self._calc,
                                       prerequisites_of_calc={self.all_parameters_ticket(),
                                                              self._from_port.ticket()})  # cached until they change

    @classmethod
    def fixed(cls, automaton: Automaton, states, commanded=None) -> "EventPathPlanner":
        """A planner that always outputs ``states`` (a demonstrated path from start to goal); from
        a state off it, with ``commanded``, the least-cost path at even weights through those
        events."""
        return cls(automaton, Weights(1.0, 1.0, 1.0, 1.0), route=tuple(states), commanded=commanded)

    @staticmethod
    def commanded_of(commands) -> frozenset:
        """The ``(state, next state)`` pairs a :class:`..learning.command_set.CommandSet` holds a
        command for (the ``commanded`` argument)."""
        return frozenset((int(k[0]), int(k[2])) for k in commands.commands)

    def set_weights(self, context, weights: Weights) -> None:
        """Use other weights in ``context``."""
        context.get_mutable_abstract_parameter(self._weights).set_value(weights)

    def _calc_plans(self, context, value) -> None:
        """``{state: path}`` for every state of A_D (0: the free state's, the plan without a request;
        ``()`` where A_D has none), at the context's A_D and weights."""
        automaton = context.get_abstract_parameter(self._automaton).get_value()
        weights = context.get_abstract_parameter(self._weights).get_value()
        plans = {}
        for start in [0] + sorted({s for arc in automaton.arcs for s in arc}):
            try:
                arcs = self._commanded if start else None
                plans[start] = tuple(select_path(automaton, weights, start=start or None, arcs=arcs).states)
            except StrategyError:        # no demonstrated path from that state
                plans[start] = ()
        value.set_value(plans)

    @timed
    def _calc(self, context, output):
        start = int(round(self._from_port.Eval(context)[0])) if self._from_port.HasValue(context) else 0
        route = self._route
        if route is not None and (not start or start in route or self._commanded is None):
            output.set_value(route[route.index(start):] if start in route else route if not start else ())
            return
        output.set_value(self._plans.Eval(context).get(start, ()))
