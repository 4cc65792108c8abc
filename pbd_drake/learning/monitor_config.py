"""The process monitor's tunables (:mod:`.process_monitor`), one dataclass saved with the monitor.

A skill file holds them under ``process_monitor.config``, so a skill's monitor runs with the
numbers it was trained with whatever this code's defaults become; a skill file written before
they were saved has no ``config`` and runs with the defaults below, which are the numbers the
code had then.

This module has no ``from __future__ import annotations``: the fields' types are real types, so
``pydrake.common.yaml.yaml_load_typed(schema=MonitorConfig, data=...)`` reads a YAML file of them.
"""

import dataclasses
from dataclasses import dataclass

from ..inputs import Fields, finite_float, integer


@dataclass
class MonitorConfig:
    """The process monitor's tunables (see :mod:`.process_monitor` for the features they enter).

    Attributes
    ----------
    cap : float
        Cap on a squared, normalised residual (and on the extent and pulling terms): one wild
        sample must not decide alone.
    extent_scale : float [m]
        ``d_0`` of the extent and unexplained features (metric distance). The execution leaves
        the demonstrations' paths, so a contact is taken for one only near where it was seen;
        docs/chapter5-strategy.md has the measurements behind the default.
    support_points : int
        Most data points kept per constraint for the extent feature (evenly spread).
    beam : float [nats]
        A state is scored only if its predicted log belief is within this of the best (a change
        the demonstrations never showed, ``other_fraction``, falls outside it).
    other_fraction : float
        Probability per sample of a change the demonstrations never showed, relative to the
        switch rate ``ε``.
    load_fraction : float
        ``λ_0`` of the unloaded feature as a fraction of the load scale ``|w̃|``: a closed
        contact usually carries about this share of the load.
    noise_sigmas : float
        The wrench noise ``σ_w`` enters the load scale as ``|w̃|² + (k σ_w)²``, and ``λ_0`` is at
        least ``k σ_w``, with ``k`` this.
    near_threshold : float
        An unexplained constraint's extent is measured only where its nearness
        ``(σ_k / σ_eff) exp(−z_k² / 2)`` exceeds this at some sample (elsewhere it adds less
        than this to the feature whatever its extent).
    """

    cap: float = 100.0
    extent_scale: float = 0.01
    support_points: int = 400
    beam: float = 12.0
    other_fraction: float = 1e-3
    load_fraction: float = 0.1
    noise_sigmas: float = 3.0
    near_threshold: float = 1e-3

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d, source="(process monitor)", prefix: str = "process_monitor.config.") -> "MonitorConfig":
        """Inverse of :meth:`to_dict`, every field checked (:data:`RANGES`); a field the document
        leaves out takes its default (a skill saved before that field existed). An :class:`InputError`
        names ``source`` and the dotted field under ``prefix``."""
        fields = Fields(source, prefix)
        if not isinstance(d, dict):
            fields.fail(f"expected an object, got {type(d).__name__}")
        known = {f.name: f for f in dataclasses.fields(cls)}
        unknown = sorted(str(k) for k in d if k not in known)
        if unknown:
            fields.fail(f"unknown tunable (this pbd_drake knows {', '.join(known)})", unknown[0])
        values = {}
        for name, value in d.items():
            lo, lo_open, hi = RANGES[name]
            if known[name].type is int:
                values[name] = integer(value, lo=lo, hi=hi, **fields.at(name))
            else:
                values[name] = finite_float(value, lo=lo, lo_open=lo_open, hi=hi, **fields.at(name))
        return cls(**values)


#: Field → ``(lowest, lowest excluded, highest)`` of a saved :class:`MonitorConfig` (``None``: no bound).
RANGES = {
    "cap": (0.0, True, None),
    "extent_scale": (0.0, True, None),
    "support_points": (1, False, None),
    "beam": (0.0, True, None),
    "other_fraction": (0.0, False, 1.0),
    "load_fraction": (0.0, False, None),
    "noise_sigmas": (0.0, True, None),
    "near_threshold": (0.0, False, None),
}
