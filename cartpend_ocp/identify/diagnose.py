"""Warnings about an identification: what the data do not tell, and where the model is wrong.

Each warning is one line naming the parameter or the figure and the reason. A parameter is
flagged as not identified when its standard deviation exceeds half its value, when it sits on
its bound, when a Coulomb coefficient's velocity never reverses in the fitted part (then it is
only a constant force offset, inseparable from a bias of the force), or when two estimates are
nearly collinear. Model error shows as free-simulation errors well above the noise and as
residuals whose HAC standard deviations exceed the white-noise ones.
"""

from __future__ import annotations

import numpy as np

from cartpend_ocp.identify.estimate import Fit
from cartpend_ocp.identify.log import RigLog
from cartpend_ocp.identify.result import ParameterEstimate
from cartpend_ocp.identify.uncertainty import Covariance
from cartpend_ocp.identify.validate import Validation

RELATIVE_STD = 0.5
"""A parameter whose std exceeds this share of its value is not identified."""
CORRELATION = 0.95
"""Pairs of estimates more correlated than this are flagged."""
MODEL_ERROR = 2.0
"""Free-simulation errors above this many noise stds are flagged as model error."""
COLOURED = 2.0
"""HAC stds above this many Gauss-Newton ones are flagged."""
REVERSAL_SPEED = {"friction.cart_coulomb": (2, 0.01), "friction.pendulum_coulomb": (3, 0.05)}
"""Per Coulomb coefficient: the state index of its velocity and the speed [m/s, rad/s] that
must be exceeded on both sides of a reversal for it to count."""
MIN_REVERSALS = 2
SMOOTHING_SHIFT = 2.0
"""Estimates moving by more than this many stds when the smoothing triples are flagged."""


def identification_warnings(
    names: tuple[str, ...],
    estimates: tuple[ParameterEstimate, ...],
    cov: Covariance,
    fit: Fit,
    noise: np.ndarray,
    validation: Validation,
    log: RigLog,
) -> tuple[str, ...]:
    """Every warning about a fit of ``log`` (the fitted part)."""
    lines = [line for e in estimates for line in _parameter_warnings(e)]
    lines += _reversal_warnings(names, fit.states)
    lines += _correlation_warnings(names, cov.correlation)
    lines += _model_error_warnings(validation, noise)
    lines += _coloured_warnings(estimates)
    lines += _smoothing_warnings(estimates)
    if fit.max_gap > 1e-6:
        lines.append(f"the fit left shooting gaps up to {fit.max_gap:.2g}: it is not a simulation")
    return tuple(lines)


def _parameter_warnings(e: ParameterEstimate) -> list[str]:
    if e.value <= 1e-9 * max(abs(e.initial), 1.0):
        return [f"{e.name}: at its lower bound 0: not identified (or truly zero)"]
    if e.std > RELATIVE_STD * abs(e.value):
        return [
            f"{e.name}: not identified by this log (std {e.std:.2g} {e.unit} is "
            f"{100 * e.std / abs(e.value):.0f} % of the value {e.value:.3g})"
        ]
    return []


def count_reversals(velocity: np.ndarray, speed: float) -> int:
    """How often ``velocity`` goes from above ``speed`` to below ``-speed`` or back."""
    signs = np.sign(velocity) * (np.abs(velocity) > speed)
    signs = signs[signs != 0]
    return int(np.count_nonzero(signs[1:] != signs[:-1]))


def _reversal_warnings(names: tuple[str, ...], states: np.ndarray) -> list[str]:
    lines = []
    for name, (index, speed) in REVERSAL_SPEED.items():
        if name not in names:
            continue
        count = count_reversals(states[:, index], speed)
        if count < MIN_REVERSALS:
            what = "cart" if index == 2 else "pendulum"
            lines.append(
                f"{name}: the {what} reverses {count} times at more than {speed:g} "
                f"{'m/s' if index == 2 else 'rad/s'} in the fitted part: no Coulomb "
                "information beyond a constant force offset (excite with reversals)"
            )
    return lines


def _correlation_warnings(names: tuple[str, ...], correlation: np.ndarray) -> list[str]:
    lines = []
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            if abs(correlation[i, j]) > CORRELATION:
                lines.append(
                    f"{names[i]} and {names[j]}: correlated {correlation[i, j]:+.3f}: the log "
                    "hardly separates them"
                )
    return lines


def _model_error_warnings(validation: Validation, noise: np.ndarray) -> list[str]:
    worst = max(validation.parts, key=lambda p: max(p.ratio(noise)))
    ratio = worst.ratio(noise)
    if max(ratio) <= MODEL_ERROR:
        return []
    return [
        f"model error: the free simulation misses the readings on the {worst.name} part by "
        f"{ratio[0]:.1f} (x) and {ratio[1]:.1f} (theta) noise stds: the 95 % intervals "
        "cover the noise, not this error"
    ]


def _coloured_warnings(estimates: tuple[ParameterEstimate, ...]) -> list[str]:
    flagged = [e for e in estimates if e.robust_std > COLOURED * e.std]
    if not flagged:
        return []
    shown = ", ".join(f"{e.name} {e.robust_std / e.std:.1f}x" for e in flagged)
    return [f"coloured residuals: the HAC stds exceed the Gauss-Newton ones ({shown})"]


def _smoothing_warnings(estimates: tuple[ParameterEstimate, ...]) -> list[str]:
    flagged = [
        e
        for e in estimates
        if e.smoothing_shift is not None and abs(e.smoothing_shift) > SMOOTHING_SHIFT * e.std
    ]
    if not flagged:
        return []
    shown = ", ".join(f"{e.name} {abs(e.smoothing_shift) / e.std:.0f}" for e in flagged)
    return [
        "smoothed-friction model error: tripling the smoothing moves the estimates by "
        f"more than {SMOOTHING_SHIFT:g} stds ({shown} stds): ci95 covers the noise only, "
        "ci95_total adds the shift"
    ]
