"""Where the output-error fit starts: smoothed states and an equation-error estimate.

Velocities are not logged. A Savitzky-Golay filter (a local cubic fitted by least squares in a
sliding window) gives smoothed positions, velocities and accelerations from the encoder
readings; those make the initial guess of every shooting node. With them the equations of
motion are linear in the cart mass and the four friction coefficients, so an equation-error
least-squares fit gives the parameters' initial guess (biased by the filter's lag and noise,
15-20 % on the cart mass: a start, not an answer). The residual between the readings and the
smoothed positions gives the first estimate of the noise level.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cartpend_ocp.identify.discrete import PARAMETERS
from cartpend_ocp.identify.log import RigLog

WINDOW = 15
"""Samples on each side of the Savitzky-Golay window (31 samples, 0.155 s at 200 Hz)."""
ORDER = 3
"""Degree of the local polynomial."""
NOISE_FLOOR = (1e-6, 1e-5)
EQUATION_ERROR_PARAMETERS = (
    "cart_mass",
    "friction.cart_viscous",
    "friction.cart_coulomb",
    "friction.pendulum_viscous",
    "friction.pendulum_coulomb",
)
"""The parameters the equations of motion are linear in, in the order of the regressors."""
"""Smallest noise std assumed on x [m] and theta [rad] (a log of exact numbers has none)."""


@dataclass(frozen=True)
class Smoothed:
    """Savitzky-Golay estimates at the samples.

    ``value``, ``rate`` and ``accel`` (K, 2) for (x, theta) [m, rad; per s; per s^2], and
    ``noise`` (2,) the std of the readings about the smoothed positions [m, rad].
    """

    value: np.ndarray
    rate: np.ndarray
    accel: np.ndarray
    noise: np.ndarray

    @property
    def states(self) -> np.ndarray:
        """States (K, 4) ``(x, theta, dx, dtheta)``."""
        return np.column_stack([self.value, self.rate])


def savitzky_golay(values: np.ndarray, dt: float, window: int = WINDOW) -> np.ndarray:
    """Smoothed values, first and second derivatives (3, K) of ``values`` (K,).

    ``values`` are sampled every ``dt`` [s]; near the ends the polynomial of the first or
    last full window is used.
    """
    k = values.size
    n = min(window, (k - 1) // 2)
    offsets = np.arange(-n, n + 1)
    basis = np.vander(offsets, ORDER + 1, increasing=True)  # (2n+1, ORDER+1)
    coefficients = np.linalg.pinv(basis)  # polynomial coefficients from a window
    windows = np.lib.stride_tricks.sliding_window_view(values, 2 * n + 1)  # (k - 2n, 2n+1)
    poly = windows @ coefficients.T  # (k - 2n, ORDER+1)
    out = np.empty((3, k))
    out[:, n : k - n] = np.stack([poly[:, 0], poly[:, 1] / dt, 2 * poly[:, 2] / dt**2])
    for side, rows, local in (
        (0, slice(0, n), offsets[:n]),
        (-1, slice(k - n, k), offsets[n + 1 :]),
    ):
        c = poly[side]
        u = local.astype(float)
        out[0, rows] = c[0] + c[1] * u + c[2] * u**2 + c[3] * u**3
        out[1, rows] = (c[1] + 2 * c[2] * u + 3 * c[3] * u**2) / dt
        out[2, rows] = (2 * c[2] + 6 * c[3] * u) / dt**2
    return out


def smooth_log(log: RigLog) -> Smoothed:
    """Savitzky-Golay states of a log (its mean sample interval taken as the step)."""
    dt = float(np.mean(log.intervals))
    sx, st = savitzky_golay(log.x, dt), savitzky_golay(log.theta, dt)
    n = 2 * min(WINDOW, (log.samples - 1) // 2) + 1
    leverage = 1.0 - (ORDER + 1) / n  # share of the noise variance left in the residual
    noise = np.array(
        [
            max(np.std(log.x - sx[0]) / np.sqrt(leverage), NOISE_FLOOR[0]),
            max(np.std(log.theta - st[0]) / np.sqrt(leverage), NOISE_FLOOR[1]),
        ]
    )
    return Smoothed(
        value=np.column_stack([sx[0], st[0]]),
        rate=np.column_stack([sx[1], st[1]]),
        accel=np.column_stack([sx[2], st[2]]),
        noise=noise,
    )


def equation_error_guess(
    smoothed: Smoothed, log: RigLog, nominal: np.ndarray, smoothing: float
) -> np.ndarray:
    """Parameters (8,) with the cart mass and the frictions from an equation-error fit.

    The other entries, and any coefficient the fit makes negative or not finite, keep their
    ``nominal`` value (8,).
    """
    m, l, g = (nominal[PARAMETERS.index(n)] for n in ("pendulum_mass", "rod_length", "gravity"))
    theta, dtheta = smoothed.value[:, 1], smoothed.rate[:, 1]
    dx = smoothed.rate[:, 0]
    xdd, thdd = smoothed.accel[:, 0], smoothed.accel[:, 1]
    force = _midpoint_force(log)
    cart_rhs = force - m * xdd - m * l * np.cos(theta) * thdd + m * l * np.sin(theta) * dtheta**2
    cart = np.column_stack([xdd, dx, np.tanh(dx / smoothing)])
    pendulum_rhs = -(m * l * np.cos(theta) * xdd + m * l**2 * thdd - m * g * l * np.sin(theta))
    pendulum = np.column_stack([dtheta, np.tanh(dtheta / smoothing)])
    guess = np.array(nominal, dtype=float)
    fitted = np.concatenate([_lstsq(cart, cart_rhs), _lstsq(pendulum, pendulum_rhs)])
    for name, value in zip(EQUATION_ERROR_PARAMETERS, fitted, strict=True):
        index = PARAMETERS.index(name)
        if np.isfinite(value) and value > 0:
            guess[index] = value
    return guess


def _midpoint_force(log: RigLog) -> np.ndarray:
    """The force around each sample: the mean of the forces held before and after it."""
    force = log.force.copy()
    force[1:] = 0.5 * (log.force[:-1] + log.force[1:])
    return force


def _lstsq(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    scale = np.maximum(np.linalg.norm(a, axis=0), 1e-300)
    solution = np.linalg.lstsq(a / scale, b, rcond=None)[0]
    return solution / scale
