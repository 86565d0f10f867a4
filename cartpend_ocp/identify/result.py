"""What an identification returns: the result, its JSON body, the identified scenario.

The files made from them are described in ``docs/identification.md``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from cartpend_ocp.identify.discrete import PARAMETERS, UNITS
from cartpend_ocp.identify.log import RigLog
from cartpend_ocp.identify.uncertainty import interval95
from cartpend_ocp.identify.validate import PartFit, Validation
from cartpend_ocp.scenario.loading import parse_scenario
from cartpend_ocp.scenario.schema import Scenario

Status = Literal["identified", "failed"]
IDENTIFIED_SUFFIX = "-identified"
"""Appended to the name of an identified scenario."""


@dataclass(frozen=True)
class ParameterEstimate:
    """One estimated parameter.

    Attributes
    ----------
    name : dotted scenario key (``cart_mass``, ``friction.cart_coulomb``...).
    value : the estimate [SI unit of the parameter].
    std : standard deviation (Gauss-Newton, scaled by the residual variance).
    ci95 : the 95 % interval ``value -/+ 1.96 std``.
    robust_std : standard deviation from the HAC covariance (valid with coloured residuals).
    initial : where the fit started (the equation-error estimate).
    unit : the SI unit.
    smoothing_shift : how far the estimate moves when the estimator's friction smoothing
        triples (None when not checked): a measure of the smoothed model's bias.
    """

    name: str
    value: float
    std: float
    ci95: tuple[float, float]
    robust_std: float
    initial: float
    unit: str
    smoothing_shift: float | None = None

    @property
    def total_std(self) -> float:
        """``sqrt(robust_std^2 + smoothing_shift^2)``: the HAC std and the smoothing's shift.

        The shift is added as a systematic component (without a smoothing check the robust
        std alone).
        """
        shift = self.smoothing_shift or 0.0
        return float(np.hypot(self.robust_std, shift))

    def to_dict(self) -> dict[str, Any]:
        """The ``identification.json`` entry."""
        return {
            "value": self.value,
            "std": self.std,
            "ci95": list(self.ci95),
            "robust_std": self.robust_std,
            "smoothing_shift": self.smoothing_shift,
            "total_std": self.total_std,
            "ci95_total": list(interval95(self.value, self.total_std)),
            "initial": self.initial,
            "unit": self.unit,
        }


@dataclass(frozen=True)
class FitSettings:
    """How the fit was made (recorded in the result).

    Attributes
    ----------
    smoothing : the estimator's Coulomb smoothing [m/s or rad/s].
    substeps : RK4 steps per sample interval.
    hessian : ``gauss-newton`` or ``exact``.
    validate_fraction : share of the log held back for validation.
    """

    smoothing: float
    substeps: int
    hessian: str
    validate_fraction: float


@dataclass(frozen=True, eq=False)
class IdentificationResult:
    """The outcome of :func:`~cartpend_ocp.identify.api.identify`.

    Attributes
    ----------
    status : ``identified`` (Ipopt converged, uncertainty finite) or ``failed``.
    message : one line saying what happened.
    estimates : the estimated parameters, in the order asked.
    correlation : (n, n) correlation matrix of the estimates.
    params : (8,) every parameter of :data:`~cartpend_ocp.identify.discrete.PARAMETERS`
        (estimated or held) [SI units].
    residual_rms : rms of the fit's residuals (x [m], theta [rad]) on the fitted part.
    noise : noise std the residuals were weighted by (x [m], theta [rad]).
    log : the log.
    fitted_states : (split, 4) the fitted node states of the first part.
    validation : the free simulations and their errors.
    samples : samples in the log.
    seconds : wall time of the whole identification [s].
    iterations : Ipopt iterations, all passes.
    warnings : what the user should know (parameters not identified, model error...).
    settings : how the fit was made.
    """

    status: Status
    message: str
    estimates: tuple[ParameterEstimate, ...]
    correlation: np.ndarray
    params: np.ndarray
    residual_rms: tuple[float, float]
    noise: tuple[float, float]
    log: RigLog
    fitted_states: np.ndarray
    validation: Validation
    samples: int
    seconds: float
    iterations: int
    warnings: tuple[str, ...]
    settings: FitSettings

    @property
    def names(self) -> tuple[str, ...]:
        """Dotted names of the estimated parameters."""
        return tuple(e.name for e in self.estimates)

    def estimate(self, name: str) -> ParameterEstimate:
        """The estimate of the parameter ``name``."""
        return self.estimates[self.names.index(name)]

    def to_json(self) -> dict[str, Any]:
        """The ``identification.json`` body (``docs/identification.md`` and more)."""
        noise = np.array(self.noise)
        return {
            "status": self.status,
            "message": self.message,
            "log": self.log.source,
            "estimates": {e.name: e.to_dict() for e in self.estimates},
            "held": {
                name: float(self.params[i])
                for i, name in enumerate(PARAMETERS)
                if name not in self.names
            },
            "correlation": {
                "names": list(self.names),
                "matrix": np.round(self.correlation, 6).tolist(),
            },
            "residual_rms": {"x": self.residual_rms[0], "theta": self.residual_rms[1]},
            "noise": {"x": self.noise[0], "theta": self.noise[1]},
            "samples": self.samples,
            "fitted_samples": self.validation.split,
            "seconds": self.seconds,
            "iterations": self.iterations,
            "validation": _validation_json(self.validation, noise, self.settings),
            "warnings": list(self.warnings),
            "estimator": {
                "smoothing": self.settings.smoothing,
                "substeps": self.settings.substeps,
                "hessian": self.settings.hessian,
            },
        }


def _validation_json(validation: Validation, noise: np.ndarray, settings: FitSettings) -> dict:
    out: dict[str, Any] = {"validate_fraction": settings.validate_fraction}
    for part in validation.parts:
        out[part.name] = _part_json(part, noise)
    return out


def _part_json(part: PartFit, noise: np.ndarray) -> dict[str, Any]:
    ratio = part.ratio(noise)
    return {
        "samples": part.stop - part.start,
        "seconds": part.seconds,
        "rms_x": part.rms_x,
        "rms_theta": part.rms_theta,
        "rms_x_over_noise": ratio[0],
        "rms_theta_over_noise": ratio[1],
    }


def identified_scenario(scenario: Scenario, result: IdentificationResult) -> Scenario:
    """The scenario with the estimates in ``model`` (validated, solvable as it is).

    Its name gains ``-identified`` (a plan of it does not overwrite the nominal one's run
    directory). The planner's friction smoothing is kept: the estimates are physical
    coefficients, the smoothing a property of the planner's transcription.
    """
    data = scenario.to_dict()
    data["name"] = f"{scenario.name}{IDENTIFIED_SUFFIX}"
    for estimate in result.estimates:
        section = data["model"]
        *parents, key = estimate.name.split(".")
        for parent in parents:
            section = section[parent]
        section[key] = max(float(estimate.value), 0.0)
    return parse_scenario(data)


def identified_yaml(scenario: Scenario, result: IdentificationResult) -> str:
    """``identified.yaml``: :func:`identified_scenario` as YAML, the provenance on top.

    The comment lines name the log, the status and each estimate with its std.
    """
    lines = [f"# identified from {result.log.source}: status {result.status}"]
    for e in result.estimates:
        lines.append(f"#   {e.name} = {e.value:.6g} {e.unit} (std {e.std:.2g})")
    return "\n".join(lines) + "\n" + identified_scenario(scenario, result).to_yaml()


def unit(name: str) -> str:
    """The SI unit of a parameter."""
    return UNITS[name]
