"""Adaptive simulation of the cart-pendulum with CVODES, and precise event location.

Three entry points:

- :func:`integrate_interval` (and the batched :func:`integrate_intervals`) carry a state over
  one interval of constant force, exact to the integrator's tolerance. The CasADi integrator
  behind them is built once per model, over unit time with the force and the interval length as
  parameters (``ds/dtau = h f(s, F)``), so a call costs about a tenth of a millisecond and a
  negative ``h`` integrates backwards.
  :func:`integrate_intervals` remembers the intervals it and :func:`simulate` integrated
  (keyed by the inputs bit for bit, so an answer from memory is the very number a new
  integration gives): verifying a trajectory just simulated costs no second integration.
- :func:`integrate_grid` carries a state through many output times under one constant force
  in a single CVODES run (the integrator's own output grid), rather than one call per time.
- :func:`simulate` integrates a force signal (a constant, a :class:`Trajectory` held piecewise
  constant, or a callable ``force(t, s)``) over a time span, records the states on an output
  grid and stops at terminal events, located to ~1e-13 s by root-finding on re-integrations
  from the last grid point. Each output step restarts CVODES from the step's first node; under
  a piecewise-constant force up to :data:`RUN_STEPS` such steps are chained in one call.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import casadi as ca
import numpy as np

from cartpend_ocp.physics.model import STATE_NAMES, CartPendulum
from cartpend_ocp.physics.trajectory import Trajectory

RTOL = 1e-13
"""Relative tolerance of every CVODES integration."""
ATOL = 1e-15
"""Absolute tolerance of every CVODES integration."""
RUN_STEPS = 64
"""Output steps of :func:`simulate` chained in one CasADi call (events are looked for after
each such run, so a terminal event wastes at most this many steps)."""
MEMORY = 20_000
"""Interval integrations :func:`integrate_intervals` remembers per model, for the last
:data:`MODELS_REMEMBERED` models (the oldest are forgotten): a few MB at the most."""
MODELS_REMEMBERED = 4

ForceSignal = float | Trajectory | Callable[[float, np.ndarray], float]
"""A constant [N], a trajectory whose ``force_at`` (zero-order hold) is applied, or
``force(t [s], s (4,)) -> F [N]``."""

Stepper = Callable[[float, np.ndarray, float], np.ndarray]
"""``step(t, s, h)``: the state ``h`` [s] after ``(t, s)`` (the force is fixed by ``t``)."""


# --- one interval of constant force ---------------------------------------------------------
@lru_cache(maxsize=32)
def unit_time_ode(model: CartPendulum) -> dict[str, ca.SX]:
    """The ODE ``ds/dtau = h f(s, F)`` over unit time with ``p = [F, h]``.

    As CasADi's integrator takes it (``x``, ``p``, ``ode``): derived once per model.
    """
    s, p = ca.SX.sym("s", 4), ca.SX.sym("p", 2)
    return {"x": s, "p": p, "ode": p[1] * model.rhs(s, p[0])}


@lru_cache(maxsize=32)
def interval_integrator(model: CartPendulum) -> ca.Function:
    """CVODES integrator ``(x0[4], p=[F, h]) -> xf[4]`` over one interval, cached per model."""
    return ca.integrator("interval", "cvodes", unit_time_ode(model), 0.0, 1.0, cvodes_options())


def integrate_interval(model: CartPendulum, s0: np.ndarray, force: float, h: float) -> np.ndarray:
    """State after holding ``force`` [N] for ``h`` [s] from ``s0`` (4,); ``h < 0`` goes back."""
    result = interval_integrator(model)(x0=np.asarray(s0, dtype=float), p=[force, h])
    return np.asarray(result["xf"]).ravel()


def integrate_intervals(
    model: CartPendulum, s0: np.ndarray, force: np.ndarray, h: np.ndarray
) -> np.ndarray:
    """Batched :func:`integrate_interval`: states (K, 4), forces (K,) [N], lengths (K,) [s].

    Intervals integrated before (here or by :func:`simulate`) with the same inputs, bit for
    bit, are answered from memory; the others in one mapped CVODES call.
    """
    s0 = np.atleast_2d(np.asarray(s0, dtype=float))
    k = s0.shape[0]
    inputs = np.column_stack([s0, np.broadcast_to(force, (k,)), np.broadcast_to(h, (k,))])
    memory = _memory(model)
    keys = [row.tobytes() for row in inputs]
    known = [memory.get(key) for key in keys]
    missing = [i for i, end in enumerate(known) if end is None]
    if missing:
        mapped = interval_integrator(model).map(len(missing))
        ends = np.asarray(mapped(x0=inputs[missing, :4].T, p=inputs[missing, 4:].T)["xf"]).T
        for i, end in zip(missing, ends, strict=True):
            known[i] = end
        _remember(model, [keys[i] for i in missing], ends)
    return np.array(known).reshape(k, 4)


@lru_cache(maxsize=MODELS_REMEMBERED)
def _memory(model: CartPendulum) -> dict[bytes, np.ndarray]:
    """A model's interval ends (4,) by the bytes of their inputs ``[s0 (4), F, h]``."""
    return {}


