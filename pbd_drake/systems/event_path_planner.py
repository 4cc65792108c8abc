"""``EventPathPlanner``: the HDS's event path planner (thesis Fig. 2.3, Chapter 5) as a LeafSystem.

It holds A_D with its event costs and the weights, and outputs the desired event path σ: the
least-cost sequence of demonstrated events from the free state to the goal
(:func:`..learning.strategy.select_path`). A_D and the weights are parameters, so a study can
change the weights in a context without rebuilding the diagram.

``EventPathPlanner.fixed(automaton, states)`` instead outputs one given path of demonstrated
events, as the thesis imposed its "delayed" control path (Table 5.2).

Input port: ``from_state`` (1, optional): plan from this state instead of the free state
(0 or unconnected: from the free state), as the discrete event controller asks when the
process lands in an unexpected state; a fixed planner gives the rest of its route from there.
Output port: ``desired_path`` (abstract ``tuple`` of state ids, to the goal; empty when A_D
has no path from ``from_state``).
"""

from __future__ import annotations

from pydrake.common.value import AbstractValue
from . import timed
from pydrake.systems.framework import LeafSystem

from ..learning.strategy import Automaton, StrategyError, Weights, select_path


class EventPathPlanner(LeafSystem):
    """See the module docstring."""

    def __init__(self, automaton: Automaton, weights: Weights, route: tuple | None = None):
        super().__init__()
        self._automaton = self.DeclareAbstractParameter(AbstractValue.Make(automaton))
        self._weights = self.DeclareAbstractParameter(AbstractValue.Make(weights))
        self._route = None if route is None else tuple(int(s) for s in route)
        self._planned: dict[tuple, tuple] = {}
        if self._route is None:
            select_path(automaton, weights)  # fail here, at construction, if there is no path
        else:
            bad = [e for e in zip(self._route[:-1], self._route[1:]) if e not in automaton.arcs]
            if bad or not self._route or self._route[0] != automaton.start or self._route[-1] != automaton.goal:
                raise ValueError(f"route {self._route} is not a demonstrated path from state {automaton.start} "
                                 f"to state {automaton.goal}" + (f" (events {bad} never demonstrated)" if bad else ""))
        self._from_port = self.DeclareVectorInputPort(name="from_state", size=1)
        self.DeclareAbstractOutputPort("desired_path", lambda: AbstractValue.Make(()), self._calc,
                                       prerequisites_of_calc={self.all_parameters_ticket(),
                                                              self._from_port.ticket()})  # cached until they change

    @classmethod
    def fixed(cls, automaton: Automaton, states) -> "EventPathPlanner":
        """A planner that always outputs ``states`` (a demonstrated path from start to goal)."""
        return cls(automaton, Weights(1.0, 1.0, 1.0, 1.0), route=tuple(states))

    def set_weights(self, context, weights: Weights) -> None:
        """Use other weights in ``context``."""
        context.get_mutable_abstract_parameter(self._weights).set_value(weights)

    @timed
    def _calc(self, context, output):
        start = int(round(self._from_port.Eval(context)[0])) if self._from_port.HasValue(context) else 0
        if self._route is not None:
            route = self._route
            output.set_value(route[route.index(start):] if start in route else route if not start else ())
            return
        automaton = context.get_abstract_parameter(self._automaton).get_value()
        weights = context.get_abstract_parameter(self._weights).get_value()
        # the controller's request changes with its state every update: plan each start once
        key = (weights.as_tuple(), start)
        cached = self._planned.get(key)
        if cached is None or cached[0] is not automaton:
            try:
                path = tuple(select_path(automaton, weights, start=start or None).states)
            except StrategyError:        # no demonstrated path from that state
                path = ()
            cached = self._planned[key] = (automaton, path)
        output.set_value(cached[1])
