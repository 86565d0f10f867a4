"""The reference point for the speed benchmarks: a plain CasADi ``Opti``/MX transcription.

Kelly's cart-pole swing-up (SIAM Review 2017): cart 1.0 kg, pole 0.3 kg, l = 0.5 m, move 1 m in
2 s from hanging to upright, |F| <= 20 N, minimise integral F^2 dt. Radau collocation of degree 3,
force constant per interval, straight-line guess, no warm start, MX not expanded: the way most
people first write it, and so the fair baseline for ``cartpend_ocp``'s transcription.

The dynamics are typed in here (the same equations as ``docs/model.md``), on purpose
independent of the package.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

CART_MASS, POLE_MASS, LENGTH, GRAVITY = 1.0, 0.3, 0.5, 9.81
DISTANCE, DURATION, FORCE_MAX, RAIL = 1.0, 2.0, 20.0, 2.0


@dataclass(frozen=True)
class BaselineResult:
    """Timings [s], iterations and objective [N^2 s] of one baseline build and solve."""

    intervals: int
    build_seconds: float
    solve_seconds: float
    iterations: int
    objective: float
    success: bool


def _rhs(s: ca.MX, force: ca.MX) -> ca.MX:
    """Cart-pendulum dynamics, theta from upright (docs/model.md), frictionless."""
    theta, dx, dtheta = s[1], s[2], s[3]
    M, m, l, g = CART_MASS, POLE_MASS, LENGTH, GRAVITY
    c, sn = ca.cos(theta), ca.sin(theta)
    det = (M + m) * m * l**2 - (m * l * c) ** 2
    r1 = force + m * l * sn * dtheta**2
    r2 = m * g * l * sn
    xdd = (m * l**2 * r1 - m * l * c * r2) / det
    thdd = ((M + m) * r2 - m * l * c * r1) / det
    return ca.vertcat(dx, dtheta, xdd, thdd)


def build_and_solve(intervals: int = 100, degree: int = 3) -> BaselineResult:
    """Build the Opti problem, solve it from a straight line, and time both."""
    start = time.perf_counter()
    opti = ca.Opti()
    tau = [0.0, *ca.collocation_points(degree, "radau")]
    C, D, B = ca.collocation_coeff(tau[1:])
    h = DURATION / intervals
    X = opti.variable(4, intervals + 1)
    U = opti.variable(1, intervals)
    cost = 0
    for k in range(intervals):
        Xc = opti.variable(4, degree)
        for j in range(degree):
            frac = (k + tau[j + 1]) / intervals
            opti.set_initial(Xc[:2, j], [DISTANCE * frac, np.pi * (1 - frac)])
        Z = ca.horzcat(X[:, k], Xc)
        derivative = ca.mtimes(Z, C)
        for j in range(degree):
            opti.subject_to(h * _rhs(Xc[:, j], U[k]) == derivative[:, j])
            opti.subject_to(opti.bounded(-RAIL, Xc[0, j], RAIL))
        opti.subject_to(ca.mtimes(Z, D) == X[:, k + 1])
        cost += h * U[k] ** 2
    opti.minimize(cost)
    opti.subject_to(opti.bounded(-FORCE_MAX, U, FORCE_MAX))
    opti.subject_to(X[:, 0] == ca.DM([0, np.pi, 0, 0]))
    opti.subject_to(X[:, -1] == ca.DM([DISTANCE, 0, 0, 0]))
    line = np.linspace(0, 1, intervals + 1)
    opti.set_initial(X[0, :], DISTANCE * line)
    opti.set_initial(X[1, :], np.pi * (1 - line))
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "tol": 1e-8})
    build = time.perf_counter() - start
    start = time.perf_counter()
    sol = opti.solve_limited()
    solve = time.perf_counter() - start
    stats = sol.stats()
    return BaselineResult(
        intervals=intervals,
        build_seconds=build,
        solve_seconds=solve,
        iterations=int(stats["iter_count"]),
        objective=float(sol.value(cost)),
        success=bool(stats["success"]),
    )


if __name__ == "__main__":
    print(build_and_solve())
