"""Identify the rig from a log: :func:`identify` (log and scenario in, a result out).

The steps: check the log against what is asked (:func:`~cartpend_ocp.identify.log.check_log`),
hold back the last part for validation, smooth the readings and fit the equations of motion
by equation error for a start (:mod:`~cartpend_ocp.identify.initial`), solve the output-error
multiple-shooting NLP (:mod:`~cartpend_ocp.identify.estimate`), weight the residuals by the
noise level found and solve again when it moved, then the covariance
(:mod:`~cartpend_ocp.identify.uncertainty`), the free simulations
(:mod:`~cartpend_ocp.identify.validate`) and the warnings (:mod:`~cartpend_ocp.identify.diagnose`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from cartpend_ocp.identify.diagnose import identification_warnings
from cartpend_ocp.identify.discrete import (
    PARAMETERS,
    SEED_ESTIMATED,
    UNITS,
    estimate_problem,
    parameter_vector,
    trajectory_jacobians,
)
from cartpend_ocp.identify.estimate import Fit, FitData, ProblemCache, Structure
from cartpend_ocp.identify.initial import equation_error_guess, smooth_log
from cartpend_ocp.identify.log import RigLog, check_log, rail_problems
from cartpend_ocp.identify.result import (
    FitSettings,
    IdentificationResult,
    ParameterEstimate,
)
from cartpend_ocp.identify.uncertainty import Covariance, covariance, interval95
from cartpend_ocp.identify.validate import split_index, validate
from cartpend_ocp.scenario.schema import Scenario

ESTIMATOR_SMOOTHING = 1e-3
"""Largest Coulomb smoothing of the estimator [m/s or rad/s]: the planner's when smaller.
With the planner's 0.01 the pendulum frictions come out 20-30 % off a near-sign() plant."""
REWEIGHT_TOLERANCE = 0.25
"""Solve again when the noise ratio x/theta found moved by more than this share from the one
the fit was weighted by (the weights change the estimate's efficiency, not its consistency:
the covariance is right for any weights)."""
MAX_PASSES = 3
"""Fits at most (the first and two re-weighted)."""
SMOOTHING_FACTOR = 3.0
"""The smoothing check fits again with the friction smoothing this many times larger."""


@dataclass(frozen=True)
class IdentifySettings:
    """Settings of :func:`identify`.

    Attributes
    ----------
    estimate : dotted names of the parameters to estimate (the rest held at the scenario's).
    smoothing : Coulomb smoothing of the estimator's model [m/s or rad/s]; None: the
        scenario's, at most :data:`ESTIMATOR_SMOOTHING`.
    substeps : RK4 steps per sample interval.
    hessian : ``auto`` (Gauss-Newton, then the exact Hessian from where it stopped if it did
        not converge within ``gauss_newton_iterations``), ``gauss-newton`` or ``exact``.
    gauss_newton_iterations : Gauss-Newton iterations before ``auto`` switches.
    validate_fraction : share of the log held back for validation, in [0, 1).
    max_iter : Ipopt iterations per pass.
    allow_off_rail : fit a log whose cart leaves the rail (warned) instead of refusing it.
    jit : compile the interval functions to C (once per machine and estimated set, cached on
        disk: :mod:`~cartpend_ocp.identify.compiled`); ignored without a C compiler.
    smoothing_check : fit again with the friction smoothing tripled and report how far each
        estimate moves: the model error of smoothing a near-sign() Coulomb friction, which the
        statistical intervals do not cover.
    """

    estimate: tuple[str, ...] = SEED_ESTIMATED
    smoothing: float | None = None
    substeps: int = 4
    hessian: str = "auto"
    gauss_newton_iterations: int = 20
    validate_fraction: float = 0.25
    max_iter: int = 200
    allow_off_rail: bool = False
    jit: bool = False
    smoothing_check: bool = True

    def __post_init__(self) -> None:
        problem = estimate_problem(self.estimate)
        if problem:
            raise ValueError(problem)
        if self.hessian not in ("auto", "gauss-newton", "exact"):
            raise ValueError(f"hessian: must be auto, gauss-newton or exact, got {self.hessian!r}")
        if self.smoothing is not None and not self.smoothing > 0:
            raise ValueError(f"smoothing: must be > 0, got {self.smoothing:g}")
        if self.substeps < 1:
            raise ValueError(f"substeps: must be >= 1, got {self.substeps}")
        split_index(100, self.validate_fraction)  # refuses a fraction outside [0, 1)

    def smoothing_for(self, scenario: Scenario) -> float:
        """The estimator's smoothing for a scenario."""
        if self.smoothing is not None:
            return self.smoothing
        return min(scenario.model.friction.smoothing, ESTIMATOR_SMOOTHING)


