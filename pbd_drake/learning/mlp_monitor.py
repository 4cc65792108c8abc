"""The thesis's process monitor, as a baseline: a multilayer perceptron (thesis §5.4.2).

The thesis's robot ran the process monitor of Hovland and McCarragher: three fully connected
layers, the measured position and the force *in the frequency domain* in, one output node
per state, trained by back-propagation on demonstrations of each state; the state reported
is the output node with the highest value. This module builds that monitor with
scikit-learn's :class:`~sklearn.neural_network.MLPClassifier` on the same recordings and
scores it the way the deployed monitor (:mod:`.process_monitor`) is scored, leaving one
demonstration out, so that the two designs stand side by side. It is not what the execution
diagram loads.

Inputs of a sample (:func:`mlp_inputs`):

- the pose ``[y, z, ρθ, δ]`` [m], averaged over the last :data:`.process_monitor.WINDOW`
  samples (causal), as the deployed monitor reads it;
- the wrench's short-time spectrum: for each channel ``[Fy, Fz, T/ρ]`` [N], the magnitudes
  of the real FFT of its last :data:`SPECTRUM_WINDOW` samples (causal; the first sample repeated
  before the recording starts), divided by the window's length (the zero-frequency bin is the
  window's mean force).

They are standardised (:class:`~sklearn.preprocessing.StandardScaler`) before the network.
The thesis built output nodes only for the events on its selected paths; here there is one
per state the training demonstrations' PM labels hold, so a state only the held-out
demonstration visited is never reported (as it could not be by the thesis's).
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..task.metric import weights
from .process_monitor import WINDOW, MonitorScore, causal_average, leave_one_out

#: Wrench samples in the short-time spectrum (133 ms at 120 Hz): 9 frequency bins per channel.
SPECTRUM_WINDOW = 16
#: Hidden units of the one hidden layer.
HIDDEN_UNITS = 32
#: Training epochs at most (Adam, scikit-learn's default solver; it stops earlier when a tenth of
#: the training samples held back stops improving).
MAX_ITERATIONS = 200
#: Every this-many-th sample trains the network: the inputs are averages over 8 and 16 samples,
#: so neighbours at 120 Hz are near copies, and a stride loses nothing while it saves most of
#: the training time (docs/chapter5-strategy.md has the baseline's scores).
TRAINING_STRIDE = 4


def mlp_inputs(pose, wrench, characteristic_length: float, window: int = SPECTRUM_WINDOW) -> np.ndarray:
    """Inputs ``(N, 4 + 3 (window // 2 + 1))`` of a recording's samples (module docstring).

    ``pose`` ``(N, 4)`` [m, m, rad, m], ``wrench`` ``(N, 3)`` [N, N, N m]; ``characteristic_length`` ρ [m].
    """
    pose = np.atleast_2d(np.asarray(pose, dtype=float))
    wrench = np.atleast_2d(np.asarray(wrench, dtype=float))
    if len(pose) != len(wrench):
        raise ValueError(f"{len(pose)} poses but {len(wrench)} wrenches")
    rho = float(characteristic_length)
    P = causal_average(pose, WINDOW) * weights(rho)
    Wd = wrench * (1.0 / weights(rho)[:3])
    padded = np.vstack([np.repeat(Wd[:1], window - 1, axis=0), Wd])
    frames = np.lib.stride_tricks.sliding_window_view(padded, window, axis=0)   # (N, 3, window)
    spectrum = np.abs(np.fft.rfft(frames, axis=2)) / window                     # (N, 3, bins)
    return np.hstack([P, spectrum.reshape(len(P), -1)])


class MLPMonitor:
    """A trained MLP process monitor: :meth:`predict` gives a state per sample.

    Parameters
    ----------
    characteristic_length : float [m]
        ρ of the C-space metric (the inputs' ``ρθ`` and ``T/ρ``).
    seed : int
        Seed of the network's initial weights and of the training's sample order.
    """

    def __init__(self, characteristic_length: float, seed: int = 0, hidden_units: int = HIDDEN_UNITS,
                 max_iterations: int = MAX_ITERATIONS):
        self.characteristic_length = float(characteristic_length)
        self.seed = int(seed)
        self.hidden_units = int(hidden_units)
        self.max_iterations = int(max_iterations)
        self.pipeline = None

    def fit(self, recordings) -> MLPMonitor:
        """Train on ``recordings``' samples, their PM labels as the targets."""
        try:
            from sklearn.neural_network import MLPClassifier
            from sklearn.pipeline import make_pipeline
            from sklearn.preprocessing import StandardScaler
        except ImportError as exc:  # a dependency; say which
            raise InputError("the MLP process monitor needs scikit-learn (pip install scikit-learn)") from exc
        import warnings

        from sklearn.exceptions import ConvergenceWarning

        recordings = list(recordings)
        if not recordings:
            raise InputError("the MLP process monitor needs at least one demonstration")
        X = np.vstack([mlp_inputs(r.pose, r.wrench, self.characteristic_length)[::TRAINING_STRIDE]
                       for r in recordings])
        y = np.concatenate([r.sample_states()[::TRAINING_STRIDE] for r in recordings])
        if len(np.unique(y)) < 2:
            raise InputError("the MLP process monitor needs demonstrations of at least two states")
        self.pipeline = make_pipeline(StandardScaler(), MLPClassifier(
            hidden_layer_sizes=(self.hidden_units,), max_iter=self.max_iterations, early_stopping=True,
            random_state=self.seed))
        with warnings.catch_warnings():   # stopping at max_iter is the design, not a fault
            warnings.simplefilter("ignore", ConvergenceWarning)
            self.pipeline.fit(X, y)
        return self

    @property
    def states(self) -> list[int]:
        """The states it can report (its output nodes)."""
        return [int(s) for s in self.pipeline.classes_] if self.pipeline is not None else []

    def predict(self, pose, wrench) -> np.ndarray:
        """The state of each sample ``(N,)``: the output node with the highest value (no filter)."""
        if self.pipeline is None:
            raise RuntimeError("MLPMonitor.predict before fit")
        return self.pipeline.predict(mlp_inputs(pose, wrench, self.characteristic_length)).astype(np.int64)


def cross_validate(recordings, characteristic_length: float, seed: int = 0, progress=None) -> MonitorScore:
    """Leave one demonstration out: train on the others, label the one left out; for each in turn.

    The same figures as :func:`.process_monitor.cross_validate` (a :class:`.process_monitor.MonitorScore`).
    ``progress(i, n, name)`` is called after each fold.
    """
    def held_out(i, held, rest):
        return MLPMonitor(characteristic_length, seed).fit(rest).predict(held.pose, held.wrench)

    return leave_one_out(recordings, held_out, progress)
