"""What a force profile would tell: the predicted covariance of the estimates before the run.

The model with the prior parameters is simulated under the profile; the estimator's
linearisation along that motion (:func:`~cartpend_ocp.identify.uncertainty.parameter_rows`,
the initial state a nuisance estimated with the parameters) gives the Cramer-Rao covariance
for white noise of the given stds, the covariance the estimator attains when its model is
right.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cartpend_ocp.identify.discrete import (
    PARAMETERS,
    parameter_vector,
    simulate_samples,
    trajectory_jacobians,
)
from cartpend_ocp.identify.rig import Sensors
from cartpend_ocp.identify.uncertainty import parameter_rows
from cartpend_ocp.physics.model import CartPendulum

DEFAULT_SENSORS = Sensors()


def effective_noise(sensors: Sensors = DEFAULT_SENSORS) -> np.ndarray:
    """Noise std (2,) of x [m] and theta [rad] with the quantisation's uniform error added."""
    return np.sqrt(
        np.array([sensors.x_noise, sensors.theta_noise]) ** 2
        + np.array([sensors.x_resolution, sensors.theta_resolution]) ** 2 / 12.0
    )


@dataclass(frozen=True, eq=False)
class Prediction:
    """Predicted uncertainty of a profile.

    Attributes
    ----------
    names : the estimated parameters.
    covariance : (n, n) predicted covariance [SI units squared].
    states : (K, 4) the prior model's motion under the profile.
    """

    names: tuple[str, ...]
    covariance: np.ndarray
    states: np.ndarray

    @property
    def std(self) -> np.ndarray:
        """Predicted standard deviations (n,)."""
        return np.sqrt(np.diag(self.covariance))

    def relative_std(self, model: CartPendulum) -> np.ndarray:
        """Predicted stds (n,) over the model's values of the parameters."""
        values = parameter_vector(model)[[PARAMETERS.index(n) for n in self.names]]
        return self.std / np.abs(values)


def predict(
    model: CartPendulum,
    t: np.ndarray,
    force: np.ndarray,
    s0: np.ndarray,
    names: tuple[str, ...],
    noise: np.ndarray | None = None,
    substeps: int = 4,
) -> Prediction:
    """Predicted covariance of ``names`` from a log of ``force`` (K,) [N].

    The force is held on the samples ``t`` (K,) [s] from ``s0`` (4,), the readings have
    white noise ``noise`` (2,) [m, rad] (default: :func:`effective_noise` of the rig's
    sensors).
    """
    noise = effective_noise() if noise is None else np.asarray(noise, dtype=float)
    params = parameter_vector(model)
    smoothing = float(model.friction.smoothing)
    h, held = np.diff(t), np.asarray(force, dtype=float)[:-1]
    states = simulate_samples(params, smoothing, s0, held, h, substeps)
    A, B = trajectory_jacobians(params, smoothing, states, held, h, substeps)
    index = [PARAMETERS.index(n) for n in names]
    weights = 1.0 / noise**2
    P = parameter_rows(A, B[:, :, index], weights, block=100)
    covariance = np.einsum("ikc,c,jkc->ij", P, weights, P)
    return Prediction(tuple(names), covariance, states)


def multisine(
    t: np.ndarray, band: tuple[float, float] = (0.1, 5.0), rms: float = 1.0
) -> np.ndarray:
    """A plain multisine on the samples ``t`` (K,) [s], of root-mean-square ``rms`` [N].

    Equal amplitudes at every harmonic of ``1 / duration`` in ``band`` [Hz], Schroeder phases
    (a low crest factor).
    """
    duration = float(t[-1] - t[0])
    harmonics = np.arange(1, int(np.floor(band[1] * duration)) + 1)
    harmonics = harmonics[harmonics / duration >= band[0]]
    count = harmonics.size
    phases = -np.pi * np.arange(count) * (np.arange(count) + 1) / count
    tau = (t - t[0])[:, None]
    signal = np.sin(2 * np.pi * harmonics[None, :] / duration * tau + phases[None, :]).sum(axis=1)
    return signal * rms / np.sqrt(np.mean(signal**2))
