"""One controller period of many plants at once, in compiled CasADi.

A *substep* carries one plant over ``dt`` under a held force by a classical Runge-Kutta step
and returns, at its end, the least exact rod-obstacle distance and the cart's margins to the
rail's ends: ``substep(s[4], F, p[9], dt, g) -> (s_next[4], clearance, low, high)``, with the
plant's parameters ``p`` (:data:`PARAMETER_ORDER`) and the geometry ``g`` (:func:`geometry_vector`:
each box's ``x_min, x_max, y_min, y_max``, each circle's ``x, y, radius``, then the rail) as
inputs. Its code depends only on the kinds of obstacles, in order, so one compiled library
(:func:`cartpend_ocp.nlp.jit.compile_functions`, cached on disk by the hash of its code, about a
second to build) serves every scenario, rate, plant and number of runs with those kinds.

:func:`period_function` chains ``substeps`` of them over one period, mapped over the runs, and
keeps the least clearance and margins over the substeps: evaluated by CasADi's virtual machine,
which calls the compiled substep.

The rod-obstacle distances are those of :mod:`cartpend_ocp.physics.obstacles` (exact, over the
whole segment; for a box its 16 candidate points), re-derived here in SX with the geometry as
symbols; the tests check them against it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

from cartpend_ocp.control.plant import PlantParameters
from cartpend_ocp.nlp.jit import compile_functions, compiler
from cartpend_ocp.physics.obstacles import Box, Obstacle

PARAMETER_ORDER = (
    "cart_mass",
    "pendulum_mass",
    "rod_length",
    "gravity",
    "cart_viscous",
    "cart_coulomb",
    "pendulum_viscous",
    "pendulum_coulomb",
    "smoothing",
)
"""The plant parameters' order in ``p``."""
SIZES = {"box": 4, "circle": 3}
"""Numbers per obstacle kind in the geometry vector."""


@dataclass(frozen=True)
class Geometry:
    """What a run must respect: the obstacles and the rail ``(min, max)`` [m]."""

    obstacles: tuple[Obstacle, ...]
    rail: tuple[float, float]

    @property
    def kinds(self) -> tuple[str, ...]:
        """``box`` or ``circle`` per obstacle, in order: what the compiled code depends on."""
        return tuple("box" if isinstance(o, Box) else "circle" for o in self.obstacles)

    def vector(self) -> np.ndarray:
        """The geometry as the substep's input ``g`` [m]."""
        numbers = []
        for o in self.obstacles:
            numbers += [*o.x, *o.y] if isinstance(o, Box) else [*o.center, o.radius]
        return np.array([*numbers, *self.rail], dtype=float)


def parameter_matrix(plants: PlantParameters) -> np.ndarray:
    """The plants' parameters (9, R) in :data:`PARAMETER_ORDER`."""
    return np.vstack([getattr(plants, name) for name in PARAMETER_ORDER])


def rhs(s: ca.SX, force: ca.SX, p: ca.SX) -> ca.SX:
    """``ds/dt`` of the cart-pendulum (``docs/model.md``), the parameters ``p`` (9) symbols."""
    M, m, l, g, bcv, bcc, bpv, bpc, eps = (p[i] for i in range(9))
    theta, dx, dtheta = s[1], s[2], s[3]
    sin, cos = ca.sin(theta), ca.cos(theta)
    b1 = force - bcv * dx - bcc * ca.tanh(dx / eps) + m * l * sin * dtheta**2
    b2 = -bpv * dtheta - bpc * ca.tanh(dtheta / eps) + m * g * l * sin
    det = m * l**2 * (M + m * sin**2)
    return ca.vertcat(
        dx,
        dtheta,
        (m * l**2 * b1 - m * l * cos * b2) / det,
        ((M + m) * b2 - m * l * cos * b1) / det,
    )


def rod_clearance(kinds: Sequence[str], g: ca.SX, s: ca.SX, length: ca.SX) -> ca.SX:
    """Least signed distance [m] of the rod (pivot to bob) of state ``s`` to the obstacles.

    The obstacles are of ``kinds``, their numbers in ``g`` (:meth:`Geometry.vector`); ``inf``
    without any.
    """
    x0, y0 = s[0], 0.0 * s[0]
    x1, y1 = s[0] + length * ca.sin(s[1]), length * ca.cos(s[1])
    distances, at = [], 0
    for kind in kinds:
        numbers = [g[at + i] for i in range(SIZES[kind])]
        at += SIZES[kind]
        if kind == "circle":
            cx, cy, radius = numbers
            u = _closest(x0, y0, x1, y1, cx, cy)
            px, py = x0 + u * (x1 - x0), y0 + u * (y1 - y0)
            distances.append(ca.sqrt((px - cx) ** 2 + (py - cy) ** 2) - radius)
        else:
            distances.append(_box_along(numbers, x0, y0, x1, y1))
    return ca.mmin(ca.vertcat(*distances)) if distances else ca.SX(np.inf)


def _box_distance(box: list, px: ca.SX, py: ca.SX) -> ca.SX:
    x_min, x_max, y_min, y_max = box
    dx = ca.fabs(px - (x_min + x_max) / 2) - (x_max - x_min) / 2
    dy = ca.fabs(py - (y_min + y_max) / 2) - (y_max - y_min) / 2
    outside = ca.sqrt(ca.fmax(dx, 0) ** 2 + ca.fmax(dy, 0) ** 2)
    return outside + ca.fmin(ca.fmax(dx, dy), 0)