def _remember(model: CartPendulum, keys: list[bytes], ends: np.ndarray) -> None:
    """Store interval ends (K, 4) under their keys.

    Forgetting the oldest beyond :data:`MEMORY`.
    """
    memory = _memory(model)
    memory.update(zip(keys, ends, strict=True))
    while len(memory) > MEMORY:
        del memory[next(iter(memory))]


def forget() -> None:
    """Clear what :func:`integrate_intervals` remembers."""
    _memory.cache_clear()


def integrate_grid(
    model: CartPendulum, s0: np.ndarray, force: float, times: np.ndarray
) -> np.ndarray:
    """States (K, 4) at ``times[1:]`` [s] under a constant ``force`` [N].

    From ``s0`` (4,) at ``times[0]``: one CVODES run with the later times as its output grid.

    ``times`` (K + 1,) must increase strictly. The integrator is built for the grid (about
    half a millisecond), so this pays from a few dozen times on.
    """
    times = np.asarray(times, dtype=float)
    span = float(times[-1] - times[0])
    grid = list((times[1:] - times[0]) / span)
    dae = unit_time_ode(model)
    integrator = ca.integrator("grid", "cvodes", dae, 0.0, grid, cvodes_options())
    result = integrator(x0=np.asarray(s0, dtype=float), p=[force, span])
    return np.asarray(result["xf"]).reshape(4, -1).T


@lru_cache(maxsize=64)
def _chained(model: CartPendulum, steps: int) -> ca.Function:
    """``steps`` interval integrations chained (``x0 -> xf -> x0``), all ends as columns."""
    return interval_integrator(model).mapaccum(steps)


def cvodes_options() -> dict[str, Any]:
    """Options of every CVODES integration (here, in dense and portrait).

    Tolerances, step cap and the Adams method.

    The pendulum is not stiff, and at these tolerances the Adams method (orders up to 12)
    takes far fewer steps than CVODES' default BDF (up to 5), also with smoothed Coulomb
    friction (measured in ``benchmarks/README.md``).
    """
    return {
        "abstol": ATOL,
        "reltol": RTOL,
        "max_num_steps": 100000,
        "linear_multistep_method": "adams",
    }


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
    """Event: the state ``component`` crosses ``value``.

    ``component`` is ``"x"``, ``"theta"``, ``"dx"`` or ``"dtheta"``; ``value`` is in its SI unit.
    """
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
@dataclass(frozen=True)
class _Signal:
    """A force signal made ready for :func:`simulate`.

    Attributes
    ----------
    step : one step ``(t, s, h)`` from any state (events are located with it).
    value : the force ``(t [s], s (4,)) -> F`` [N] recorded at a node.
    jumps : times [s] where the force jumps (none for a constant or a law).
    held : the force [N] held from each of the times (K,) given, for a piecewise-constant
        signal; None for a force law, which is stepped node by node.
    """

    step: Stepper
    value: Callable[[float, np.ndarray], float]
    jumps: np.ndarray
    held: Callable[[np.ndarray], np.ndarray] | None


