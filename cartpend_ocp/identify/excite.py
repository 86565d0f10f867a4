"""Experiment design: a force profile that makes the parameters identifiable, on the rail.

The profile is piecewise constant (pieces of ``hold`` seconds, within the force limit). It
maximises the log-determinant of the parameters' Fisher information (D-optimality, the
parameters scaled by their prior values) predicted on
the prior model, in one NLP solved by Ipopt with a limited-memory Hessian:

- the motion and its sensitivities ``S_k = d s_k / d p`` are propagated by RK4 on a grid of
  ``info_step`` seconds (a CasADi ``mapaccum``), the information summed over it and scaled to
  the log's sample rate (the start, at rest, taken as known);
- the cart stays ``rail_margin`` inside the rail for every plant variation (the prior with
  the cart mass and the frictions scaled: the profile runs open loop on a plant that is not
  the prior), and the pendulum within ``max_swing`` of hanging: each variation's states at
  the pieces' ends are variables joined by shooting gaps, so these limits are plain bounds
  (the Fisher information itself by single shooting: it depends on the forces alone);
- the root-mean-square force is held to the reference's (the same power).

The NLP is :class:`~cartpend_ocp.identify.design_nlp.DesignNLP`.

:func:`design_excitation` then predicts, at the log's full rate
(:func:`~cartpend_ocp.identify.information.predict`), the standard deviations of the design
and of a plain Schroeder multisine of the same root-mean-square force.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from cartpend_ocp.identify.design_nlp import TYPICAL, DesignNLP, varied
from cartpend_ocp.identify.discrete import (
    SEED_ESTIMATED,
    estimate_problem,
    parameter_vector,
    simulate_samples,
)
from cartpend_ocp.identify.information import Prediction, multisine, predict
from cartpend_ocp.physics.model import CartPendulum, Friction

BISECTIONS = 12
"""Bisection steps scaling a profile onto the rail (to 0.02 % of its amplitude)."""


@dataclass(frozen=True)
class ExcitationSettings:
    """Settings of :func:`design_excitation`.

    Attributes
    ----------
    duration : length of the profile [s].
    rate : sample rate of the log it is for [Hz].
    hold : length of each constant-force piece [s], a whole number of ``info_step``.
    info_step : step of the design's prediction grid [s] (RK4, two substeps).
    rail_margin : distance kept from the rail's ends [m].
    max_swing : largest ``|theta - pi|`` [rad].
    rms_force : root-mean-square force of the design and of its reference multisine [N];
        None: the most the multisine can have on the rail.
    force_fraction : share of the scenario's force limit the profile may use.
    estimate : the parameters to make identifiable.
    variations : plant variations the rail constraint holds for, as (cart mass factor,
        friction factor) pairs applied to the prior.
    band : frequency band of the reference multisine (the design's start) [Hz].
    max_iter : Ipopt iterations.
    smoothing : Coulomb smoothing of the design model [m/s or rad/s] (smooth sensitivities).
    fill_unknown_friction : design with typical values where the prior's friction is 0.
    jit : compile the information and its gradient to C (once per machine and structure,
        cached on disk; :mod:`~cartpend_ocp.identify.compiled`).
    print_level : Ipopt's output level.
    """

    duration: float = 20.0
    rate: float = 200.0
    hold: float = 0.1
    info_step: float = 0.02
    rail_margin: float = 0.1
    max_swing: float = 1.2
    rms_force: float | None = None
    force_fraction: float = 0.5
    estimate: tuple[str, ...] = SEED_ESTIMATED
    variations: tuple[tuple[float, float], ...] = ((1.0, 1.0), (0.85, 0.5), (1.15, 1.5))
    band: tuple[float, float] = (0.3, 5.0)
    max_iter: int = 200
    smoothing: float = 0.01
    fill_unknown_friction: bool = True
    jit: bool = False
    print_level: int = 0

    def __post_init__(self) -> None:
        problems = [
            f"{name}: must be > 0, got {value:g}"
            for name, value in (
                ("duration", self.duration),
                ("rate", self.rate),
                ("hold", self.hold),
                ("info_step", self.info_step),
                ("rms_force", 1.0 if self.rms_force is None else self.rms_force),
                ("max_iter", self.max_iter),
            )
            if not value > 0
        ]
        if not problems and abs(self.hold / self.info_step - self.steps_per_piece) > 1e-6:
            problems.append(f"hold: must be a multiple of {self.info_step:g} s, got {self.hold:g}")
        if not problems and self.pieces < 2:
            problems.append(f"duration: must hold at least two pieces of {self.hold:g} s")
        if not 0 < self.force_fraction <= 1:
            problems.append(f"force_fraction: must lie in (0, 1], got {self.force_fraction:g}")
        if estimate_problem(self.estimate):
            problems.append(estimate_problem(self.estimate))
        if problems:
            raise ValueError("\n".join(problems))

    @property
    def steps_per_piece(self) -> int:
        """Prediction steps per force piece."""
        return int(round(self.hold / self.info_step))

    @property
    def pieces(self) -> int:
        """Number of force pieces."""
        return int(round(self.duration / self.hold))


@dataclass(frozen=True, eq=False)
class Excitation:
    """A designed force profile and what it is predicted to tell.

    Attributes
    ----------
    t : (K,) sample times [s].
    force : (K,) force held on ``[t_k, t_k+1)`` [N].
    design : predicted uncertainty of the profile on the prior model.
    reference_force : (K,) the plain multisine of the same root-mean-square force [N].
    reference : its predicted uncertainty.
    rail_margins : least distance of the cart to the rail's ends [m] under the design, per
        plant variation (negative: off the rail).
    reference_rail_margins : the same under the reference.
    solver_status : Ipopt's return status of the design NLP (it usually stops at its
        iteration cap: the profile is then its last iterate, repaired).
    iterations : Ipopt iterations.
    shrink : the factor the NLP's profile was scaled by to keep every variation half the
        margin inside the rail when simulated at the log's rate (1: not scaled; the profile
        is first scaled to the reference's power if the NLP stopped above it).
    seconds : wall time of the design [s].
    prior : the model it was designed on.
    """

    t: np.ndarray
    force: np.ndarray
    design: Prediction
    reference_force: np.ndarray
    reference: Prediction
    rail_margins: tuple[float, ...]
    reference_rail_margins: tuple[float, ...]
    solver_status: str
    iterations: int
    shrink: float
    seconds: float
    prior: CartPendulum = field(repr=False)
    start: np.ndarray = field(default_factory=lambda: np.zeros(4), repr=False)

    @property
    def status(self) -> str:
        """``designed`` (a finite profile on the rail for every variation) or ``failed``."""
        finite = bool(np.all(np.isfinite(self.force)) and np.all(np.isfinite(self.design.std)))
        on_rail = min(self.rail_margins) >= 0.0
        return "designed" if finite and on_rail and self.shrink > 0 else "failed"

    @property
    def std_ratio(self) -> np.ndarray:
        """Design std over the reference's (n,): below 1 the design tells more."""
        return self.design.std / self.reference.std

    @property
    def rms_force(self) -> float:
        """Root-mean-square force of the design [N]."""
        return float(np.sqrt(np.mean(self.force[:-1] ** 2)))

    def to_csv(self) -> str:
        """The ``t,F`` profile for the rig (``F`` held on ``[t_k, t_k+1)``)."""
        return profile_csv(self.t, self.force)

    def reference_csv(self) -> str:
        """The reference multisine as ``t,F``."""
        return profile_csv(self.t, self.reference_force)

    def to_json(self) -> dict:
        """A summary: predicted stds of both profiles, their ratio, margins, forces."""
        names = self.design.names
        return {
            "status": self.status,
            "solver_status": self.solver_status,
            "iterations": self.iterations,
            "shrink": self.shrink,
            "seconds": self.seconds,
            "duration": float(self.t[-1] - self.t[0]),
            "samples": int(self.t.size),
            "start": {"x": float(self.start[0]), "theta": float(self.start[1])},
            "rms_force": self.rms_force,
            "max_abs_force": float(np.max(np.abs(self.force))),
            "reference_rms_force": float(np.sqrt(np.mean(self.reference_force[:-1] ** 2))),
            "rail_margins": list(self.rail_margins),
            "reference_rail_margins": list(self.reference_rail_margins),
            "predicted_std": dict(zip(names, self.design.std.tolist(), strict=True)),
            "multisine_std": dict(zip(names, self.reference.std.tolist(), strict=True)),
            "std_ratio": dict(zip(names, self.std_ratio.tolist(), strict=True)),
        }


