"""Warm starts: guesses as trajectories, and their transfer onto a collocation mesh.

A guess is a :class:`~cartpend_ocp.trajectory.Trajectory`, independent of the mesh. Three
sources:

* ``"analytic"`` - the seed's three-phase trajectory, mapped onto the rail (its cart path
  rescaled affinely to run from the start to the goal position, its angle profile kept, see
  :func:`onto_rail`) and time-scaled into the duration bounds;
* ``"linear"`` - a straight line from the start to the goal state;
* a path to a previous run's ``trajectory.csv``.

:func:`initial_variables` samples a guess at the mesh's nodes and collocation points and
initialises the separating lines from the exact geometry of the sampled rod.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from cartpend_ocp.config import Scenario
from cartpend_ocp.trajectory import Trajectory
from cartpend_ocp.transcription import CollocationProblem, Variables, separating_lines

GUESS_NAMES = ("analytic", "linear")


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
    from cartpend_ocp.analytic import analytic_trajectory

    raw = analytic_trajectory(scenario).trajectory
    return onto_rail(scenario, raw)


def onto_rail(scenario: Scenario, trajectory: Trajectory) -> Trajectory:
    """Rescale the cart path to run from the start to the goal ``x``, inside the rail.

    The angle profile is kept; the cart position is mapped affinely so that its first and
    last values become the start and goal positions, then clipped to the rail; rates follow
    by the same factor. The result is time-scaled into the duration bounds when it lies
    outside them.
    """
    x = trajectory.states[:, 0]
    x_start = scenario.task.start.x
    x_goal = scenario.task.goal.x if scenario.task.goal.x is not None else x[-1]
    span = x[-1] - x[0]
    scale = (x_goal - x_start) / span if abs(span) > 1e-9 else 0.0
    states = trajectory.states.copy()
    states[:, 0] = np.clip(x_start + scale * (x - x[0]), *scenario.limits.rail)
    states[:, 2] *= scale
    mapped = replace(trajectory, states=states, sampler=None, label="analytic on rail")
    duration = scenario.task.duration
    target = float(np.clip(mapped.duration, duration.min, duration.max))
    return mapped.time_scaled(target) if target != mapped.duration else mapped


def initial_variables(
    problem: CollocationProblem, scenario: Scenario, guess: Trajectory
) -> Variables:
    """The guess sampled on the mesh of ``problem`` (nodes, collocation points, lines)."""
    duration = scenario.task.duration
    T = float(np.clip(guess.duration, duration.min, duration.max))
    if guess.duration != T:
        guess = guess.time_scaled(T)
    t0, N = guess.t[0], problem.structure.intervals
    nodes = np.linspace(0.0, T, N + 1)
    X = guess.state_at(t0 + nodes).T
    Xc = guess.state_at(t0 + problem.collocation_times(T)).T
    force = scenario.limits.force
    U = np.clip(guess.force_at(t0 + nodes[:-1] + 0.5 * T / N), -force, force)
    hull = problem.hull_times(T)
    points = guess.state_at(t0 + hull.ravel()).reshape(*hull.shape, 4)
    shapes = scenario.obstacles.shapes()
    L = separating_lines(shapes, scenario.model.rod_length, points)
    return Variables(T, X, Xc, U, L)
