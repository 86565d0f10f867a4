"""Orthogonal direct collocation of the cart-pendulum task as a parametric NLP.

Transcription
-------------
The horizon ``[0, T]`` is cut into ``N`` equal intervals of length ``h = T / N``. On interval
``k`` the state is a Lagrange polynomial of degree ``d`` through the node state ``X[:, k]`` (at
``tau = 0``) and ``d`` collocation states ``Xc`` (at CasADi's Radau or Legendre points
``tau_1..tau_d``); the force ``U[k]`` is constant on the interval. The equations are

* collocation: ``h f(Xc_j, U_k) = (Z C)_j`` with ``Z = [X_k, Xc]`` and ``C, D, B`` from
  ``casadi.collocation_coeff``;
* continuity: ``X[:, k+1] = Z D``;
* objective: ``effort * sum_k h U_k^2 + time * T``, the exact integral of ``F^2`` for a force
  held constant on each interval.

Rail, force and duration limits, and the start and goal states, are *bounds* on the variables
(``lbx``/``ubx``, filled in numerically at solve time): a free goal component is simply left
unbounded. The final time ``T`` is a variable; a fixed duration gives it equal bounds.

Obstacle clearance: one separating line per obstacle and interval
-----------------------------------------------------------------
The rod is the segment from the pivot ``(x, 0)`` to the bob ``(x + l sin theta, l cos theta)``.
On each interval the rod is taken at its *hull points*: the node, every collocation point, the
next node, and ``samples - 1`` further evenly spaced points on the collocation polynomial.
For each obstacle and interval there is one line ``{z : a . z = b}`` with extra variables
``a = (a_x, a_y)`` and ``b``:

* ``a . a <= 1``;
* both rod ends at every hull point on one side with margin: ``b - a . p >= c``;
* the obstacle on the other side: ``a . v - b >= 0`` for each box vertex ``v``, or
  ``a . centre - r - b >= 0`` for a circle.

For any point ``p`` in the convex hull of those rod positions and any ``z`` in the obstacle,
``a . (z - p) >= c``, hence ``|z - p| >= c / |a| >= c``: the rod keeps the clearance at every
hull point *and* over the whole region it sweeps between them, except for the small bulge of
the bob's arc beyond its chords (``l dtheta^2 / 8`` for a turn ``dtheta`` between hull
points). This is why the line is shared by an interval: a line per point lets the rod cut an
obstacle's corner between points (by about 1 cm at N = 100). Where one line cannot
separate a whole interval's sweep (the rod wrapping round an obstacle within one interval),
the constraint is conservative; a finer mesh removes that. For a single hull point the
constraints are exact: when the rod and the obstacle are at least ``c`` apart, the separating
hyperplane theorem gives a unit ``a`` achieving the margin. With ``c = 0`` the trivial line
``a = 0, b = 0`` would pass, so the margin used is ``max(c, MIN_SEPARATION)``. The lines are
initialised from the exact geometry of the warm start (:func:`separating_lines`).

The dual form of a box (``ocp.separation: dual``)
------------------------------------------------
Write the box as ``{z : A z <= q}`` with ``A = (e_x, -e_x, e_y, -e_y)`` and
``q = (x_max, -x_min, y_max, -y_min)``. Per interval the variables are four face multipliers
``lam >= 0`` (simple bounds) instead of ``(a_x, a_y, b)``; the line is ``a = -A^T lam``,
``b = -lam . q``, with the same ``a . a <= 1`` and rod rows as above and *no* corner rows: for
``z`` in the box ``lam . (A z - q) <= 0``, so ``a . z - b >= 0`` holds by construction (the
OBCA form of Zhang, Liniger and Borrelli). The guarantee is the same; it takes fewer
iterations on fine meshes but reaches other local optima (``benchmarks/README.md``): an
option, not the default.

The rail is a bound on the nodes and collocation points and, with obstacles only, a linear
constraint at the further hull points.

Everything a sweep changes - masses, length, gravity, friction, obstacle geometry, clearance,
objective weights - is a CasADi parameter; the built :class:`CollocationProblem` depends only on
its :class:`Structure` and can be solved many times.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from functools import cached_property

import casadi as ca
import numpy as np

from cartpend_ocp.physics.model import CartPendulum, Friction
from cartpend_ocp.physics.obstacles import Box, Circle, Obstacle
from cartpend_ocp.scenario.schema import Scenario

MIN_SEPARATION = 1e-6
"""Least margin [m] used for the separating lines when the clearance is 0."""
MODEL_PARAMETERS = 9
"""M, m, l, g, b_cv, b_cc, b_pv, b_pc, eps."""
OBSTACLE_PARAMETERS = 4
"""Box: x_min, x_max, y_min, y_max; circle: x, y, radius, 0."""


@dataclass(frozen=True)
class Structure:
    """What fixes the shape of the NLP; everything else is a parameter or a bound.

    Attributes
    ----------
    intervals : N, mesh intervals.
    degree : d, collocation polynomial degree.
    collocation : ``"radau"`` or ``"legendre"``.
    obstacle_kinds : ``"box"`` or ``"circle"`` for each obstacle, in order.
    samples : evenly spaced hull points per interval (besides the collocation points).
    separation : ``"line"`` or ``"dual"``: the clearance form of the boxes (module docstring).
    fractions : each interval's share of the horizon (``h_k = T fraction_k``), summing to 1;
        empty for the uniform mesh. A refined mesh (:mod:`cartpend_ocp.solve.refine`) is a
        structure of its own; the uniform one is shared by every scenario of its size.
    friction : whether the dynamics carry the friction terms. Without them (a scenario whose
        friction coefficients are all 0) the NLP is cheaper to evaluate and ignores the
        friction parameters; see :func:`_state_derivative`.
    phases : intervals per phase of a mesh cut at velocity reversals, summing to
        ``intervals`` (:mod:`cartpend_ocp.nlp.phases`: each phase's share of the horizon is a
        variable, the interval lengths within it are parameters); empty for the NLP above,
        whose mesh is :attr:`fractions`.
    """

    intervals: int
    degree: int
    collocation: str
    obstacle_kinds: tuple[str, ...] = ()
    samples: int = 8
    fractions: tuple[float, ...] = ()
    separation: str = "line"
    friction: bool = True
    phases: tuple[int, ...] = ()

    @property
    def mesh_fractions(self) -> np.ndarray:
        """(N,) interval shares of the horizon: :attr:`fractions` or uniform."""
        if not self.fractions:
            return np.full(self.intervals, 1.0 / self.intervals)
        return np.asarray(self.fractions, dtype=float)

    @classmethod
    def of(cls, scenario: Scenario, samples: int = 8) -> Structure:
        """The structure a scenario needs."""
        kinds = tuple(_kind(o) for o in scenario.obstacles.shapes())
        ocp, fr = scenario.ocp, scenario.model.friction
        coefficients = (fr.cart_viscous, fr.cart_coulomb, fr.pendulum_viscous, fr.pendulum_coulomb)
        friction = any(c != 0.0 for c in coefficients)
        return cls(
            ocp.intervals, ocp.degree, ocp.collocation, kinds, samples, (), ocp.separation, friction
        )

    @property
    def tau(self) -> np.ndarray:
        """Collocation points (d,) in (0, 1]."""
        return np.array(ca.collocation_points(self.degree, self.collocation))

    @property
    def extra_tau(self) -> np.ndarray:
        """Hull points on the polynomial that are neither nodes nor collocation points."""
        even = np.arange(1, self.samples) / self.samples
        keep = np.min(np.abs(even[:, None] - self.tau[None, :]), axis=1) > 1e-9
        extra = even[keep]
        return extra if self.collocation == "radau" else np.append(extra, 1.0)

    @property
    def rail_tau(self) -> np.ndarray:
        """Hull points besides nodes and collocation points where the rail is a constraint.

        Only with obstacles: there the rod's hull points are between the collocation points,
        and the cart must keep to the rail at them too. Without obstacles the rail is only a
        bound at the nodes and collocation points, like every other transcription's; extra
        inequality rows cost interior-point iterations.
        The interval's end is the next node, bounded already.
        """
        if not self.obstacle_kinds:
            return np.zeros(0)
        return self.extra_tau[self.extra_tau < 1.0 - 1e-12]

    def dual(self, kind: str) -> bool:
        """True when an obstacle of ``kind`` takes the dual form (a box, ``separation`` dual)."""
        return kind == "box" and self.separation == "dual"

    def line_width(self, kind: str) -> int:
        """Line variables per interval of an obstacle of ``kind``.

        ``(a_x, a_y, b)``, or the four face multipliers of a box in the dual form.
        """
        return 4 if self.dual(kind) else 3

    @property
    def line_rows(self) -> int:
        """Line variables per interval, all obstacles."""
        return sum(self.line_width(kind) for kind in self.obstacle_kinds)

    @property
    def hull_tau(self) -> np.ndarray:
        """All hull points of an interval in [0, 1], sorted."""
        return np.sort(np.concatenate([[0.0], self.tau, self.extra_tau]))


def parameter_count(structure: Structure) -> int:
    """Length of the NLP parameter vector of a structure."""
    return MODEL_PARAMETERS + OBSTACLE_PARAMETERS * len(structure.obstacle_kinds) + 3


def scenario_parameters(scenario: Scenario) -> np.ndarray:
    """The NLP parameter vector of a scenario: model, obstacles, margin, weights."""
    mod, fr = scenario.model, scenario.model.friction
    values = [mod.cart_mass, mod.pendulum_mass, mod.rod_length, mod.gravity]
    values += [fr.cart_viscous, fr.cart_coulomb, fr.pendulum_viscous, fr.pendulum_coulomb]
    values += [fr.smoothing]
    for obstacle in scenario.obstacles.shapes():
        values += list(_obstacle_numbers(obstacle))
    values += [max(scenario.obstacles.clearance, MIN_SEPARATION)]
    values += [scenario.ocp.objective.effort, scenario.ocp.objective.time]
    return np.array(values, dtype=float)


@dataclass(frozen=True)
class Variables:
    """The decision vector split into its parts (numpy).

    Attributes
    ----------
    T : final time [s].
    X : (4, N+1) node states.
    Xc : (4, N d) collocation states, interval by interval.
    U : (N,) force per interval [N].
    L : (line rows, N) per obstacle and interval its separating line ``(a_x, a_y, b)``, or for
        a box in the dual form its four face multipliers (:meth:`Structure.line_width`).
    """

    T: float
    X: np.ndarray
    Xc: np.ndarray
    U: np.ndarray
    L: np.ndarray

    def vector(self) -> np.ndarray:
        """The flat decision vector in the NLP's order."""
        parts = [np.atleast_1d(self.T), self.X, self.Xc, self.U, self.L]
        return np.concatenate([np.asarray(p, dtype=float).ravel(order="F") for p in parts])