def identify(
    log: RigLog,
    scenario: Scenario,
    settings: IdentifySettings | None = None,
    cache: ProblemCache | None = None,
) -> IdentificationResult:
    """Estimate ``settings.estimate`` from ``log``, holding the rest at the scenario's values.

    Raises
    ------
    LogError
        When the log cannot give the fit (too few samples, a wrapped angle, the cart off the
        rail unless allowed): one line per problem with the line number.
    """
    started = time.perf_counter()
    settings = settings or IdentifySettings()
    check_log(
        log,
        n_estimated=len(settings.estimate),
        rail=scenario.limits.rail,
        fit_fraction=1.0 - settings.validate_fraction,
        allow_off_rail=settings.allow_off_rail,
    )
    split = split_index(log.samples, settings.validate_fraction)
    fitted = log.part(0, split)
    smoothing = settings.smoothing_for(scenario)
    cache = cache or ProblemCache()
    fits, weights, guess = _fit(fitted, scenario, settings, smoothing, cache)
    fit = fits[-1]
    noise = _noise(fit.residuals, len(settings.estimate))
    cov = _covariance(fit, fitted, settings, smoothing, weights)
    validation = validate(log, fit.params, smoothing, fit.states, settings.substeps)
    shift = _smoothing_shift(fit, fitted, settings, smoothing, weights, cache)
    estimates = _estimates(settings.estimate, fit.params, guess, cov, shift)
    status, message = _status(fit, cov)
    warnings = identification_warnings(
        settings.estimate, estimates, cov, fit, noise, validation, fitted
    ) + tuple(rail_problems(log, scenario.limits.rail))
    return IdentificationResult(
        status=status,
        message=message,
        estimates=estimates,
        correlation=cov.correlation,
        params=fit.params,
        residual_rms=tuple(float(v) for v in np.sqrt(np.mean(fit.residuals**2, axis=0))),
        noise=tuple(float(v) for v in noise),
        log=log,
        fitted_states=fit.states,
        validation=validation,
        samples=log.samples,
        seconds=time.perf_counter() - started,
        iterations=sum(f.iterations for f in fits),
        warnings=warnings,
        settings=FitSettings(
            smoothing, settings.substeps, settings.hessian, settings.validate_fraction
        ),
    )


def _fit(
    log: RigLog,
    scenario: Scenario,
    settings: IdentifySettings,
    smoothing: float,
    cache: ProblemCache,
) -> tuple[list[Fit], np.ndarray, np.ndarray]:
    """The output-error fits, re-weighted by the noise found until the weights settle.

    Returns the fits, the last one's weights (2,) of the squared x and theta residuals and
    the equation-error start (8,).
    """
    smoothed = smooth_log(log)
    nominal = parameter_vector(scenario.model.to_model())
    guess = equation_error_guess(smoothed, log, nominal, smoothing)
    noise, states, params, fits = smoothed.noise, smoothed.states, guess, []
    for _ in range(MAX_PASSES):
        data = FitData(
            log.measured, log.force[:-1], log.intervals, params, smoothing, noise, states
        )
        fits.extend(_solve(data, settings, cache))
        fit = fits[-1]
        found = _noise(fit.residuals, len(settings.estimate))
        moved = abs((found[0] / found[1]) / (noise[0] / noise[1]) - 1.0)
        if not fit.converged or moved <= REWEIGHT_TOLERANCE:
            break
        noise, states, params = found, fit.states, fit.params
    return fits, 1.0 / noise**2, guess


