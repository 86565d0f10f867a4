"""Adaptive simulation of the cart-pendulum with CVODES, and precise event location.

Two entry points:

- :func:`integrate_interval` (and the batched :func:`integrate_intervals`) carry a state over
  one interval of constant force, exact to the integrator's tolerance. The CasADi integrator
  behind them is built once per model, over unit time with the force and the interval length as
  parameters (``ds/dtau = h f(s, F)``), so a call costs about a tenth of a millisecond and a
  negative ``h`` integrates backwards.
- :func:`simulate` integrates a force signal (a constant, a :class:`Trajectory` held piecewise
  constant, or a callable ``force(t, s)``) over a time span, records the states on an output
  grid and stops at terminal events, located to ~1e-13 s by root-finding on re-integrations
  from the last grid point.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

from cartpend_ocp.model import STATE_NAMES, CartPendulum
from cartpend_ocp.trajectory import Trajectory

RTOL = 1e-13
"""Relative tolerance of every CVODES integration."""
ATOL = 1e-15
"""Absolute tolerance of every CVODES integration."""

ForceSignal = float | Trajectory | Callable[[float, np.ndarray], float]
"""A constant [N], a trajectory whose ``force_at`` (zero-order hold) is applied, or
``force(t [s], s (4,)) -> F [N]``."""

Stepper = Callable[[float, np.ndarray, float], np.ndarray]
"""``step(t, s, h)``: the state ``h`` [s] after ``(t, s)`` (the force is fixed by ``t``)."""


# --- one interval of constant force ---------------------------------------------------------
@lru_cache(maxsize=32)
def interval_integrator(model: CartPendulum) -> ca.Function:
    """CVODES integrator ``(x0[4], p=[F, h]) -> xf[4]`` over one interval, cached per model."""
    s, p = ca.SX.sym("s", 4), ca.SX.sym("p", 2)
    dae = {"x": s, "p": p, "ode": p[1] * model.rhs(s, p[0])}
    return ca.integrator("interval", "cvodes", dae, 0.0, 1.0, cvodes_options())


def integrate_interval(model: CartPendulum, s0: np.ndarray, force: float, h: float) -> np.ndarray:
    """State after holding ``force`` [N] for ``h`` [s] from ``s0`` (4,); ``h < 0`` goes back."""
    result = interval_integrator(model)(x0=np.asarray(s0, dtype=float), p=[force, h])
    return np.asarray(result["xf"]).ravel()


def integrate_intervals(
    model: CartPendulum, s0: np.ndarray, force: np.ndarray, h: np.ndarray
) -> np.ndarray:
    """Batched :func:`integrate_interval`: states (K, 4), forces (K,) [N], lengths (K,) [s]."""
    s0 = np.atleast_2d(np.asarray(s0, dtype=float))
    k = s0.shape[0]
    params = np.vstack([np.broadcast_to(force, (k,)), np.broadcast_to(h, (k,))])
    result = interval_integrator(model).map(k)(x0=s0.T, p=params)
    return np.asarray(result["xf"]).T


def cvodes_options() -> dict[str, float]:
    """Options of every CVODES integration (here, in dense and portrait): tolerances, step cap."""
    return {"abstol": ATOL, "reltol": RTOL, "max_num_steps": 100000}


# --- events ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class Event:
    """A zero crossing of ``function(t [s], s (4,)) -> float`` to detect during a simulation.

    Attributes
    ----------
    name : label reported in :class:`EventHit`.
    function : the event function; a crossing is a strict change of sign across a step.
    direction : +1 only rising crossings count, -1 only falling ones, 0 both.
    terminal : stop the simulation at the first crossing.
    """

    name: str
    function: Callable[[float, np.ndarray], float]
    direction: int = 0
    terminal: bool = True

    def crossed(self, before: float, after: float) -> bool:
        """True when the values at a step's ends make a crossing in the allowed direction."""
        if before == 0.0 or not (before * after < 0.0 or after == 0.0):
            return False
        return self.direction == 0 or self.direction * (after - before) > 0.0


def state_event(
    component: str, value: float = 0.0, *, direction: int = 0, terminal: bool = True
) -> Event:
    """Event: the state ``component`` (``"x"``, ``"theta"``, ``"dx"``, ``"dtheta"``) crosses
    ``value`` (in that component's SI unit)."""
    index = STATE_NAMES.index(component)
    return Event(
        name=f"{component}={value:g}",
        function=lambda t, s: float(s[index] - value),
        direction=direction,
        terminal=terminal,
    )


@dataclass(frozen=True)
class EventHit:
    """An event found: its ``name``, time ``t`` [s] and the state (4,) there."""

    name: str
    t: float
    state: np.ndarray
    terminal: bool