def profile_csv(t: np.ndarray, force: np.ndarray) -> str:
    """``t,F`` text of a force profile: times (K,) [s] to the microsecond, forces (K,) [N]."""
    rows = "".join(f"{a:.6f},{b:.6g}\n" for a, b in zip(t, force, strict=True))
    return "t,F\n" + rows


def design_excitation(
    prior: CartPendulum,
    rail: tuple[float, float],
    force_limit: float,
    settings: ExcitationSettings | None = None,
    s0: np.ndarray | None = None,
) -> Excitation:
    """Design a profile for ``prior`` on ``rail`` [m] within ``force_limit`` [N].

    A friction coefficient of 0 in the prior is taken as unknown and replaced by a typical
    value of the rig's kind (:func:`with_typical_friction`) unless
    ``settings.fill_unknown_friction`` is off: designed on a frictionless cart, a profile is
    scaled down to what a free mass can take on the rail, which does not move the real cart
    (a few millimetres of travel).

    The power: ``settings.rms_force``, or else the largest root-mean-square force of the plain
    multisine that keeps every plant variation half the margin inside the rail; the design is
    held to it and compared with that multisine. ``s0`` defaults to rest, hanging,
    at the rail's centre.
    """
    started = time.perf_counter()
    settings = settings or ExcitationSettings()
    if settings.fill_unknown_friction:
        prior = with_typical_friction(prior)
    s0 = np.array([0.5 * (rail[0] + rail[1]), np.pi, 0.0, 0.0]) if s0 is None else s0
    limit = settings.force_fraction * force_limit
    t = np.arange(int(round(settings.duration * settings.rate)) + 1) / settings.rate
    plain = multisine(t, settings.band, 1.0)
    if settings.rms_force is None:
        top = limit / np.max(np.abs(plain))
        reference_force = _on_the_rail(prior, t, top * plain, s0, rail, settings)[0]
    else:
        reference_force = settings.rms_force * plain
    power = float(np.sqrt(np.mean(reference_force[:-1] ** 2)))
    design_model = prior.with_(friction=_with_smoothing(prior, settings.smoothing))
    nlp = DesignNLP(design_model, rail, limit, power, settings, s0)
    pieces, status, iterations = nlp.solve(nlp.initial_guess(reference_force, t))
    pieces = pieces * min(1.0, power / float(np.sqrt(np.mean(pieces**2))))
    force, shrink = _on_the_rail(prior, t, _held(pieces, t, settings.hold), s0, rail, settings)
    variations = [varied(prior, v) for v in settings.variations]
    return Excitation(
        t=t,
        force=force,
        design=predict(prior, t, force, s0, settings.estimate),
        reference_force=reference_force,
        reference=predict(prior, t, reference_force, s0, settings.estimate),
        rail_margins=tuple(_rail_margin(m, t, force, s0, rail) for m in variations),
        reference_rail_margins=tuple(
            _rail_margin(m, t, reference_force, s0, rail) for m in variations
        ),
        solver_status=status,
        iterations=iterations,
        shrink=shrink,
        seconds=time.perf_counter() - started,
        prior=prior,
        start=s0,
    )


