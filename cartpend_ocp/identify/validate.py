"""Validation: the estimated model simulated freely against the log, on both of its parts.

The fit uses the first part of the log; the rest is held back. The model with the estimates
is simulated freely (one RK4 run, not by multiple shooting) from the fitted initial state over
the whole log. (The fit closes every shooting gap, so on the fitted part this run is the fit
itself, and on the held-back part it continues from the fitted state at the split.) The
figures are root-mean-square errors against the readings, next to the noise level: errors
near the noise mean the model explains the data; errors well above it mean model error that
the statistical intervals do not cover.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cartpend_ocp.identify.discrete import MEASURED, simulate_samples
from cartpend_ocp.identify.log import RigLog


@dataclass(frozen=True)
class PartFit:
    """Root-mean-square errors of one part of the log.

    Attributes
    ----------
    name : ``fit`` or ``held_out``.
    start, stop : sample range ``[start, stop)``.
    seconds : its duration [s].
    rms_x : simulated minus measured x [m].
    rms_theta : simulated minus measured theta [rad].
    """

    name: str
    start: int
    stop: int
    seconds: float
    rms_x: float
    rms_theta: float

    def ratio(self, noise: np.ndarray) -> tuple[float, float]:
        """The errors in units of the noise std (x, theta)."""
        return self.rms_x / float(noise[0]), self.rms_theta / float(noise[1])


@dataclass(frozen=True, eq=False)
class Validation:
    """The free simulations of the estimated model and their errors.

    Attributes
    ----------
    split : first held-back sample (the log's length when nothing is held back).
    simulated : (K, 4) free run from the fitted initial state over the whole log.
    parts : the free run's errors on the fitted part and on the held-back part (if any).
    """

    split: int
    simulated: np.ndarray
    parts: tuple[PartFit, ...]

    @property
    def held_out(self) -> PartFit | None:
        """The errors on the held-back part, or None when nothing was held back."""
        return self.parts[1] if len(self.parts) > 1 else None


def split_index(samples: int, validate_fraction: float) -> int:
    """First held-back sample: the last ``validate_fraction`` of ``samples`` is held back."""
    if not 0.0 <= validate_fraction < 1.0:
        raise ValueError(f"validate_fraction: must lie in [0, 1), got {validate_fraction:g}")
    return samples - int(np.floor(validate_fraction * samples))


def validate(
    log: RigLog,
    params: np.ndarray,
    smoothing: float,
    fitted_states: np.ndarray,
    substeps: int,
) -> Validation:
    """Simulate the estimated model freely over ``log`` and measure the errors.

    Parameters
    ----------
    log : the whole log.
    params : (8,) parameter values with the estimates.
    smoothing : the estimator's Coulomb smoothing.
    fitted_states : (split, 4) the fitted node states of the first part.
    substeps : RK4 steps per sample (the estimator's).
    """
    split = fitted_states.shape[0]
    force, h = log.force[:-1], log.intervals
    simulated = simulate_samples(params, smoothing, fitted_states[0], force, h, substeps)
    parts = [_part_fit("fit", log, simulated, 0, split)]
    if split < log.samples:
        parts.append(_part_fit("held_out", log, simulated, split, log.samples))
    return Validation(split, simulated, tuple(parts))


def _part_fit(name: str, log: RigLog, states: np.ndarray, start: int, stop: int) -> PartFit:
    """Errors of the simulated ``states`` (K, 4) on samples ``[start, stop)``."""
    error = states[start:stop, list(MEASURED)] - log.measured[start:stop]
    rms = np.sqrt(np.mean(error**2, axis=0))
    return PartFit(
        name=name,
        start=start,
        stop=stop,
        seconds=float(log.t[stop - 1] - log.t[start]),
        rms_x=float(rms[0]),
        rms_theta=float(rms[1]),
    )
