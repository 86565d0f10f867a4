"""The five phases built exactly: swings simulated, carries in closed form, carries solved.

A raise (a :class:`~cartpend_ocp.seed.transfer.Transfer` from the start) and two carry
durations fix the rest: the swing over and the lowering are each the constant-force transfer
to rest at their end angle from wherever the carry before left the cart. :func:`solve_carries`
finds the durations that leave the cart at rest at the goal; :func:`build` lays the phases
on nodes every :data:`DT` [s] with an exact sampler between them.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from cartpend_ocp.physics.model import CartPendulum
from cartpend_ocp.physics.simulation import integrate_grid, integrate_intervals
from cartpend_ocp.physics.trajectory import Phase, StateSampler, Trajectory
from cartpend_ocp.seed.analytic import carry_force, carry_states
from cartpend_ocp.seed.transfer import Transfer, TransferError, transfer

DT = 0.005
"""Node spacing of the trajectory [s] (the seed's); exact sampling between the nodes."""
PHASE_NAMES = ("raise", "carry", "swing", "brake", "lower")
GOAL_TOL = 1e-10
"""Newton on the carries stops when the goal is missed by less (x [m] and dx [m/s])."""
NEWTON_STEPS = 25
"""Most Newton steps on the carries."""
FD_STEP = 1e-6
"""Finite-difference step [s] of the carries' Jacobian."""
FRICTION_CARRY_DT = DT / 8
"""Node spacing [s] of a carry with cart friction: its force varies with the cart's speed,
and held between nodes (the CSV's meaning) it makes the re-integrated trajectory drift by
~h^2 (6e-5 rad/s at the end of a friction course at 5 ms, 1e-6 at 0.625 ms)."""


class CarryError(ValueError):
    """No carry durations bring the cart to rest at the goal."""


@dataclass(frozen=True)
class Carries:
    """Carry durations ``(t2, t4)`` [s] and the swing and lowering they lead to."""

    durations: tuple[float, float]
    swing: Transfer
    lower: Transfer

    @property
    def end(self) -> np.ndarray:
        """The final state (4,)."""
        return self.lower.end


@dataclass(frozen=True)
class FivePhases:
    """The built trajectory, its three transfers (raise, swing, lower) and the carries [s]."""

    trajectory: Trajectory
    transfers: tuple[Transfer, Transfer, Transfer]
    carry_durations: tuple[float, float]


def after_carry(model: CartPendulum, state: np.ndarray, duration: float) -> np.ndarray:
    """The state (4,) after holding the angle of ``state`` (at rest in theta) ``duration`` [s]."""
    return carry_states(model, state, np.array([duration]))[0]


def through(
    model: CartPendulum, raised: Transfer, theta_m: float, theta_d: float, t2: float, t4: float
) -> Carries:
    """Carry ``t2``, swing over to ``theta_m``, carry ``t4``, lower to ``theta_d`` [rad]."""
    swing = transfer(model, after_carry(model, raised.end, t2), theta_m)
    lower = transfer(model, after_carry(model, swing.end, t4), theta_d)
    return Carries((float(t2), float(t4)), swing, lower)


def solve_carries(
    model: CartPendulum,
    raised: Transfer,
    theta_m: float,
    theta_d: float,
    goal_x: float,
    guess: tuple[float, float],
) -> Carries:
    """Carries that end at rest at ``goal_x`` [m]: damped Newton on ``(t2, t4)``.

    From ``guess`` [s] (the frictionless closed form; without friction it already meets
    :data:`GOAL_TOL`), the Jacobian by forward differences. The iterates may leave
    ``t >= 0`` (the closed forms of the carries hold for negative times too); the solution
    may not.

    Raises
    ------
    CarryError
        When Newton does not reach :data:`GOAL_TOL`, a carry of the solution would be
        negative, or a trial's swing has no constant force.
    """

    def residual(t: np.ndarray) -> tuple[np.ndarray, Carries]:
        found = through(model, raised, theta_m, theta_d, *t)
        return np.array([found.end[0] - goal_x, found.end[2]]), found

    t = np.asarray(guess, dtype=float)
    try:
        r, found = residual(t)
        for _ in range(NEWTON_STEPS):
            if np.max(np.abs(r)) <= GOAL_TOL:
                return _non_negative(residual, t, found)
            t, r, found = _newton_step(residual, t, r)
    except TransferError as err:
        raise CarryError(f"carries: {err}") from None
    raise CarryError(
        f"carries: Newton on (t2, t4) stopped at ({t[0]:.6g}, {t[1]:.6g}) s missing the goal "
        f"by {r[0]:.3g} m at {r[1]:.3g} m/s"
    )


Residual = Callable[[np.ndarray], tuple[np.ndarray, Carries]]
"""The miss ``(x - goal_x, dx)`` (2,) [m, m/s] of the carries ``(t2, t4)`` (2,) [s], and them."""


def _non_negative(residual: Residual, t: np.ndarray, found: Carries) -> Carries:
    """``found`` when both carries are >= 0; within 1e-9 s of zero they are set to zero."""
    if np.any(t < -1e-9):
        raise CarryError(
            f"carries: the goal is reached at rest only with (t2, t4) = ({t[0]:.4g}, "
            f"{t[1]:.4g}) s, a negative carry"
        )
    if np.any(t < 0):
        r, found = residual(np.maximum(t, 0.0))
        if np.max(np.abs(r)) > 1e3 * GOAL_TOL:
            raise CarryError(
                f"carries: rounded to ({max(t[0], 0):.3g}, {max(t[1], 0):.3g}) s they miss "
                f"the goal by {np.max(np.abs(r)):.3g}"
            )
    return found


def _newton_step(
    residual: Residual, t: np.ndarray, r: np.ndarray
) -> tuple[np.ndarray, np.ndarray, Carries]:
    """One damped Newton step; the step is halved until the miss shrinks."""
    jacobian = np.column_stack([(residual(t + FD_STEP * e)[0] - r) / FD_STEP for e in np.eye(2)])
    step = np.linalg.solve(jacobian, -r)
    size = 1.0
    while size > 1e-3:
        try:
            r_new, found_new = residual(t + size * step)
        except TransferError:
            size *= 0.5
            continue
        if np.linalg.norm(r_new) < np.linalg.norm(r):
            return t + size * step, r_new, found_new
        size *= 0.5
    raise CarryError(
        f"carries: no Newton step from ({t[0]:.6g}, {t[1]:.6g}) s reduces the miss "
        f"({r[0]:.3g} m, {r[1]:.3g} m/s)"
    )


def build(model: CartPendulum, raised: Transfer, carries: Carries) -> FivePhases:
    """The trajectory (label ``complete``) of the raise and the carries, starting at t = 0."""
    t2, t4 = carries.durations
    parts = (raised, t2, carries.swing, t4, carries.lower)
    pieces, t0, state = [], 0.0, raised.start
    for name, part in zip(PHASE_NAMES, parts, strict=True):
        if isinstance(part, Transfer):
            piece = _transfer_piece(model, name, part, t0)
        else:
            piece = _carry_piece(model, name, state, part, t0)
        pieces.append(piece)
        t0, state = piece.end, piece.end_state
    transfers = (raised, carries.swing, carries.lower)
    return FivePhases(_join(model, pieces), transfers, carries.durations)


@dataclass(frozen=True)
class _Piece:
    """One phase's nodes (both ends included), its force and how to sample inside it."""

    t: np.ndarray
    states: np.ndarray
    force: np.ndarray
    constant: float | None
    name: str

    @property
    def start(self) -> float:
        return float(self.t[0])

    @property
    def end(self) -> float:
        return float(self.t[-1])

    @property
    def end_state(self) -> np.ndarray:
        return self.states[-1]


def _transfer_piece(model: CartPendulum, name: str, swing: Transfer, t0: float) -> _Piece:
    """Nodes every :data:`DT` through a transfer, one CVODES run; the last is its rest."""
    local = np.arange(0.0, swing.duration, DT)
    local = local[swing.duration - local > 1e-9]
    times = np.append(local, swing.duration)
    inner = np.empty((0, 4))
    if times.size > 2:
        inner = integrate_grid(model, swing.start, swing.force, times)[:-1]
    states = np.vstack([swing.start, inner, swing.end])
    return _Piece(t0 + times, states, np.full(times.size, swing.force), swing.force, name)


def _carry_piece(
    model: CartPendulum, name: str, start: np.ndarray, duration: float, t0: float
) -> _Piece:
    """Nodes through a carry, closed form, at most :data:`DT` apart.

    :data:`FRICTION_CARRY_DT` apart with cart friction.

    The carry force ``(M+m) g tan(theta) + B_c(dx(t))`` varies with the cart's speed where
    there is cart friction; a node's force, held until the next node, is the law's value
    at the interval's middle (the re-integrated interval then misses the next node by
    ~1e-7 instead of ~2e-4 with the value at its start; without friction it is exact).
    """
    spacing = FRICTION_CARRY_DT if _cart_friction(model) else DT
    count = max(1, int(math.ceil(duration / spacing))) if duration > 0 else 0
    tau = np.linspace(0.0, duration, count + 1)
    states = carry_states(model, start, tau)
    middles = carry_states(model, start, np.append(0.5 * (tau[1:] + tau[:-1]), tau[-1]))
    return _Piece(t0 + tau, states, carry_force(model, start[1], middles[:, 2]), None, name)


def _cart_friction(model: CartPendulum) -> bool:
    return model.friction.cart_viscous != 0.0 or model.friction.cart_coulomb != 0.0


def _join(model: CartPendulum, pieces: list[_Piece]) -> Trajectory:
    """Concatenate the phases; a boundary node carries the force of the phase it starts."""
    kept = [p for p in pieces if p.t.size > 1]
    t = np.concatenate([kept[0].t] + [p.t[1:] for p in kept[1:]])
    states = np.vstack([kept[0].states] + [p.states[1:] for p in kept[1:]])
    force = np.concatenate([p.force[:-1] for p in kept] + [kept[-1].force[-1:]])
    phases = tuple(Phase(p.name, p.start, p.end) for p in pieces)
    return Trajectory(
        t, states, force, phases=phases, label="complete", sampler=_sampler(model, kept)
    )


def _sampler(model: CartPendulum, pieces: list[_Piece]) -> StateSampler:
    """Exact states between the nodes.

    The carries in closed form, the transfers integrated from the node before under their
    constant force.
    """

    def sample(times: np.ndarray) -> np.ndarray:
        times = np.atleast_1d(np.asarray(times, dtype=float))
        out = np.empty((times.size, 4))
        done = np.zeros(times.size, dtype=bool)
        for piece in pieces:
            inside = ~done & (times >= piece.start) & (times <= piece.end)
            if np.any(inside):
                out[inside] = _sample_piece(model, piece, times[inside])
                done |= inside
        return out

    return sample


def _sample_piece(model: CartPendulum, piece: _Piece, times: np.ndarray) -> np.ndarray:
    if piece.constant is None:
        return carry_states(model, piece.states[0], times - piece.start)
    k = np.clip(np.searchsorted(piece.t, times, side="right") - 1, 0, piece.t.size - 1)
    h = times - piece.t[k]
    out = piece.states[k].copy()
    between = h > 0
    if np.any(between):
        out[between] = integrate_intervals(
            model, piece.states[k[between]], piece.constant, h[between]
        )
    return out
