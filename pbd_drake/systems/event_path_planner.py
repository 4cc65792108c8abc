"""``EventPathPlanner``: the HDS's event path planner (thesis Fig. 2.3, Chapter 5) as a LeafSystem.

It holds A_D with its event costs and the weights, and outputs the desired event path σ: the
least-cost sequence of demonstrated events from the free state to the goal
(:func:`..learning.strategy.select_path`). A_D and the weights are parameters, so a study can
change the weights in a context without rebuilding the diagram.

Output port: ``desired_path`` (abstract ``tuple`` of state ids, start to goal).
"""

from __future__ import annotations

from pydrake.common.value import AbstractValue
from . import timed
from pydrake.systems.framework import LeafSystem

from ..learning.strategy import Automaton, Weights, select_path


class EventPathPlanner(LeafSystem):
    """See the module docstring."""

    def __init__(self, automaton: Automaton, weights: Weights):
        super().__init__()
        self._automaton = self.DeclareAbstractParameter(AbstractValue.Make(automaton))
        self._weights = self.DeclareAbstractParameter(AbstractValue.Make(weights))
        select_path(automaton, weights)  # fail here, at construction, if there is no path
        self.DeclareAbstractOutputPort("desired_path", lambda: AbstractValue.Make(()), self._calc,
                                       prerequisites_of_calc={self.all_parameters_ticket()})  # cached until they change

    def set_weights(self, context, weights: Weights) -> None:
        """Use other weights in ``context``."""
        context.get_mutable_abstract_parameter(self._weights).set_value(weights)

    @timed
    def _calc(self, context, output):
        automaton = context.get_abstract_parameter(self._automaton).get_value()
        weights = context.get_abstract_parameter(self._weights).get_value()
        output.set_value(tuple(select_path(automaton, weights).states))