@dataclass(frozen=True)
class SimulationResult:
    """Outcome of :func:`simulate`.

    Attributes
    ----------
    trajectory : the states on the output grid (label ``"simulation"``), ending at the
        terminal event if one occurred; ``force`` holds the applied force at each node.
    events : every event found, in time order.
    """

    trajectory: Trajectory
    events: tuple[EventHit, ...]

    @property
    def terminated(self) -> EventHit | None:
        """The terminal event that stopped the run, or None when it reached ``t_end``."""
        return next((e for e in self.events if e.terminal), None)

    def first(self, name: str) -> EventHit | None:
        """The first event called ``name``, or None."""
        return next((e for e in self.events if e.name == name), None)


# --- the force signal -----------------------------------------------------------------------
def _signal(
    model: CartPendulum, force: ForceSignal
) -> tuple[Stepper, Callable[[float, np.ndarray], float], np.ndarray]:
    """A stepper, the force's value ``(t, s) -> F`` and the times where the force jumps."""
    if isinstance(force, Trajectory):

        def held(t: float, s: np.ndarray) -> float:
            return float(force.force_at(t))

        return (lambda t, s, h: integrate_interval(model, s, held(t, s), h)), held, force.t
    if callable(force):
        return _callable_stepper(model, force), lambda t, s: float(force(t, s)), np.empty(0)
    value = float(force)
    return (
        (lambda t, s, h: integrate_interval(model, s, value, h)),
        (lambda t, s: value),
        (np.empty(0)),
    )


def _callable_stepper(model: CartPendulum, force: Callable) -> Stepper:
    """CVODES over ``[t, t + h]`` for a force law ``force(t, s)``.

    The law is traced with CasADi symbols when it allows it (arithmetic and ``casadi``
    functions); otherwise it is wrapped as a callback with finite-difference derivatives.
    """
    s, p, tau = ca.SX.sym("s", 4), ca.SX.sym("p", 2), ca.SX.sym("tau")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            law = ca.SX(force(p[0] + p[1] * tau, s))
    except Exception:
        return _callback_stepper(model, force)
    dae = {"t": tau, "x": s, "p": p, "ode": p[1] * model.rhs(s, law)}
    integrator = ca.integrator("law", "cvodes", dae, 0.0, 1.0, cvodes_options())
    return lambda t, s0, h: np.asarray(integrator(x0=s0, p=[t, h])["xf"]).ravel()


class _ForceCallback(ca.Callback):
    """A Python force law ``force(t, s)`` as a CasADi function (finite-difference derivatives)."""

    def __init__(self, law: Callable[[float, np.ndarray], float]):
        ca.Callback.__init__(self)
        self._law = law
        self.construct("force_law", {"enable_fd": True})

    def get_n_in(self) -> int:
        return 2

    def get_n_out(self) -> int:
        return 1

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(1, 1) if i == 0 else ca.Sparsity.dense(4, 1)

    def eval(self, arg: list) -> list:
        return [float(self._law(float(arg[0]), np.asarray(arg[1]).ravel()))]


def _callback_stepper(model: CartPendulum, force: Callable) -> Stepper:
    callback = _ForceCallback(force)
    s, p, tau = ca.MX.sym("s", 4), ca.MX.sym("p", 2), ca.MX.sym("tau")
    ode = p[1] * model.rhs(s, callback(p[0] + p[1] * tau, s))
    integrator = ca.integrator(
        "law", "cvodes", {"t": tau, "x": s, "p": p, "ode": ode}, 0.0, 1.0, cvodes_options()
    )

    def step(t: float, s0: np.ndarray, h: float) -> np.ndarray:
        _ = callback  # the integrator needs the callback alive
        return np.asarray(integrator(x0=s0, p=[t, h])["xf"]).ravel()

    return step