def _signal(model: CartPendulum, force: ForceSignal) -> _Signal:
    """The :class:`_Signal` of a constant, a trajectory's held force or a force law."""
    if isinstance(force, Trajectory):

        def value(t: float, s: np.ndarray) -> float:
            return float(force.force_at(t))

        def step(t: float, s: np.ndarray, h: float) -> np.ndarray:
            return integrate_interval(model, s, value(t, s), h)

        return _Signal(step, value, force.t, force.force_at)
    if callable(force):
        law = _callable_stepper(model, force)
        return _Signal(law, lambda t, s: float(force(t, s)), np.empty(0), None)
    constant = float(force)
    return _Signal(
        lambda t, s, h: integrate_interval(model, s, constant, h),
        lambda t, s: constant,
        np.empty(0),
        lambda times: np.full(np.shape(times), constant),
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

    def __init__(self, law: Callable[[float, np.ndarray], float]) -> None:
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
    signal = _signal(model, force)
    grid = _output_grid(t0, t_end, dt_out, signal.jumps)
    times, states, hits = [grid[0]], [np.asarray(s0, dtype=float)], []
    for run in _runs(grid, signal):
        block = _advance(model, signal, run, states[-1])
        stop = _record(signal.step, events, run[1:], block, (times, states, hits))
        if stop is not None:
            times, states = _append_node(times, states, stop.t, stop.state)
            break
    t_nodes, states_arr = np.array(times), np.array(states)
    if signal.held is not None:
        forces = signal.held(t_nodes)
    else:
        forces = np.array([signal.value(t, s) for t, s in zip(times, states_arr, strict=True)])
    trajectory = Trajectory(t=t_nodes, states=states_arr, force=forces, label=label)
    return SimulationResult(trajectory=trajectory, events=tuple(hits))


def _runs(grid: np.ndarray, signal: _Signal) -> list[np.ndarray]:
    """The output grid cut into runs of at most :data:`RUN_STEPS` steps.

    Each with its first time, within which a piecewise-constant force does not change.
    """
    cuts = {0, grid.size - 1}
    if signal.held is not None:
        held = signal.held(grid[:-1])
        cuts.update(int(k) for k in np.flatnonzero(held[1:] != held[:-1]) + 1)
    bounds = sorted(cuts)
    return [
        grid[k : min(k + RUN_STEPS, b) + 1]
        for a, b in zip(bounds[:-1], bounds[1:], strict=True)
        for k in range(a, b, RUN_STEPS)
    ]


def _advance(
    model: CartPendulum, signal: _Signal, run: np.ndarray, s: np.ndarray
) -> Iterator[np.ndarray]:
    """States (4,) at ``run[1:]`` from ``s`` at ``run[0]``.

    Each step integrated from the one before: under a held force chained in one call, else (or when
    CVODES gives up within the run) one at a time, so that a failure surfaces only after the steps
    before it.
    """
    if signal.held is not None:
        ends = _chain(model, float(signal.held(run[:1])[0]), run, s)
        if ends is not None:
            return iter(ends)
    return _stepwise(signal.step, run, s)


def _chain(model: CartPendulum, force: float, run: np.ndarray, s: np.ndarray) -> np.ndarray | None:
    """The steps of :func:`_advance` under a constant force in one CasADi call.

    Remembered for :func:`integrate_intervals`; None when CVODES gave up.
    """
    h = np.diff(run)
    forces = np.full(h.size, force)
    try:
        out = _chained(model, h.size)(x0=s, p=np.vstack([forces, h]))
    except RuntimeError:
        return None
    ends = np.asarray(out["xf"]).T
    inputs = np.column_stack([np.vstack([s, ends[:-1]]), forces, h])
    _remember(model, [row.tobytes() for row in inputs], ends)
    return ends


def _stepwise(step: Stepper, run: np.ndarray, s: np.ndarray) -> Iterator[np.ndarray]:
    for t, t_next in zip(run[:-1], run[1:], strict=True):
        s = step(t, s, t_next - t)
        yield s


def _record(
    step: Stepper,
    events: Sequence[Event],
    run_times: np.ndarray,
    block: Iterator[np.ndarray],
    into: tuple[list, list, list],
) -> EventHit | None:
    """Append the run's nodes and the events crossed on the way to ``into`` (times, states, hits).

    Up to the first terminal event, which is returned (its node is not appended).
    """
    times, states, hits = into
    for t_next, s_next in zip(run_times, block, strict=True):
        found = _events_in_step(step, events, times[-1], states[-1], t_next, s_next)
        hits.extend(found)
        stop = next((hit for hit in found if hit.terminal), None)
        if stop is not None:
            return stop
        times.append(float(t_next))
        states.append(s_next)
    return None


def _output_grid(t0: float, t_end: float, dt_out: float, jumps: np.ndarray) -> np.ndarray:
    """Uniform grid from ``t0`` to ``t_end`` plus the force's jump times inside it.

    A grid point within 1e-12 s of a jump gives way to the jump.
    """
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
    """Events crossed between ``(t, s)`` and ``(t_next, s_next)``, located and time-ordered.

    Only those up to the first terminal one.
    """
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