def _solve(data: FitData, settings: IdentifySettings, cache: ProblemCache) -> list[Fit]:
    """One pass: the solves it took (with ``auto``, Gauss-Newton and maybe the exact one)."""
    K, names, substeps = data.measured.shape[0], settings.estimate, settings.substeps
    jit = settings.jit
    if settings.hessian != "auto":
        structure = Structure(K, names, substeps, settings.hessian, settings.max_iter, jit)
        return [cache.get(structure).solve(data)]
    first = Structure(K, names, substeps, "gauss-newton", settings.gauss_newton_iterations, jit)
    fit = cache.get(first).solve(data)
    if fit.converged:
        return [fit]
    exact = Structure(K, names, substeps, "exact", settings.max_iter, jit)
    again = replace(data, params=fit.params, states=fit.states)
    return [fit, cache.get(exact).solve(again)]


def _noise(residuals: np.ndarray, n_estimated: int) -> np.ndarray:
    """Noise std (2,) from residuals (K, 2), each channel's share of the unknowns taken off."""
    dof = residuals.shape[0] - 0.5 * (4 + n_estimated)
    return np.sqrt(np.sum(residuals**2, axis=0) / dof)


def _covariance(
    fit: Fit, log: RigLog, settings: IdentifySettings, smoothing: float, weights: np.ndarray
) -> Covariance:
    A, B = trajectory_jacobians(
        fit.params, smoothing, fit.states, log.force[:-1], log.intervals, settings.substeps
    )
    index = [PARAMETERS.index(name) for name in settings.estimate]
    return covariance(A, B[:, :, index], fit.residuals, weights)


def _smoothing_shift(
    fit: Fit,
    log: RigLog,
    settings: IdentifySettings,
    smoothing: float,
    weights: np.ndarray,
    cache: ProblemCache,
) -> np.ndarray | None:
    """How far the estimates (8,) move when the friction smoothing grows.

    The fit is solved again from its solution with the smoothing :data:`SMOOTHING_FACTOR`
    times larger; None when not asked for or when either fit did not converge.
    """
    if not settings.smoothing_check or not fit.converged:
        return None
    data = FitData(
        log.measured,
        log.force[:-1],
        log.intervals,
        fit.params,
        SMOOTHING_FACTOR * smoothing,
        1.0 / np.sqrt(weights),
        fit.states,
    )
    again = _solve(data, settings, cache)[-1]
    return again.params - fit.params if again.converged else None


def _estimates(
    names: tuple[str, ...],
    params: np.ndarray,
    initial: np.ndarray,
    cov: Covariance,
    shift: np.ndarray | None,
) -> tuple[ParameterEstimate, ...]:
    out = []
    for j, name in enumerate(names):
        i = PARAMETERS.index(name)
        value, std = float(params[i]), float(cov.std[j])
        moved = None if shift is None else float(shift[i])
        out.append(
            ParameterEstimate(
                name=name,
                value=value,
                std=std,
                ci95=interval95(value, std),
                robust_std=float(cov.robust_std[j]),
                initial=float(initial[i]),
                unit=UNITS[name],
                smoothing_shift=moved,
            )
        )
    return tuple(out)


def _status(fit: Fit, cov: Covariance) -> tuple[str, str]:
    if not fit.converged:
        return "failed", f"the fit did not converge (Ipopt: {fit.status})"
    if not np.all(np.isfinite(cov.gauss_newton)):
        return "failed", "the fit converged but its covariance is not finite"
    return "identified", (
        f"converged in {fit.iterations} iterations, {fit.hessian} Hessian (Ipopt: {fit.status})"
    )
