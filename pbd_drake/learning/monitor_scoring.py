"""How well a process monitor labels held-out demonstrations: leave-one-out scores (thesis §5.4.2).

:func:`leave_one_out` trains a monitor design on all demonstrations but one and compares the
states it reports for the one left out with that demonstration's PM labels, for each in turn;
:class:`MonitorScore` holds the sample accuracy, the events recognised and how late.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError


@dataclass
class MonitorScore:
    """Leave-one-demonstration-out figures of the process monitor.

    Attributes
    ----------
    sample_accuracy : float
        Fraction of held-out samples given their PM label.
    per_demo : dict of str → float
    events, recognised : int
        Held-out state changes (into a visit with at least one sample), and how many the
        monitor reported before the next change.
    delays_s : list of float
        For each recognised event, the time from the change to the first sample it was reported.
    confusion : dict of (true, predicted) → int
        Sample counts, correct ones included.
    """

    sample_accuracy: float
    per_demo: dict[str, float]
    events: int
    recognised: int
    delays_s: list[float]
    confusion: dict[tuple[int, int], int]

    @property
    def event_recall(self) -> float:
        return self.recognised / self.events if self.events else 1.0

    def to_dict(self) -> dict:
        d = np.asarray(self.delays_s)
        return {"protocol": "leave one demonstration out", "sample_accuracy": self.sample_accuracy,
                "per_demo": self.per_demo, "events": self.events, "recognised": self.recognised,
                "event_recall": self.event_recall,
                "max_event_delay_s": float(d.max()) if len(d) else None,
                "median_event_delay_s": float(np.median(d)) if len(d) else None,
                "events_within_50ms": int(np.sum(d <= 0.05 + 1e-9)),
                "confusion": [[int(a), int(b), int(n)] for (a, b), n in sorted(self.confusion.items())]}


def score_run(truth: np.ndarray, predicted: np.ndarray, t: np.ndarray):
    """``(correct samples, events, recognised, delays [s], confusion)`` of one run."""
    confusion: dict[tuple[int, int], int] = {}
    for pair in zip(truth.tolist(), predicted.tolist(), strict=True):
        confusion[pair] = confusion.get(pair, 0) + 1
    changes = np.flatnonzero(np.diff(truth)) + 1
    ends = np.append(changes[1:], len(truth))
    delays = []
    for start, end in zip(changes, ends, strict=True):
        hit = np.flatnonzero(predicted[start:end] == truth[start])
        if len(hit):
            delays.append(float(t[start + hit[0]] - t[start]))
    return int(np.sum(truth == predicted)), len(changes), len(delays), delays, confusion


def leave_one_out(recordings, held_out, progress=None) -> MonitorScore:
    """The :class:`MonitorScore` of a monitor design, leaving one demonstration out in turn:
    ``held_out(i, held, rest)`` trains on ``rest`` and returns the states it reports for the
    samples of ``held`` (recording ``i``), shape ``(N,)``. ``progress(i, n, name)`` after each fold."""
    recordings = list(recordings)
    if len(recordings) < 2:
        raise InputError("leave-one-out needs at least two demonstrations")
    correct = total = events = recognised = 0
    delays: list[float] = []
    confusion: dict[tuple[int, int], int] = {}
    per_demo = {}
    for i, held in enumerate(recordings):
        truth = held.sample_states()
        c, e, r, d, conf = score_run(truth, held_out(i, held, recordings[:i] + recordings[i + 1:]), held.t)
        correct += c
        total += len(truth)
        events += e
        recognised += r
        delays += d
        for k, n in conf.items():
            confusion[k] = confusion.get(k, 0) + n
        per_demo[held.metadata.name] = c / len(truth)
        if progress is not None:
            progress(i, len(recordings), held.metadata.name)
    return MonitorScore(correct / total, per_demo, events, recognised, delays, confusion)
