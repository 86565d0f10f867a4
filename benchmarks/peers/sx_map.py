"""Peer: one interval's equations as an SX Function, mapped over the mesh, MX ``nlpsol``.

The expert's trick for building fast: the interval is written once in SX and ``map``-ped over
matrix-shaped MX variables; CasADi's AD then differentiates the mapped function (not the whole
mesh). Limits as bounds.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from kelly import (
    DURATION,
    FORCE_MAX,
    GOAL,
    RAIL,
    START,
    collocation,
    line,
    rhs,
)
from sx_nlpsol import Peer as Loop


class Peer(Loop):
    """Kelly's swing-up with a mapped interval function; :meth:`solve` as :class:`Loop`'s."""

    def __init__(self, intervals: int) -> None:
        tau, C, D = collocation()
        d, h, n = len(tau) - 1, DURATION / intervals, intervals
        xk, xc, u = ca.SX.sym("xk", 4), ca.SX.sym("xc", 4, d), ca.SX.sym("u")
        xnext, m = ca.SX.sym("xnext", 4), ca.SX.sym("m")
        Z = ca.horzcat(xk, xc)
        slopes = Z @ C
        defects = [h * rhs(xc[:, j], u, m) - slopes[:, j] for j in range(d)]
        rows = ca.vertcat(*defects, Z @ D - xnext)
        interval = ca.Function("interval", [xk, xc, u, xnext, m], [rows, h * u**2])
        X, Xc = ca.MX.sym("X", 4, n + 1), ca.MX.sym("Xc", 4, d * n)
        U, mass = ca.MX.sym("U", 1, n), ca.MX.sym("mass")
        rows, costs = interval.map(n)(X[:, :-1], Xc, U, X[:, 1:], mass)
        w = ca.vertcat(ca.vec(X), ca.vec(Xc), ca.vec(U))
        self.nlp = {"x": w, "p": mass, "f": ca.sum2(costs), "g": ca.vec(rows)}
        self.bounds = self._bounds(n, d)
        fractions = np.linspace(0, 1, n + 1)
        inner = (np.arange(n)[:, None] + np.array(tau[1:])[None, :]).ravel() / n
        nodes = np.array([line(f) for f in fractions]).T
        points = np.array([line(f) for f in inner]).T
        self.guess = np.concatenate([nodes.ravel("F"), points.ravel("F"), np.zeros(n)])
        self.solvers = {False: self.build(False)}

    @staticmethod
    def _bounds(n: int, d: int) -> dict:
        inf = np.inf
        state_lo, state_hi = np.array([-RAIL, -inf, -inf, -inf]), np.array([RAIL, inf, inf, inf])
        X_lo, X_hi = np.tile(state_lo, (n + 1, 1)), np.tile(state_hi, (n + 1, 1))
        X_lo[0] = X_hi[0] = START
        X_lo[-1] = X_hi[-1] = GOAL
        lbx = np.concatenate([X_lo.ravel(), np.tile(state_lo, n * d), np.full(n, -FORCE_MAX)])
        ubx = np.concatenate([X_hi.ravel(), np.tile(state_hi, n * d), np.full(n, FORCE_MAX)])
        return {"lbx": lbx, "ubx": ubx, "lbg": 0, "ubg": 0}
