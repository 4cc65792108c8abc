"""The Hybrid Dynamic System's elements (thesis Fig. 2.3), one LeafSystem per module.

- :mod:`.process_monitor`: measured pose and wrench → the current contact state and triples;
- :mod:`.event_path_planner`: A_D, costs and weights → the desired event path σ;
- :mod:`.discrete_event_controller`: contact state and σ → the setpoints of ``u(t) = [P(t), F(t)]``.

Each takes what it learned from the skill file as parameters and is unit-testable alone.
"""
