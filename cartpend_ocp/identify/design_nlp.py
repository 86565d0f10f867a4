"""The D-optimal design NLP of :mod:`~cartpend_ocp.identify.excite`.

Variables: the force pieces and, per plant variation, the states at the pieces' ends
(multiple shooting, so the rail and the swing are plain bounds on them). Objective: minus the
log-determinant of the scaled parameters' Fisher information along the prior's motion, by
single shooting. Constraints: the variations' shooting gaps, and the root-mean-square force
at most the reference's.

The information and its gradient (where the time goes) take the prior's numbers as inputs,
so their code depends only on the number of pieces, the steps per piece and the estimated
parameters: with ``jit`` it is compiled once per such structure and loaded after
(:func:`~cartpend_ocp.identify.compiled.compiled`).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import casadi as ca
import numpy as np

from cartpend_ocp.identify.compiled import compiled
from cartpend_ocp.identify.discrete import (
    PARAMETERS,
    parameter_vector,
    sample_step,
    step_jacobian,
)
from cartpend_ocp.identify.information import effective_noise
from cartpend_ocp.physics.model import CartPendulum, Friction

TYPICAL = {
    "cart_mass": 1.0,
    "pendulum_mass": 0.2,
    "rod_length": 0.3,
    "gravity": 9.81,
    "friction.cart_viscous": 1.0,
    "friction.cart_coulomb": 0.5,
    "friction.pendulum_viscous": 1e-3,
    "friction.pendulum_coulomb": 2e-3,
}
"""Parameter scales where the prior value is zero (the information is scaled by them)."""
IPOPT_OPTIONS = {
    "sb": "yes",
    "hessian_approximation": "limited-memory",
    "tol": 1e-6,
    "acceptable_tol": 1e-4,
    "acceptable_iter": 5,
}
"""Ipopt options of the design (a limited-memory Hessian: the exact one is dense and costly)."""


def varied(model: CartPendulum, variation: tuple[float, float]) -> CartPendulum:
    """The model with its cart mass and its four frictions scaled by ``(mass, friction)``."""
    mass, friction = variation
    f = model.friction
    scaled = Friction(
        cart_viscous=friction * f.cart_viscous,
        cart_coulomb=friction * f.cart_coulomb,
        pendulum_viscous=friction * f.pendulum_viscous,
        pendulum_coulomb=friction * f.pendulum_coulomb,
        smoothing=f.smoothing,
    )
    return model.with_(cart_mass=mass * model.cart_mass, friction=scaled)


@dataclass(frozen=True)
class InformationStructure:
    """What the information's code depends on.

    Attributes
    ----------
    pieces : number of constant-force pieces.
    steps_per_piece : RK4 prediction steps per piece.
    index : indices into :data:`~cartpend_ocp.identify.discrete.PARAMETERS` of the
        estimated parameters.
    """

    pieces: int
    steps_per_piece: int
    index: tuple[int, ...]


def information_inputs(
    model: CartPendulum, s0: np.ndarray, step: float, rate: float, index: tuple[int, ...]
) -> np.ndarray:
    """The information's numeric inputs: the prior, its start, the step, scales and weights.

    ``(params[8], eps, s0[4], h, scale[n], weights[2])``: the prior's parameters and
    smoothing, the start (4,), the prediction step ``h`` [s], the parameters' scales (their
    prior values, or :data:`TYPICAL` where those are near zero) and the readings' weights
    (the inverse effective noise variances times samples per step at ``rate`` [Hz]).
    """
    params = parameter_vector(model)
    values = np.abs(params[list(index)])
    typical = np.array([TYPICAL[PARAMETERS[i]] for i in index])
    scale = np.where(values > 1e-3 * typical, values, typical)
    weights = 1.0 / effective_noise() ** 2 * rate * step
    eps = float(model.friction.smoothing)
    return np.concatenate([params, [eps], s0, [step], scale, weights])


@lru_cache(maxsize=4)
def information_functions(structure: InformationStructure, jit: bool) -> tuple[ca.Function, ...]:
    """``f(pieces, inputs) -> -log det I`` and ``grad(pieces, inputs) -> (f, df/dpieces)``.

    ``inputs`` is :func:`information_inputs`; the initial state is taken as known (the log
    starts at rest). With ``jit`` both are compiled (once per machine and structure).
    """
    f, grad = _information_functions(structure)
    if jit:
        return tuple(compiled("design", structure, lambda: [f, grad]) or (f, grad))
    return f, grad


def _augmented_step(index: list[int]) -> ca.Function:
    """``aug((s, S)[4 + 4n], F, h, params[8], eps, scale[n])``: a state and its sensitivities.

    One RK4 step (two substeps) of the state and of its sensitivities ``S`` (4, n) to the
    scaled estimated parameters.
    """
    n = len(index)
    s, S, F, h = ca.SX.sym("s", 4), ca.SX.sym("S", 4, n), ca.SX.sym("F"), ca.SX.sym("h")
    params, eps, scale = ca.SX.sym("params", len(PARAMETERS)), ca.SX.sym("eps"), ca.SX.sym("c", n)
    A, B = step_jacobian(2)(s, F, h, params, eps)
    S_next = A @ S + B[:, index] @ ca.diag(scale)
    step = sample_step(2)(s, F, h, params, eps)
    return ca.Function(
        "augmented", [ca.veccat(s, S), F, h, params, eps, scale], [ca.veccat(step, S_next)]
    )


def _information_functions(structure: InformationStructure) -> tuple[ca.Function, ca.Function]:
    """The uncompiled functions of :func:`information_functions`."""
    index, n = list(structure.index), len(structure.index)
    pieces = ca.MX.sym("F", structure.pieces)
    inputs = ca.MX.sym("inputs", len(PARAMETERS) + 6 + n + 2)
    params, eps = inputs[: len(PARAMETERS)], inputs[len(PARAMETERS)]
    s0 = inputs[len(PARAMETERS) + 1 : len(PARAMETERS) + 5]
    h, scale = inputs[len(PARAMETERS) + 5], inputs[len(PARAMETERS) + 6 : -2]
    weights = inputs[-2:]
    aug = _augmented_step(index)
    steps = np.repeat(np.arange(structure.pieces), structure.steps_per_piece).tolist()
    forces = ca.reshape(pieces[steps], 1, len(steps))
    start = ca.vertcat(s0, ca.MX(4 * n, 1))
    trajectory = aug.mapaccum(len(steps))(start, forces, h, params, eps, scale)
    info = 0
    for row in (0, 1):
        Y = trajectory[[4 + row + 4 * c for c in range(n)], :]  # (n, steps)
        info = info + weights[row] * (Y @ Y.T)
    objective = -ca.log(ca.det(info + 1e-9 * ca.DM.eye(n)))
    f = ca.Function("design_f", [pieces, inputs], [objective])
    grad = ca.Function("design_grad", [pieces, inputs], [objective, ca.gradient(objective, pieces)])
    return f, grad


class DesignNLP:
    """The D-optimal design NLP over the force pieces (see the module docstring).

    Parameters
    ----------
    model : the prior the information is predicted on (its variations keep the rail).
    rail : the rail [m].
    limit : the largest force a piece may take [N].
    power : the largest root-mean-square force [N].
    settings : the design's settings (:class:`~cartpend_ocp.identify.excite.ExcitationSettings`).
    s0 : the start (4,), at rest.
    """

    def __init__(
        self,
        model: CartPendulum,
        rail: tuple[float, float],
        limit: float,
        power: float,
        settings: Any,
        s0: np.ndarray,
    ) -> None:
        self.rail, self.limit, self.settings, self.s0 = rail, limit, settings, s0
        self.models = [varied(model, v) for v in settings.variations]
        index = tuple(PARAMETERS.index(n) for n in settings.estimate)
        structure = InformationStructure(settings.pieces, settings.steps_per_piece, index)
        self.inputs = information_inputs(model, s0, settings.info_step, settings.rate, index)
        self.solver = self._solver(structure, power)

    def _solver(self, structure: InformationStructure, power: float) -> ca.Function:
        n_u, settings = self.settings.pieces, self.settings
        pieces = ca.MX.sym("F", n_u)
        nodes = [ca.MX.sym(f"X{i}", 4, n_u + 1) for i in range(len(self.models))]
        gaps = [
            X[:, 1:] - self._piece(m).map(n_u)(X[:, :-1], ca.reshape(pieces, 1, n_u))
            for X, m in zip(nodes, self.models, strict=True)
        ]
        rows = [*(ca.vec(g) for g in gaps), ca.sumsqr(pieces) / n_u - power**2]
        n_gaps = 4 * n_u * len(gaps)
        self.lower, self.upper = np.append(np.zeros(n_gaps), -np.inf), np.zeros(n_gaps + 1)
        w, p = ca.veccat(pieces, *nodes), ca.MX.sym("p", self.inputs.size)
        f, grad = information_functions(structure, settings.jit)
        value, gradient = grad(pieces, p)
        others = ca.MX.zeros(w.numel() - n_u, 1)  # dense: Ipopt reads a dense gradient
        options = {
            "print_time": False,
            "no_nlp_grad": settings.jit,
            "calc_lam_p": not settings.jit,
            "grad_f": ca.Function(
                "nlp_grad_f",
                [w, p],
                [value, ca.vertcat(gradient, others)],
                ["x", "p"],
                ["f", "grad"],
            ),
            "ipopt": IPOPT_OPTIONS
            | {"print_level": settings.print_level, "max_iter": settings.max_iter},
        }
        nlp = {"x": w, "p": p, "f": f(pieces, p), "g": ca.vertcat(*rows)}
        return ca.nlpsol("excite", "ipopt", nlp, options)

    def _piece(self, model: CartPendulum) -> ca.Function:
        """``piece(s[4], F) -> s_end[4]``: RK4 over one force piece of ``model``."""
        settings = self.settings
        s, F = ca.SX.sym("s", 4), ca.SX.sym("F")
        step = sample_step(2)
        params, eps = parameter_vector(model), float(model.friction.smoothing)
        state = s
        for _ in range(settings.steps_per_piece):
            state = step(state, F, settings.info_step, params, eps)
        return ca.Function("piece", [s, F], [state])

    def _node_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Bounds: the force within the limit, every variation's cart within the margin.

        The nominal pendulum within the swing; the first node the start.
        """
        settings, n_u = self.settings, self.settings.pieces
        low, high = self.rail[0] + settings.rail_margin, self.rail[1] - settings.rail_margin
        lbw, ubw = [np.full(n_u, -self.limit)], [np.full(n_u, self.limit)]
        for i in range(len(self.models)):
            lo = np.tile([low, -np.inf, -np.inf, -np.inf], (n_u + 1, 1))
            hi = np.tile([high, np.inf, np.inf, np.inf], (n_u + 1, 1))
            if i == 0:
                lo[:, 1], hi[:, 1] = np.pi - settings.max_swing, np.pi + settings.max_swing
            lo[0], hi[0] = self.s0, self.s0
            lbw.append(lo.ravel())
            ubw.append(hi.ravel())
        return np.concatenate(lbw), np.concatenate(ubw)

    def initial_guess(self, force: np.ndarray, t: np.ndarray) -> np.ndarray:
        """The pieces' means of ``force`` (K,) on the samples ``t`` and the states under them."""
        piece = np.minimum(
            (t[:-1] / self.settings.hold + 1e-9).astype(int), self.settings.pieces - 1
        )
        counts = np.bincount(piece, minlength=self.settings.pieces)
        pieces = np.bincount(piece, weights=force[:-1], minlength=self.settings.pieces) / counts
        nodes = [self._nodes(m, pieces) for m in self.models]
        return np.concatenate([pieces, *(X.ravel() for X in nodes)])

    def _nodes(self, model: CartPendulum, pieces: np.ndarray) -> np.ndarray:
        """States (n_u + 1, 4) at the pieces' ends under ``pieces``."""
        ends = self._piece(model).mapaccum(pieces.size)(self.s0, pieces.reshape(1, -1))
        return np.vstack([self.s0, np.asarray(ends).T])

    def solve(self, guess: np.ndarray) -> tuple[np.ndarray, str, int]:
        """Solve from ``guess``: the pieces [N], Ipopt's return status and its iterations."""
        lbw, ubw = self._node_bounds()
        out = self.solver(
            x0=np.clip(guess, lbw, ubw),
            p=self.inputs,
            lbx=lbw,
            ubx=ubw,
            lbg=self.lower,
            ubg=self.upper,
        )
        stats = self.solver.stats()
        pieces = np.asarray(out["x"]).ravel()[: self.settings.pieces]
        return pieces, str(stats["return_status"]), int(stats["iter_count"])