def _held(pieces: np.ndarray, t: np.ndarray, hold: float) -> np.ndarray:
    """The pieces' forces at the samples ``t`` (each piece held for ``hold`` seconds)."""
    return pieces[np.minimum((t / hold + 1e-9).astype(int), pieces.size - 1)]


def _on_the_rail(
    prior: CartPendulum,
    t: np.ndarray,
    force: np.ndarray,
    s0: np.ndarray,
    rail: tuple[float, float],
    settings: ExcitationSettings,
) -> tuple[np.ndarray, float]:
    """``force`` (K,) scaled down, if needed, until every variation keeps the rail.

    The largest share (by bisection) with which every variation's simulated cart keeps half
    the margin from the rail's ends at the log's rate; returns the scaled force and the share.
    """
    variations = [varied(prior, v) for v in settings.variations]

    def on_rail(factor: float) -> bool:
        margins = [_rail_margin(m, t, factor * force, s0, rail) for m in variations]
        return min(margins) >= 0.5 * settings.rail_margin

    if on_rail(1.0):
        return force, 1.0
    low, high = 0.0, 1.0
    for _ in range(BISECTIONS):
        mid = 0.5 * (low + high)
        low, high = (mid, high) if on_rail(mid) else (low, mid)
    return low * force, low


def with_typical_friction(model: CartPendulum) -> CartPendulum:
    """The model with each friction coefficient that is 0 replaced by a typical one.

    The typical values are :data:`~cartpend_ocp.identify.design_nlp.TYPICAL`.
    """
    f = model.friction
    values = {
        name: getattr(f, name) or TYPICAL[f"friction.{name}"]
        for name in ("cart_viscous", "cart_coulomb", "pendulum_viscous", "pendulum_coulomb")
    }
    return model.with_(friction=replace(f, **values))


def _with_smoothing(model: CartPendulum, smoothing: float) -> Friction:
    """The model's friction with at least ``smoothing`` [m/s or rad/s]."""
    return replace(model.friction, smoothing=max(float(model.friction.smoothing), smoothing))


def _rail_margin(
    model: CartPendulum,
    t: np.ndarray,
    force: np.ndarray,
    s0: np.ndarray,
    rail: tuple[float, float],
) -> float:
    """Least distance of the simulated cart to the rail's ends [m] (RK4, 4 substeps)."""
    states = simulate_samples(
        parameter_vector(model), float(model.friction.smoothing), s0, force[:-1], np.diff(t), 4
    )
    return float(np.min(np.minimum(states[:, 0] - rail[0], rail[1] - states[:, 0])))
