"""Warm starts: guesses as trajectories, and their transfer onto a collocation mesh.

A guess is a :class:`~cartpend_ocp.physics.trajectory.Trajectory`, independent of the mesh. Four
sources:

* ``"analytic"`` - the seed's three-phase trajectory, mapped onto the rail (its angle profile
  kept and stretched over the nominal duration, the cart moved along the rail mostly while the
  pendulum is raised, see :func:`onto_rail`), whatever ``analytic.method`` says: the completed
  five-phase trajectory leads to worse optima where there are obstacles (``docs/method.md``);
* ``"pumping"`` - the pendulum swung at its natural frequency with a growing then decaying
  amplitude, the cart crossing the obstacles at the peak of the largest swing
  (:func:`pumping_guess`);
* ``"linear"`` - a straight line from the start to the goal state;
* a path to a previous run's ``trajectory.csv``.

:func:`initial_variables` samples a guess at the mesh's nodes and collocation points and
initialises the separating lines from the exact geometry of the sampled rod.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cartpend_ocp.nlp.transcription import (
    CollocationProblem,
    Variables,
    line_variables,
    separating_lines,
)
from cartpend_ocp.physics.model import CartPendulum
from cartpend_ocp.physics.obstacles import Obstacle
from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.scenario.schema import GUESS_NAMES, Scenario

RAISED_WEIGHT = 20.0
"""How strongly :func:`onto_rail` concentrates the cart's travel where the pendulum is raised."""
PASS_MARGIN = 0.3
"""Extra swing amplitude [rad] of :func:`pumping_guess` beyond what clears the obstacles."""
GUESS_STEP = 0.002
"""Node spacing [s] of the analytic trajectory as the guess sees it (sampled exactly between
its own nodes): the mapping onto the rail differentiates and integrates on these nodes."""


def make_guess(scenario: Scenario, guess: Trajectory | str | None = None) -> Trajectory:
    """The guess ``guess`` names (default: the scenario's ``ocp.warm_start``).

    Raises
    ------
    ValueError
        For an unknown name or an unreadable CSV, with the reason.
    """
    guess = scenario.ocp.warm_start if guess is None else guess
    if isinstance(guess, Trajectory):
        return guess
    if guess == "linear":
        return linear_guess(scenario)
    if guess == "analytic":
        return analytic_guess(scenario)
    if guess == "pumping":
        return pumping_guess(scenario)
    path = Path(guess)
    if path.suffix != ".csv":
        raise ValueError(f"warm start {guess!r}: not one of {GUESS_NAMES} nor a .csv path")
    if not path.is_file():
        raise ValueError(f"warm start {guess}: no such file")
    return Trajectory.read_csv(path, label=path.name)


def nominal_duration(scenario: Scenario) -> float:
    """Duration [s] for guesses without their own: the middle of the duration bounds."""
    duration = scenario.task.duration
    return 0.5 * (duration.min + duration.max)


def linear_guess(scenario: Scenario, samples: int = 101) -> Trajectory:
    """Straight line from the start to the goal in :func:`nominal_duration`, zero force.

    A free goal component takes the start's value.
    """
    start = np.array(scenario.task.start.values(), dtype=float)
    goal = np.array(
        [s if g is None else g for s, g in zip(start, scenario.task.goal.values(), strict=True)]
    )
    T = nominal_duration(scenario)
    u = np.linspace(0.0, 1.0, samples)[:, None]
    states = start + u * (goal - start)
    states[:, 2:] = (goal[:2] - start[:2]) / T
    return Trajectory(u.ravel() * T, states, np.zeros(samples), label="linear")


def analytic_guess(scenario: Scenario) -> Trajectory:
    """The three-phase analytic trajectory mapped onto the rail and into the duration bounds."""
    from cartpend_ocp.seed.analytic import analytic_trajectory

    raw = analytic_trajectory(scenario).trajectory
    return onto_rail(scenario, raw.resample(_guess_grid(raw)))


def _guess_grid(trajectory: Trajectory) -> np.ndarray:
    """Every :data:`GUESS_STEP` from the trajectory's start, its phase boundaries and end."""
    t0, t1 = trajectory.t[0], trajectory.t[-1]
    edges = [p.start for p in trajectory.phases] + [p.end for p in trajectory.phases]
    return np.union1d(np.arange(t0, t1, GUESS_STEP), [*edges, t1])


def onto_rail(scenario: Scenario, trajectory: Trajectory) -> Trajectory:
    """Map a raise-and-lower trajectory onto the rail, its angle profile kept.

    The raw analytic cart path runs far off the rail. Here the angle profile
    ``theta(u)`` (``u`` the fraction of the trajectory's time) is kept and stretched over
    :func:`nominal_duration` (or the trajectory's own duration if that is longer, within
    the duration bounds); the cart moves monotonically from the start to the goal position
    along ``x(u) = x_start + (x_goal - x_start) w(u)``, where ``w`` is the normalised integral
    of ``sin^2(pi u) (1 + RAISED_WEIGHT r(u)^4)``, ``r`` the raise relative to its largest.
    So the cart starts and ends at rest and covers most of its way while the rod is raised:
    the obstacles are crossed near the top of the swing, not through the hanging rod.
    """
    duration = scenario.task.duration
    longest = max(trajectory.duration, nominal_duration(scenario))
    target = float(np.clip(longest, duration.min, duration.max))
    u = (trajectory.t - trajectory.t[0]) / trajectory.duration
    theta = trajectory.states[:, 1]
    raised = np.abs(theta - theta[0])
    r = raised / raised.max() if raised.max() > 0 else raised
    weight = np.sin(np.pi * u) ** 2 * (1.0 + RAISED_WEIGHT * r**4)
    w = np.concatenate([[0.0], np.cumsum(0.5 * (weight[1:] + weight[:-1]) * np.diff(u))])
    x_start = scenario.task.start.x
    x_goal = scenario.task.goal.x if scenario.task.goal.x is not None else x_start
    t = u * target
    x = x_start + (x_goal - x_start) * w / w[-1]
    states = np.column_stack([x, theta, np.gradient(x, t), np.gradient(theta, t)])
    return Trajectory(t, states, np.zeros_like(t), label="analytic on rail")