def _closest(x0: ca.SX, y0: ca.SX, x1: ca.SX, y1: ca.SX, cx: ca.SX, cy: ca.SX) -> ca.SX:
    ex, ey = x1 - x0, y1 - y0
    length2 = ex**2 + ey**2
    u = ((cx - x0) * ex + (cy - y0) * ey) / ca.if_else(length2 > 0, length2, 1.0)
    return ca.fmin(ca.fmax(ca.if_else(length2 > 0, u, 0.0), 0.0), 1.0)


def _crossing(start: ca.SX, step: ca.SX, value: ca.SX) -> ca.SX:
    u = (value - start) / ca.if_else(step == 0, 1.0, step)
    return ca.if_else(ca.logic_and(ca.logic_and(step != 0, u >= 0), u <= 1), u, 0.0)


def _box_along(box: list, x0: ca.SX, y0: ca.SX, x1: ca.SX, y1: ca.SX) -> ca.SX:
    """The 16 candidates of :func:`cartpend_ocp.physics.obstacles._box_along`, in SX."""
    x_min, x_max, y_min, y_max = box
    cx, cy = 0.5 * (x_min + x_max), 0.5 * (y_min + y_max)
    hx, hy = 0.5 * (x_max - x_min), 0.5 * (y_max - y_min)
    ex, ey = x1 - x0, y1 - y0
    candidates = [0.0, 1.0]
    candidates += [_crossing(x0, ex, c) for c in (x_min, x_max, cx)]
    candidates += [_crossing(y0, ey, c) for c in (y_min, y_max, cy)]
    for sx in (1.0, -1.0):
        for sy in (1.0, -1.0):
            offset = sx * (x0 - cx) - sy * (y0 - cy)
            candidates.append(_crossing(offset, sx * ex - sy * ey, hx - hy))
    corners = ((x_min, y_min), (x_max, y_min), (x_max, y_max), (x_min, y_max))
    candidates += [_closest(x0, y0, x1, y1, vx, vy) for vx, vy in corners]
    distances = [_box_distance(box, x0 + u * ex, y0 + u * ey) for u in candidates]
    return ca.mmin(ca.vertcat(*distances))


def substep_function(kinds: tuple[str, ...]) -> ca.Function:
    """``(s[4], F, p[9], dt, g) -> (s_next[4], clearance, low, high)``: one RK4 step (SX).

    At its end, the rod's least distance to the obstacles of ``kinds`` and the cart's margins
    inside the rail's lower and upper ends [m].
    """
    size = sum(SIZES[k] for k in kinds) + 2
    s, force, p = ca.SX.sym("s", 4), ca.SX.sym("F"), ca.SX.sym("p", 9)
    dt, g = ca.SX.sym("dt"), ca.SX.sym("g", size)
    k1 = rhs(s, force, p)
    k2 = rhs(s + dt / 2 * k1, force, p)
    k3 = rhs(s + dt / 2 * k2, force, p)
    k4 = rhs(s + dt * k3, force, p)
    end = s + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    clearance = rod_clearance(kinds, g, end, p[2])
    low, high = end[0] - g[size - 2], g[size - 1] - end[0]
    name = "plant_substep_" + "".join(k[0] for k in kinds)
    return ca.Function(name, [s, force, p, dt, g], [end, clearance, low, high])


@lru_cache(maxsize=8)
def compiled_substep(kinds: tuple[str, ...], compiled: bool = True) -> ca.Function:
    """:func:`substep_function`, compiled to C where a compiler is found.

    Once per distinct code, cached on disk; without a compiler, as it is (CasADi's virtual
    machine, about half as fast).
    """
    one = substep_function(kinds)
    if compiled and compiler() is not None:
        return ca.external(one.name(), compile_functions([one]))
    return one


@lru_cache(maxsize=16)
def period_function(
    kinds: tuple[str, ...], substeps: int, runs: int, compiled: bool = True
) -> ca.Function:
    """``runs`` plants over one period ``h`` [s] in ``substeps`` equal RK4 steps.

    ``(S[4, R], F[1, R], P[9, R], h, g) -> (S_next[4, R], clearance[1, R], margins[2, R])``:
    the least clearance and rail margins are those at the substeps' ends.
    """
    mapped = compiled_substep(kinds, compiled).map(runs)
    size = sum(SIZES[k] for k in kinds) + 2
    s, force, p = ca.MX.sym("S", 4, runs), ca.MX.sym("F", 1, runs), ca.MX.sym("P", 9, runs)
    h, g = ca.MX.sym("h"), ca.MX.sym("g", size)
    state, least, low, high = s, np.inf, np.inf, np.inf
    for _ in range(substeps):
        state, clearance, lo, hi = mapped(state, force, p, h / substeps, g)
        least, low, high = ca.fmin(least, clearance), ca.fmin(low, lo), ca.fmin(high, hi)
    outputs = [state, least, ca.vertcat(low, high)]
    return ca.Function("plant_period", [s, force, p, h, g], outputs)
