"""A measured negative: SQP with HPIPM's Riccati QPs against Ipopt on Kelly's swing-up.

``python benchmarks/sqp_hpipm.py [N ...]`` (default N = 100; under a minute) states Kelly's
swing-up (``peers/kelly.py``) once, in the stage order a Riccati solver reads (``x_0, u_0, x_1,
..., x_N`` with ``u_k`` the force and the interval's collocation states; per interval the gap
row first, then the collocation rows), and solves it with CasADi's ``sqpmethod`` whose QPs go
to HPIPM (bundled with CasADi 3.8) and with Ipopt, from the straight line and, after the pole
mass is raised by 10 %, from the previous primal-dual point. It prints the medians of three
calls. The findings are in ``benchmarks/README.md`` ("Not met, and why"): why this is not a
backend.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent / "peers"))
import kelly  # noqa: E402 - the peers' problem statement, beside this file

QUIET = {"print_time": False, "error_on_fail": False}
SQP = {
    "qpsol": "hpipm",
    "max_iter": 100,
    "tol_pr": 1e-8,
    "tol_du": 1e-8,
    "convexify_strategy": "regularize",  # HPIPM needs a convex QP; Kelly's Lagrangian is not
    "convexify_margin": 1e-6,
    "print_header": False,
    "print_iteration": False,
    "print_status": False,
}


def stagewise(intervals: int) -> tuple[dict, dict, np.ndarray, int]:
    """The NLP, its bounds, the straight-line guess and the controls per stage."""
    tau, C, D = kelly.collocation()
    d, h, inf = len(tau) - 1, kelly.DURATION / intervals, ca.inf
    mass = ca.SX.sym("mass")
    w, lo, hi, guess, g, cost = [], [], [], [], [], 0

    def add(var, low, high, start):
        w.append(var)
        lo.extend(low), hi.extend(high), guess.extend(start)

    X = ca.SX.sym("X0", 4)
    add(X, kelly.START, kelly.START, kelly.line(0))
    for k in range(intervals):
        U, Xc = ca.SX.sym(f"U{k}"), ca.SX.sym(f"Xc{k}", 4, d)
        add(U, [-kelly.FORCE_MAX], [kelly.FORCE_MAX], [0])
        for j in range(d):
            add(Xc[:, j], [-kelly.RAIL, -inf, -inf, -inf], [kelly.RAIL, inf, inf, inf],
                kelly.line((k + tau[j + 1]) / intervals))  # fmt: skip
        Z, Xn = ca.horzcat(X, Xc), ca.SX.sym(f"X{k + 1}", 4)
        g.append(Xn - Z @ D)
        g += [h * kelly.rhs(Xc[:, j], U, mass) - (Z @ C)[:, j] for j in range(d)]
        last = k + 1 == intervals
        low = kelly.GOAL if last else [-kelly.RAIL, -inf, -inf, -inf]
        high = kelly.GOAL if last else [kelly.RAIL, inf, inf, inf]
        add(Xn, low, high, kelly.line((k + 1) / intervals))
        X, cost = Xn, cost + h * U**2
    nlp = {"x": ca.vertcat(*w), "p": mass, "f": cost, "g": ca.vertcat(*g)}
    return nlp, {"lbx": lo, "ubx": hi, "lbg": 0, "ubg": 0}, np.array(guess), 1 + 4 * d


def solvers(intervals: int) -> tuple[dict[str, tuple[ca.Function, ca.Function]], dict, np.ndarray]:
    """Per method its cold and warm solver, the bounds and the guess."""
    nlp, bounds, guess, nu = stagewise(intervals)
    stages = {"N": intervals, "nx": [4] * (intervals + 1), "nu": [nu] * intervals + [0],
              "ng": [nu - 1] * intervals + [0], "hpipm": {"mode": "robust"},
              "error_on_fail": False}  # fmt: skip
    sqp = ca.nlpsol("sqp", "sqpmethod", nlp, {**QUIET, **SQP, "qpsol_options": stages})
    made = {
        "ipopt": tuple(
            ca.nlpsol(
                f"ipopt{w}",
                "ipopt",
                nlp,
                {**QUIET, "ipopt": {**kelly.IPOPT, **(kelly.WARM if w else {})}},
            )
            for w in (False, True)
        ),
        "sqp + hpipm": (sqp, sqp),
    }
    return made, bounds, guess


def _median_call(solver: ca.Function, **arguments) -> tuple[dict, float]:
    times = []
    for _ in range(3):
        began = time.perf_counter()
        result = solver(**arguments)
        times.append(time.perf_counter() - began)
    return result, float(np.median(times))


def main(argv: list[str]) -> int:
    """Each N: both methods cold from the straight line, then warm from Ipopt's optimum."""
    for intervals in [int(a) for a in argv] or [100]:
        made, bounds, guess = solvers(intervals)
        optimum = None
        for name, (cold, warm) in made.items():
            result, seconds = _median_call(cold, x0=guess, p=kelly.POLE_MASS, **bounds)
            _report(intervals, f"{name} cold", cold, result, seconds)
            optimum = optimum or result  # Ipopt's, the same start for both
            start = {"x0": optimum["x"], "lam_x0": optimum["lam_x"], "lam_g0": optimum["lam_g"]}
            again, seconds = _median_call(warm, p=1.1 * kelly.POLE_MASS, **start, **bounds)
            _report(intervals, f"{name} warm (pole mass +10 %)", warm, again, seconds)
    return 0


def _report(intervals: int, what: str, solver: ca.Function, result: dict, seconds: float) -> None:
    stats = solver.stats()
    print(f"N={intervals} {what}: {1e3 * seconds:.1f} ms, {stats['iter_count']} it, "
          f"J {float(result['f']):.6f}, {stats['return_status']}")  # fmt: skip


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
