"""Peer: SX symbols and ``nlpsol``, limits as bounds (CasADi's ``direct_collocation.py`` style).

Every variable an SX symbol, the constraints built in a loop, the start, goal, rail and force
as ``lbx``/``ubx``; CasADi derives the whole NLP's Jacobian and Hessian symbolically.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from kelly import (
    DURATION,
    FORCE_MAX,
    GOAL,
    IPOPT,
    POLE_MASS,
    RAIL,
    START,
    WARM,
    collocation,
    line,
    rhs,
)

Sym = ca.SX


class Peer:
    """Kelly's swing-up as one ``nlpsol``, built once; :meth:`solve` for a pole mass."""

    def __init__(self, intervals: int) -> None:
        tau, C, D = collocation()
        d, h = len(tau) - 1, DURATION / intervals
        mass = Sym.sym("mass")
        w, lo, hi, guess, g, cost = [], [], [], [], [], 0

        def add(var, low, high, start):
            w.append(var)
            lo.extend(low), hi.extend(high), guess.extend(start)

        X = Sym.sym("X0", 4)
        add(X, START, START, line(0))
        for k in range(intervals):
            U = Sym.sym(f"U{k}")
            add(U, [-FORCE_MAX], [FORCE_MAX], [0])
            Xc = Sym.sym(f"Xc{k}", 4, d)
            for j in range(d):
                add(Xc[:, j], [-RAIL, -ca.inf, -ca.inf, -ca.inf], [RAIL, ca.inf, ca.inf, ca.inf],
                    line((k + tau[j + 1]) / intervals))  # fmt: skip
            Z = ca.horzcat(X, Xc)
            slopes = Z @ C
            for j in range(d):
                g.append(h * rhs(Xc[:, j], U, mass) - slopes[:, j])
            end = Z @ D
            X = Sym.sym(f"X{k + 1}", 4)
            last = k + 1 == intervals
            low = GOAL if last else [-RAIL, -ca.inf, -ca.inf, -ca.inf]
            high = GOAL if last else [RAIL, ca.inf, ca.inf, ca.inf]
            add(X, low, high, line((k + 1) / intervals))
            g.append(end - X)
            cost += h * U**2
        self.nlp = {"x": ca.vertcat(*w), "p": mass, "f": cost, "g": ca.vertcat(*g)}
        self.bounds = {"lbx": lo, "ubx": hi, "lbg": 0, "ubg": 0}
        self.guess = np.array(guess)
        self.solvers = {False: self.build(False)}

    def build(self, warm: bool):
        """The Ipopt solver, with the cold or the warm-start options."""
        options = {"print_time": False, "error_on_fail": False}
        return ca.nlpsol(
            "peer", "ipopt", self.nlp, {**options, "ipopt": {**IPOPT, **(WARM if warm else {})}}
        )

    def use(self, warm: bool) -> None:
        """Build the warm-start solver (once)."""
        if warm not in self.solvers:
            self.solvers[warm] = self.build(warm)

    def solve(self, mass: float = POLE_MASS, previous=None):
        """Solve for the pole ``mass`` from the straight line or ``previous`` (primal-dual)."""
        if previous is None:
            solver, start = self.solvers[False], {"x0": self.guess}
        else:
            solver = self.solvers[True]
            start = {"x0": previous["x"], "lam_x0": previous["lam_x"], "lam_g0": previous["lam_g"]}
        result = solver(p=mass, **start, **self.bounds)
        stats = solver.stats()
        return result, int(stats["iter_count"]), float(result["f"]), bool(stats["success"])