class CollocationProblem:
    """The NLP of one :class:`Structure`, built once, solvable many times.

    Attributes
    ----------
    structure : what the NLP was built for.
    nlp : ``{"x", "p", "f", "g"}`` MX expressions: :attr:`interval` mapped over the mesh.
    interval : SX Function ``(z, p, fraction) -> (rows, objective)`` of one interval.
    gather : (n_local, N) indices of each interval's variables ``z`` in the decision vector.
    fractions : (N,) each interval's share of the horizon.
    build_seconds : time spent building the expressions [s].

    The rows of ``g`` are interval by interval; every row of an interval depends only on
    that interval's variables, so derivatives can be built for one interval and assembled
    (:mod:`cartpend_ocp.nlp.derivatives`).
    """

    def __init__(self, structure: Structure) -> None:
        start = time.perf_counter()
        self.structure = structure
        self._build()
        self.build_seconds = time.perf_counter() - start

    # --- building ---------------------------------------------------------------------------
    def _build(self) -> None:
        s = self.structure
        N = s.intervals
        self.interval = self._interval_function()
        self.gather = self._gather_indices()
        self.fractions = s.mesh_fractions
        w = ca.MX.sym("w", self.size)
        p = ca.MX.sym("p", parameter_count(s))
        rows, _ = self.interval.map(N)(self.local_variables(w), p, self.fractions[None, :])
        self.nlp = {"x": w, "p": p, "f": self._objective(w, p), "g": ca.vec(rows)}

    @cached_property
    def objective(self) -> ca.Function:
        """``objective(x, p)``: the NLP's objective at any point of the decision vector."""
        return ca.Function("objective", [self.nlp["x"], self.nlp["p"]], [self.nlp["f"]])

    def _objective(self, w: ca.MX, p: ca.MX) -> ca.MX:
        """``effort T sum_k fraction_k U_k^2 + time T``: the intervals' shares, summed."""
        T, U = w[0], w[self.gather[4 + 4 * self.structure.degree].tolist()]
        return p[-2] * T * ca.dot(self.fractions, U**2) + p[-1] * T

    @property
    def size(self) -> int:
        """Length of the decision vector."""
        s = self.structure
        N, d = s.intervals, s.degree
        return 1 + 4 * (N + 1) + 4 * N * d + N + s.line_rows * N

    def local_variables(self, w: ca.MX) -> ca.MX:
        """The decision vector gathered into (n_local, N): each interval's own variables."""
        order = self.gather.ravel(order="F").tolist()
        return ca.reshape(w[order], *self.gather.shape)

    def _gather_indices(self) -> np.ndarray:
        """Indices (n_local, N) into the decision vector of each interval's variables.

        An interval's variables, in order: its node state (4), collocation states (4 d), force,
        the final time, its separating lines (3 per obstacle) and the next node state (4).
        """
        s = self.structure
        N, d, n_lines = s.intervals, s.degree, s.line_rows
        k = np.arange(N)[None, :]
        x0, xc0 = 1, 1 + 4 * (N + 1)
        u0 = xc0 + 4 * N * d
        lines0 = u0 + N
        parts = [
            x0 + 4 * k + np.arange(4)[:, None],
            xc0 + 4 * d * k + np.arange(4 * d)[:, None],
            u0 + k,
            np.zeros((1, N), dtype=int),
            lines0 + n_lines * k + np.arange(n_lines)[:, None],
            x0 + 4 * (k + 1) + np.arange(4)[:, None],
        ]
        return np.vstack(parts).astype(int)

    def _interval_function(self) -> ca.Function:
        """``(z, p, fraction) -> (rows, objective)`` of one interval, in SX.

        ``z`` is the interval's own variables (see :meth:`_gather_indices`), ``fraction`` its
        share of the horizon (``h = T fraction``). The rows, in order: collocation defects
        (4 d), continuity (4), rail at the further hull points, clearance (see the module
        docstring); the objective is the interval's share ``effort h u^2 + time T fraction``.
        """
        s = self.structure
        d, n_lines = s.degree, s.line_rows
        C, D, _ = (np.array(m) for m in ca.collocation_coeff(list(s.tau)))
        z = ca.SX.sym("z", 4 * d + 10 + n_lines)
        p, fraction = ca.SX.sym("p", parameter_count(s)), ca.SX.sym("fraction")
        xk, xc = z[:4], ca.reshape(z[4 : 4 + 4 * d], 4, d)
        u, T = z[4 + 4 * d], z[5 + 4 * d]
        lines, xnext = z[6 + 4 * d : 6 + 4 * d + n_lines], z[-4:]
        h = T * fraction
        model = _symbolic_model(p, s.friction)
        Z = ca.horzcat(xk, xc)
        slopes = Z @ C
        f = [_state_derivative(model, xc[:, j], u, s.friction) for j in range(d)]
        defects = ca.horzcat(*[h * f[j] - slopes[:, j] for j in range(d)])
        nodes = np.concatenate([[0.0], s.tau])
        rail = Z[0, :] @ lagrange_basis(nodes, s.rail_tau).T
        hull = Z @ lagrange_basis(nodes, s.hull_tau).T
        clear = self._clearance_rows(p, hull, lines)
        rows = ca.vertcat(ca.vec(defects), Z @ D - xnext, ca.vec(rail), clear)
        effort, time_weight = p[-2], p[-1]
        objective = effort * h * u**2 + time_weight * T * fraction
        return ca.Function("interval", [z, p, fraction], [rows, objective])

    def _clearance_rows(self, p: ca.SX, hull: ca.SX, lines: ca.SX) -> ca.SX:
        """Separating-line rows for the rod at the hull points (see the module docstring)."""
        length, margin = p[2], p[-3]
        x, theta = hull[0, :], hull[1, :]
        bob_x, bob_y = x + length * ca.sin(theta), length * ca.cos(theta)
        rows, at = [], 0
        for j, kind in enumerate(self.structure.obstacle_kinds):
            width = self.structure.line_width(kind)
            v, at = lines[at : at + width], at + width
            geo = p[MODEL_PARAMETERS + OBSTACLE_PARAMETERS * j :][:OBSTACLE_PARAMETERS]
            dual = self.structure.dual(kind)
            if dual:  # the line a = -A^T lam, b = -lam . q (module docstring)
                (ax, ay), b = (v[1] - v[0], v[3] - v[2]), _dual_offset(v, geo)
            else:
                ax, ay, b = v[0], v[1], v[2]
            rows += [ax**2 + ay**2]
            rows += [ca.vec(b - ax * x - margin), ca.vec(b - ax * bob_x - ay * bob_y - margin)]
            if not dual:  # the dual form keeps the box beyond the line by construction
                rows += _far_side_rows(kind, geo, (ax, ay), b)
        return ca.vertcat(*rows) if rows else ca.SX(0, 1)

    # --- bounds -----------------------------------------------------------------------------
    def bounds(self, scenario: Scenario) -> dict[str, np.ndarray]:
        """``lbx, ubx, lbg, ubg`` for a scenario of this structure."""
        s = self.structure
        N = s.intervals
        lo, hi = _blank(s, -np.inf), _blank(s, np.inf)
        rail, force = scenario.limits.rail, scenario.limits.force
        duration = scenario.task.duration
        lo.X[0], hi.X[0] = rail
        lo.Xc[0], hi.Xc[0] = rail
        lo.U[:], hi.U[:] = -force, force
        at = 0
        for kind in s.obstacle_kinds:
            width = s.line_width(kind)
            if s.dual(kind):  # face multipliers
                lo.L[at : at + 4], hi.L[at : at + 4] = 0.0, np.inf
            else:  # normal within the unit square, free offset
                lo.L[at : at + 2], hi.L[at : at + 2] = -1.0, 1.0
                lo.L[at + 2], hi.L[at + 2] = -np.inf, np.inf
            at += width
        for column, state in ((0, scenario.task.start), (N, scenario.task.goal)):
            for i, value in enumerate(state.values()):
                if value is not None:
                    lo.X[i, column] = hi.X[i, column] = value
        lo_T = replace(lo, T=duration.min)
        hi_T = replace(hi, T=duration.max)
        lbg, ubg = self._row_bounds(rail)
        return {"lbx": lo_T.vector(), "ubx": hi_T.vector(), "lbg": lbg, "ubg": ubg}

    def _row_bounds(self, rail: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
        """``lbg, ubg``: one interval's row bounds, repeated for every interval."""
        s = self.structure
        n_dyn, n_rail = 4 * s.degree + 4, s.rail_tau.size
        lo_obs, hi_obs = self._clearance_bounds()
        lo = np.concatenate([np.zeros(n_dyn), np.full(n_rail, rail[0]), lo_obs])
        hi = np.concatenate([np.zeros(n_dyn), np.full(n_rail, rail[1]), hi_obs])
        return np.tile(lo, s.intervals), np.tile(hi, s.intervals)

    def _clearance_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        s = self.structure
        points = s.hull_tau.size
        lo, hi = [], []
        for kind in s.obstacle_kinds:
            far = 0 if s.dual(kind) else _vertex_count(kind)
            lo += [-np.inf] + [0.0] * (2 * points + far)
            hi += [1.0] + [np.inf] * (2 * points + far)
        return np.array(lo, dtype=float), np.array(hi, dtype=float)

    def split(self, w: np.ndarray) -> Variables:
        """The decision vector ``w`` split into its parts."""
        s = self.structure
        N, d, n_lines = s.intervals, s.degree, s.line_rows
        w = np.asarray(w, dtype=float).ravel()
        ends = np.cumsum([1, 4 * (N + 1), 4 * N * d, N])
        X, Xc, U, L = np.split(w, ends)[1:]
        return Variables(
            float(w[0]),
            X.reshape(4, N + 1, order="F"),
            Xc.reshape(4, N * d, order="F"),
            U,
            L.reshape(n_lines, N, order="F"),
        )

    def node_times(self, T: float) -> np.ndarray:
        """Times [s] (N+1,) of the mesh nodes."""
        return T * np.concatenate([[0.0], np.cumsum(self.fractions)])

    def hull_times(self, T: float) -> np.ndarray:
        """Times [s] (N, H) of each interval's hull points."""
        return self._interval_times(T, self.structure.hull_tau)

    def collocation_times(self, T: float) -> np.ndarray:
        """Times [s] of the collocation points (N d,), interval by interval."""
        return self._interval_times(T, self.structure.tau).ravel()

    def _interval_times(self, T: float, tau: np.ndarray) -> np.ndarray:
        """Times [s] (N, len(tau)) at the points ``tau`` in [0, 1] of every interval."""
        start, h = self.node_times(T)[:-1], T * self.fractions
        return start[:, None] + h[:, None] * tau[None, :]


def lagrange_basis(nodes: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Lagrange basis polynomials on ``nodes`` evaluated at ``u`` -> (len(u), len(nodes))."""
    u = np.asarray(u, dtype=float).ravel()
    out = np.ones((u.size, nodes.size))
    for j, nj in enumerate(nodes):
        for m, nm in enumerate(nodes):
            if m != j:
                out[:, j] *= (u - nm) / (nj - nm)
    return out


def separating_lines(
    obstacles: tuple[Obstacle, ...], rod_length: float, states: np.ndarray, angles: int = 720
) -> np.ndarray:
    """Best separating lines ``(a_x, a_y, b)`` per obstacle for groups of rod states.

    ``states`` (N, H, 4) holds the rod at the H hull points of each of N intervals. For each
    unit normal ``a`` on a grid of ``angles`` directions the gap is ``min over the obstacle of
    a.z - max over the group's rod ends of a.p``; the best direction is kept and ``b`` put
    midway, so the lines are consistent with the states (feasible where the gap exceeds twice
    the margin). Returns (3 n_obstacles, N).
    """
    if not obstacles:
        return np.zeros((0, states.shape[0]))
    phi = np.linspace(0.0, 2 * np.pi, angles, endpoint=False)
    a = np.stack([np.cos(phi), np.sin(phi)])  # (2, A)
    x, theta = states[..., 0], states[..., 1]
    pivot = np.stack([x, 0 * x], -1)
    bob = np.stack([x + rod_length * np.sin(theta), rod_length * np.cos(theta)], -1)
    rod_side = np.maximum(pivot @ a, bob @ a).max(axis=1)  # (N, A)
    out = []
    for obstacle in obstacles:
        far = _support_min(obstacle, a)  # (A,)
        best = np.argmax(far[None, :] - rod_side, axis=1)
        b = 0.5 * (far[best] + rod_side[np.arange(best.size), best])
        out += [a[0, best], a[1, best], b]
    return np.array(out).reshape(3 * len(obstacles), states.shape[0])


# --- helpers ----------------------------------------------------------------------------------
def _symbolic_model(p: ca.SX, friction: bool = True) -> CartPendulum:
    """The model with the parameters ``p``; without ``friction``, frictionless."""
    terms = Friction(p[4], p[5], p[6], p[7], p[8]) if friction else Friction()
    return CartPendulum(p[0], p[1], p[2], gravity=p[3], friction=terms)


def _state_derivative(model: CartPendulum, s: ca.SX, force: ca.SX, friction: bool) -> ca.SX:
    """``ds/dt`` at the state ``s``; without friction, with the accelerations taken at ``dx = 0``.

    Without friction the accelerations do not depend on the cart's velocity (``x`` is cyclic
    and the mass matrix depends on ``theta`` alone), but the derived equations carry
    ``m l dx dtheta sin(theta)`` twice in the ``theta`` equation, with opposite signs, which
    SX does not cancel: at ``dx = 0`` they vanish, with their Jacobian and Hessian entries.
    """
    if friction:
        return model.rhs(s, force)
    still = ca.vertcat(s[0], s[1], 0, s[3])
    return ca.vertcat(s[2], s[3], model.acceleration(still, force))


def _kind(obstacle: Obstacle) -> str:
    return "box" if isinstance(obstacle, Box) else "circle"


def _vertex_count(kind: str) -> int:
    return 4 if kind == "box" else 1


def _obstacle_numbers(obstacle: Obstacle) -> tuple[float, float, float, float]:
    if isinstance(obstacle, Box):
        return (*obstacle.x, *obstacle.y)
    return (*obstacle.center, obstacle.radius, 0.0)


def _dual_offset(lam: ca.SX, geo: ca.SX) -> ca.SX:
    """``-lam . q`` for the box ``A z <= q``.

    ``A = (e_x, -e_x, e_y, -e_y)``, ``q = (x_max, -x_min, y_max, -y_min)``; ``geo = (x_min, x_max,
    y_min, y_max)``.
    """
    return -(lam[0] * geo[1] - lam[1] * geo[0] + lam[2] * geo[3] - lam[3] * geo[2])


def line_variables(structure: Structure, lines: np.ndarray) -> np.ndarray:
    """The NLP's line variables (``structure.line_rows``, N) from :func:`separating_lines`.

    A box in the dual form takes the face multipliers of its line's normal ``a``:
    ``lam = (max(-a_x, 0), max(a_x, 0), max(-a_y, 0), max(a_y, 0))``, so that
    ``-A^T lam = a``; the other obstacles keep ``(a_x, a_y, b)``.
    """
    out = []
    for j, kind in enumerate(structure.obstacle_kinds):
        ax, ay, b = lines[3 * j], lines[3 * j + 1], lines[3 * j + 2]
        if structure.dual(kind):
            out += [np.maximum(-ax, 0), np.maximum(ax, 0), np.maximum(-ay, 0), np.maximum(ay, 0)]
        else:
            out += [ax, ay, b]
    return np.array(out).reshape(-1, lines.shape[1])


def _far_side_rows(kind: str, geo: ca.SX, a: tuple, b: ca.SX) -> list:
    """``a . v - b`` for each box vertex ``v``, or ``a . centre - r - b`` for a circle."""
    if kind == "box":
        corners = ((0, 2), (1, 2), (1, 3), (0, 3))
        return [a[0] * geo[i] + a[1] * geo[j] - b for i, j in corners]
    return [a[0] * geo[0] + a[1] * geo[1] - geo[2] - b]


def _support_min(obstacle: Obstacle, a: np.ndarray) -> np.ndarray:
    """``min over the obstacle of a . z`` for unit normals ``a`` (2, A)."""
    if isinstance(obstacle, Circle):
        return np.asarray(obstacle.center) @ a - obstacle.radius
    return np.min(obstacle.vertices @ a, axis=0)


def _blank(s: Structure, value: float) -> Variables:
    return Variables(
        value,
        np.full((4, s.intervals + 1), value),
        np.full((4, s.intervals * s.degree), value),
        np.full(s.intervals, value),
        np.full((s.line_rows, s.intervals), value),
    )
