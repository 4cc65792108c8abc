"""The weights of eq. 5.5 over the four cost areas, and the presets (thesis Chapter 5, Fig. 5.1).

A preset emphasises one area (the others get :data:`TIE_BREAK`) or weighs all four evenly; the
event path planner (:func:`.strategy.select_path`) picks the least-cost path under them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError

AREAS = ("time", "reliability", "effort", "demonstrations")


@dataclass(frozen=True)
class Weights:
    """``W_t, W_r, W_e, W_n`` of eq. 5.5 (non-negative, not all zero)."""

    time: float = 1.0
    reliability: float = 1.0
    effort: float = 1.0
    demonstrations: float = 1.0

    def __post_init__(self):
        values = self.as_tuple()
        if any(not np.isfinite(v) or v < 0 for v in values) or not any(values):
            raise InputError(f"weights must be finite, non-negative and not all zero, got {values}")

    def as_tuple(self) -> tuple[float, float, float, float]:
        return (self.time, self.reliability, self.effort, self.demonstrations)

    def as_dict(self) -> dict[str, float]:
        return dict(zip(AREAS, self.as_tuple(), strict=True))

    @classmethod
    def parse(cls, text: str, source: str = "--weights") -> "Weights":
        """``"t,r,e,n"`` → Weights, or an :class:`InputError` naming ``source``."""
        parts = [p.strip() for p in str(text).split(",")]
        try:
            values = [float(p) for p in parts]
        except ValueError:
            raise InputError(f"expected four numbers t,r,e,n, got {text!r}", source=source) from None
        if len(values) != 4:
            raise InputError(f"expected four numbers t,r,e,n, got {len(values)}", source=source)
        try:
            return cls(*values)
        except InputError as exc:
            raise InputError(exc.message, source=source) from None


#: Weight of the areas a preset does not emphasise: enough to break ties, too little to matter.
TIE_BREAK = 1e-3

#: The paths of thesis Fig. 5.1, plus one per remaining area: one area emphasised, or all evenly.
PRESETS: dict[str, Weights] = {
    "time": Weights(1.0, TIE_BREAK, TIE_BREAK, TIE_BREAK),
    "reliability": Weights(TIE_BREAK, 1.0, TIE_BREAK, TIE_BREAK),
    "effort": Weights(TIE_BREAK, TIE_BREAK, 1.0, TIE_BREAK),
    "demonstrations": Weights(TIE_BREAK, TIE_BREAK, TIE_BREAK, 1.0),
    "even": Weights(1.0, 1.0, 1.0, 1.0),
}
