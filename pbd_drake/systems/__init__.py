"""The Hybrid Dynamic System's elements (thesis Fig. 2.3), one LeafSystem per module.

- :mod:`.process_monitor`: measured pose and wrench → the current contact state and triples;
- :mod:`.event_path_planner`: A_D, costs and weights → the desired event path σ;
- :mod:`.discrete_event_controller`: contact state and σ → the setpoints of ``u(t) = [P(t), F(t)]``;
- :mod:`.hybrid_controller`: setpoints, pose, wrench and the arm's state → joint torques.

Each takes what it learned from the skill file as parameters and is unit-testable alone.
:func:`timed` records the wall time each spends in its callbacks (``compute_s``).
"""

import functools
import time


def timed(method):
    """Add the wall time spent in a callback to ``self.compute_s`` (instrumentation, not state)."""

    @functools.wraps(method)
    def wrapper(self, *args, **kwargs):
        start = time.perf_counter()
        try:
            return method(self, *args, **kwargs)
        finally:
            self.compute_s = getattr(self, "compute_s", 0.0) + time.perf_counter() - start

    return wrapper
