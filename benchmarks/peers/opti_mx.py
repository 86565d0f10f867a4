"""Peer: CasADi ``Opti`` with MX, one ``subject_to`` per collocation point, not expanded.

The way most people first write a direct collocation with CasADi (its own examples' style).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from kelly import DURATION, FORCE_MAX, GOAL, IPOPT, RAIL, START, WARM, collocation, line, rhs


class Peer:
    """Kelly's swing-up in Opti, built once; :meth:`solve` for a pole mass."""

    options: dict = {}
    """``Opti.solver`` plugin options (here none: MX, bounds as constraints)."""

    def __init__(self, intervals: int) -> None:
        self.opti = opti = ca.Opti()
        tau, C, D = collocation()
        h = DURATION / intervals
        self.mass = opti.parameter()
        self.X = X = opti.variable(4, intervals + 1)
        self.U = U = opti.variable(1, intervals)
        self.Xc, cost = [], 0
        for k in range(intervals):
            Xc = opti.variable(4, len(tau) - 1)
            self.Xc.append((k, Xc))
            Z = ca.horzcat(X[:, k], Xc)
            slopes = Z @ C
            for j in range(len(tau) - 1):
                opti.subject_to(h * rhs(Xc[:, j], U[k], self.mass) == slopes[:, j])
                opti.subject_to(opti.bounded(-RAIL, Xc[0, j], RAIL))
            opti.subject_to(X[:, k + 1] == Z @ D)
            cost += h * U[k] ** 2
        opti.subject_to(opti.bounded(-RAIL, X[0, :], RAIL))
        opti.subject_to(opti.bounded(-FORCE_MAX, U, FORCE_MAX))
        opti.subject_to(X[:, 0] == START)
        opti.subject_to(X[:, -1] == GOAL)
        opti.minimize(cost)
        self.cost, self.tau, self.intervals = cost, tau, intervals
        self.use(warm=False)

    def use(self, warm: bool) -> None:
        """Ipopt with the cold or the warm-start options (Opti builds it at the next solve)."""
        self.opti.solver(
            "ipopt", {"print_time": False, **self.options}, {**IPOPT, **(WARM if warm else {})}
        )

    def straight_line(self) -> None:
        """The straight-line guess on every variable."""
        n = self.intervals
        fractions = np.linspace(0, 1, n + 1)
        self.opti.set_initial(self.X, np.array([line(f) for f in fractions]).T)
        self.opti.set_initial(self.U, 0)
        for k, Xc in self.Xc:
            self.opti.set_initial(Xc, np.array([line((k + t) / n) for t in self.tau[1:]]).T)

    def solve(self, mass: float, previous=None):
        """Solve for the pole ``mass`` from the straight line or ``previous`` (primal-dual)."""
        self.opti.set_value(self.mass, mass)
        if previous is None:
            self.straight_line()
        else:
            self.opti.set_initial(previous.value_variables())
            self.opti.set_initial(self.opti.lam_g, previous.value(self.opti.lam_g))
        sol = self.opti.solve_limited()
        stats = sol.stats()
        return sol, int(stats["iter_count"]), float(sol.value(self.cost)), bool(stats["success"])