# --- simulation -----------------------------------------------------------------------------
def simulate(
    model: CartPendulum,
    s0: np.ndarray,
    force: ForceSignal,
    t_end: float,
    *,
    t0: float = 0.0,
    dt_out: float = 0.01,
    events: Sequence[Event] = (),
    label: str = "simulation",
) -> SimulationResult:
    """Integrate the model from ``s0`` at ``t0`` to ``t_end`` [s] under a force signal.

    Parameters
    ----------
    model : the cart-pendulum.
    s0 : (4,) initial state ``(x, theta, dx, dtheta)`` [m, rad, m/s, rad/s].
    force : a constant [N], a :class:`Trajectory` (its force held piecewise constant), or a
        callable ``force(t, s) -> F``.
    t_end : final time [s].
    dt_out : output grid spacing [s]; a trajectory force's jump times are added to the grid,
        so no step straddles a jump. Events are looked for across each step, so two
        crossings of the same function within ``dt_out`` are missed.
    events : :class:`Event` s to locate; the first terminal one ends the run.
    label : the trajectory's label.

    Returns
    -------
    SimulationResult
        The trajectory on the grid (up to the terminal event) and the events found.
    """
    step, force_value, jumps = _signal(model, force)
    grid = _output_grid(t0, t_end, dt_out, jumps)
    times, states, hits = [grid[0]], [np.asarray(s0, dtype=float)], []
    for t_next in grid[1:]:
        t, s = times[-1], states[-1]
        s_next = step(t, s, t_next - t)
        found = _events_in_step(step, events, t, s, t_next, s_next)
        hits.extend(found)
        stop = next((hit for hit in found if hit.terminal), None)
        if stop is not None:
            times, states = _append_node(times, states, stop.t, stop.state)
            break
        times.append(t_next)
        states.append(s_next)
    states_arr = np.array(states)
    forces = np.array([force_value(t, s) for t, s in zip(times, states_arr, strict=True)])
    trajectory = Trajectory(t=np.array(times), states=states_arr, force=forces, label=label)
    return SimulationResult(trajectory=trajectory, events=tuple(hits))


def _output_grid(t0: float, t_end: float, dt_out: float, jumps: np.ndarray) -> np.ndarray:
    """Uniform grid from ``t0`` to ``t_end`` plus the force's jump times inside it; a grid
    point within 1e-12 s of a jump gives way to the jump."""
    if not t_end > t0 or not dt_out > 0:
        raise ValueError(f"simulate: need t_end > t0 and dt_out > 0 (got {t0}, {t_end}, {dt_out})")
    count = max(1, int(np.ceil((t_end - t0) / dt_out - 1e-9)))
    uniform = np.linspace(t0, t_end, count + 1)
    tol = 1e-12 * max(1.0, abs(t_end))
    inside = np.unique(jumps[(jumps > t0 + tol) & (jumps < t_end - tol)])
    if inside.size:
        gap = np.min(np.abs(uniform[1:-1, None] - inside[None, :]), axis=1)
        uniform = np.concatenate([[t0], uniform[1:-1][gap > tol], [t_end]])
    return np.unique(np.concatenate([uniform, inside]))


def _append_node(times: list, states: list, t: float, s: np.ndarray) -> tuple[list, list]:
    """Append the event node, replacing the last node if it is the same instant."""
    if t - times[-1] <= 1e-12 * max(1.0, abs(t)) and len(times) > 1:
        times, states = times[:-1], states[:-1]
    return [*times, t], [*states, s]


def _events_in_step(
    step: Stepper,
    events: Sequence[Event],
    t: float,
    s: np.ndarray,
    t_next: float,
    s_next: np.ndarray,
) -> list[EventHit]:
    """Events crossed between ``(t, s)`` and ``(t_next, s_next)``, located and time-ordered;
    only those up to the first terminal one."""
    hits = []
    for event in events:
        before, after = event.function(t, s), event.function(t_next, s_next)
        if event.crossed(before, after):
            t_hit = _locate(
                lambda tau, e=event: e.function(t + tau, step(t, s, tau)), t_next - t, before, after
            )
            hits.append(EventHit(event.name, t + t_hit, step(t, s, t_hit), event.terminal))
    hits.sort(key=lambda hit: hit.t)
    first_stop = next((i for i, hit in enumerate(hits) if hit.terminal), len(hits) - 1)
    return hits[: first_stop + 1]


def _locate(
    phi: Callable[[float], float], h: float, phi_0: float, phi_h: float, tol: float = 1e-14
) -> float:
    """Root of ``phi`` on ``[0, h]`` given a sign change there.

    Illinois false position, with a bisection whenever two steps fail to halve the bracket.
    Returns the bracket's end on the far side of the crossing (where ``phi`` has the sign of
    ``phi_h`` or is zero), so a located event is never early.
    """
    lo, hi, f_lo, f_hi = 0.0, h, phi_0, phi_h
    kept, width = 0, h
    for iteration in range(200):
        if hi - lo <= tol * max(1.0, abs(h)) or f_hi == 0.0:
            break
        mid = (f_lo * hi - f_hi * lo) / (f_lo - f_hi)
        if iteration % 2 == 1 and hi - lo > 0.5 * width:
            mid = 0.5 * (lo + hi)
        if iteration % 2 == 1:
            width = hi - lo
        if not lo < mid < hi:
            mid = 0.5 * (lo + hi)
        f_mid = phi(mid)
        if f_mid == 0.0:
            return mid
        if np.sign(f_mid) == np.sign(f_hi):
            hi, f_hi = mid, f_mid
            f_lo = f_lo / 2 if kept == -1 else f_lo
            kept = -1
        else:
            lo, f_lo = mid, f_mid
            f_hi = f_hi / 2 if kept == 1 else f_hi
            kept = 1
    return hi
