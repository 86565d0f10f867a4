"""Kelly's cart-pole swing-up as every peer states it, typed in independently of the package.

M. Kelly, SIAM Review 59(4), 2017: cart 1.0 kg, pole 0.3 kg (a point mass), l = 0.5 m, move the
cart 1 m in 2 s from hanging (theta = pi, theta from upright) to upright, |F| <= 20 N,
|x| <= 2 m, minimise integral F^2 dt with the force held per interval. Radau collocation of
degree 3, straight-line guess. The pole's mass is the parameter a re-solve changes.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

CART_MASS, POLE_MASS, LENGTH, GRAVITY = 1.0, 0.3, 0.5, 9.81
DISTANCE, DURATION, FORCE_MAX, RAIL = 1.0, 2.0, 20.0, 2.0
DEGREE = 3
START, GOAL = [0.0, np.pi, 0.0, 0.0], [DISTANCE, 0.0, 0.0, 0.0]
IPOPT = {"print_level": 0, "sb": "yes", "tol": 1e-8}
"""Ipopt's options for every peer: its defaults, quiet, the project's tolerance."""
PUSHES = ("bound_push", "bound_frac", "slack_bound_push", "slack_bound_frac", "mult_bound_push")
WARM = {"warm_start_init_point": "yes", "mu_init": 1e-6} | {f"warm_start_{k}": 1e-9 for k in PUSHES}
"""Ipopt's options for a primal-dual warm start (the usual ones; the project uses the same)."""


def rhs(s, force, pole_mass):
    """Cart-pendulum dynamics ``ds/dt`` (theta from upright, frictionless), MX or SX."""
    theta, dx, dtheta = s[1], s[2], s[3]
    M, m, l, g = CART_MASS, pole_mass, LENGTH, GRAVITY
    c, sn = ca.cos(theta), ca.sin(theta)
    det = (M + m) * m * l**2 - (m * l * c) ** 2
    r1 = force + m * l * sn * dtheta**2
    r2 = m * g * l * sn
    xdd = (m * l**2 * r1 - m * l * c * r2) / det
    thdd = ((M + m) * r2 - m * l * c * r1) / det
    return ca.vertcat(dx, dtheta, xdd, thdd)


def collocation():
    """``tau`` (0 and the Radau points) and CasADi's ``C, D`` matrices."""
    tau = [0.0, *ca.collocation_points(DEGREE, "radau")]
    C, D, _ = ca.collocation_coeff(tau[1:])
    return tau, C, D


def line(fraction):
    """The straight-line guess ``(x, theta, dx, dtheta)`` at a fraction of the horizon.

    From the start to the goal at constant speed (the package's ``linear`` warm start), the
    force 0: every tool starts from the same point.
    """
    return [DISTANCE * fraction, np.pi * (1 - fraction), DISTANCE / DURATION, -np.pi / DURATION]