def pumping_guess(scenario: Scenario, samples: int = 401) -> Trajectory:
    """The pendulum pumped at its natural frequency, crossing the obstacles at a swing's peak.

    Over ``T`` = :func:`nominal_duration` the angle is
    ``theta = theta0 - s A sin(pi t / T) cos(omega (t - T / 2))``, ``omega = sqrt(g / l)``:
    small swings growing to the amplitude ``A`` at ``T / 2`` and dying away again, the peak
    at ``T / 2`` with the bob ahead of the cart (``s`` the direction of travel). ``A`` is what
    lifts the bob ``clearance`` above the highest obstacle top below the rail, plus
    ``PASS_MARGIN``. The cart follows a smoothstep from the start to the goal, so it is
    halfway, over the obstacles, at that peak. The force is what the cart's equation of
    motion needs along this path (frictionless).
    """
    model = scenario.model.to_model()
    start = np.array(scenario.task.start.values(), dtype=float)
    x_goal = scenario.task.goal.x if scenario.task.goal.x is not None else start[0]
    T = nominal_duration(scenario)
    t = np.linspace(0.0, T, samples)
    u = t / T
    direction = 1.0 if x_goal >= start[0] else -1.0
    omega = np.sqrt(model.gravity / model.rod_length)
    amplitude = _pass_amplitude(scenario)
    theta = start[1] - direction * amplitude * np.sin(np.pi * u) * np.cos(omega * (t - T / 2))
    x = start[0] + (x_goal - start[0]) * u**2 * (3.0 - 2.0 * u)
    states = np.column_stack([x, theta, np.gradient(x, t), np.gradient(theta, t)])
    return Trajectory(t, states, _cart_force(model, t, states), label="pumping")


def mirrored_guess(scenario: Scenario, guess: Trajectory) -> Trajectory:
    """``guess`` with the pendulum swung the other way about the start angle.

    ``theta -> 2 theta_start - theta``, the cart's path kept; the force is what the cart's
    equation of motion needs along the new path (frictionless).
    """
    theta0 = scenario.task.start.theta
    states = guess.states * np.array([1.0, -1.0, 1.0, -1.0]) + np.array([0, 2 * theta0, 0, 0])
    force = _cart_force(scenario.model.to_model(), guess.t, states)
    return Trajectory(guess.t, states, force, label=f"{guess.label} mirrored")


def _pass_amplitude(scenario: Scenario) -> float:
    """Swing amplitude [rad] that lifts the bob over every obstacle top below the rail."""
    length = scenario.model.rod_length
    gap = scenario.obstacles.clearance
    tops = [_top(o) for o in scenario.obstacles.shapes()]
    heights = [top + gap for top in tops if top < 0.0]
    needed = [np.arccos(np.clip(-h / length, -1.0, 1.0)) for h in heights]
    return float(min(max(needed, default=np.pi / 4) + PASS_MARGIN, 0.95 * np.pi))


def _top(obstacle: Obstacle) -> float:
    """Highest point [m] of an obstacle."""
    if hasattr(obstacle, "radius"):
        return obstacle.center[1] + obstacle.radius
    return obstacle.y[1]


def _cart_force(model: CartPendulum, t: np.ndarray, states: np.ndarray) -> np.ndarray:
    """``(M+m) xdd + m l (cos th thdd - sin th thd^2)`` [N] along a path (no friction)."""
    M, m, l = model.cart_mass, model.pendulum_mass, model.rod_length
    theta, dtheta = states[:, 1], states[:, 3]
    xdd, thdd = np.gradient(states[:, 2], t), np.gradient(dtheta, t)
    return (M + m) * xdd + m * l * (np.cos(theta) * thdd - np.sin(theta) * dtheta**2)


def initial_variables(
    problem: CollocationProblem, scenario: Scenario, guess: Trajectory
) -> Variables:
    """The guess sampled on the mesh of ``problem`` (nodes, collocation points, lines)."""
    duration = scenario.task.duration
    T = float(np.clip(guess.duration, duration.min, duration.max))
    if guess.duration != T:
        guess = guess.time_scaled(T)
    t0 = guess.t[0]
    nodes = problem.node_times(T)
    X = guess.state_at(t0 + nodes).T
    Xc = guess.state_at(t0 + problem.collocation_times(T)).T
    force = scenario.limits.force
    middles = 0.5 * (nodes[:-1] + nodes[1:])
    U = np.clip(guess.force_at(t0 + middles), -force, force)
    hull = problem.hull_times(T)
    points = guess.state_at(t0 + hull.ravel()).reshape(*hull.shape, 4)
    shapes = scenario.obstacles.shapes()
    L = separating_lines(shapes, scenario.model.rod_length, points)
    L = line_variables(problem.structure, L)
    return Variables(T, X, Xc, U, L)
