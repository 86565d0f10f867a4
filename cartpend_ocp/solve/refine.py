"""Local mesh refinement until the trajectory is verified between the nodes too.

Ipopt enforces the dynamics, the rail and the clearance at the collocation and hull points;
the verification (:mod:`~cartpend_ocp.check.verification`) re-integrates every interval and
samples the collocation polynomial densely. When that dense check fails, :func:`refine` splits each
offending interval (a defect above tolerance, a rail excursion or a clearance shortfall on
its dense samples) in two halves, the others untouched. The finer, non-uniform mesh is a new
:class:`~cartpend_ocp.nlp.transcription.Structure` (``fractions``); the problem is solved warm
from the previous solution's collocation polynomial, and the loop repeats until the check
passes, nothing is left to split, or ``MAX_ROUNDS`` or the deadline is reached.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from cartpend_ocp.check.verification import DEFAULT_TOLERANCES, Tolerances, interval_defects
from cartpend_ocp.nlp.transcription import Structure
from cartpend_ocp.physics.obstacles import rod_distance
from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.scenario.schema import Scenario
from cartpend_ocp.solve.context import SolveContext
from cartpend_ocp.solve.result import Solution
from cartpend_ocp.solve.single import mesh_structure, solve_problem

MAX_ROUNDS = 4
"""Most refinement rounds."""
MAX_INTERVALS = 2000
"""The refined mesh never grows beyond this many intervals."""


def refine(scenario: Scenario, solution: Solution, context: SolveContext) -> Solution:
    """Split the intervals that fail the dense check and re-solve, until verified.

    Parameters
    ----------
    scenario : the scenario ``solution`` solves.
    solution : a converged solution (its trajectory and ``fractions``).
    context : the solver cache, the time budget (no round starts once it is used up) and
        the tolerances.

    Returns
    -------
    Solution
        The last solution (``solved`` when the dense check passed), iterations summed over
        the rounds; its ``fractions`` are the mesh it ended with.
    """
    current, iterations = solution, 0
    for _ in range(MAX_ROUNDS):
        if current.solved or context.budget.exhausted:
            break
        marked = offending_intervals(scenario, current.trajectory, context.tolerances)
        fractions = _fractions(current)
        if not marked.any() or fractions.size + marked.sum() > MAX_INTERVALS:
            break
        structure = refined_structure(scenario, split(fractions, marked))
        problem = context.cache.problem(structure)
        current = solve_problem(problem, scenario, current.trajectory, "refined", context)
        iterations += current.iterations
    return replace(current, iterations=iterations, warm_start=solution.warm_start)


def offending_intervals(
    scenario: Scenario, trajectory: Trajectory, tolerances: Tolerances = DEFAULT_TOLERANCES
) -> np.ndarray:
    """(N,) bool: intervals with a defect, rail excursion or clearance shortfall."""
    model = scenario.model.to_model()
    bad = interval_defects(model, trajectory) > tolerances.defect
    samples = tolerances.samples
    t = trajectory.t
    u = np.arange(samples + 1) / samples
    times = t[:-1, None] + np.diff(t)[:, None] * u[None, :]
    dense = trajectory.state_at(times.ravel()).reshape(*times.shape, 4)
    low, high = scenario.limits.rail
    x = dense[..., 0]
    bad |= np.any((x < low - tolerances.rail) | (x > high + tolerances.rail), axis=1)
    least = scenario.obstacles.clearance - tolerances.clearance
    length = scenario.model.rod_length
    for obstacle in scenario.obstacles.shapes():
        distance = rod_distance(obstacle, length, dense.reshape(-1, 4)).reshape(times.shape)
        bad |= np.any(distance < least, axis=1)
    return bad


def split(fractions: np.ndarray, marked: np.ndarray) -> np.ndarray:
    """The mesh ``fractions`` with every ``marked`` interval halved (sums to 1)."""
    parts = [
        np.full(2, f / 2) if m else np.array([f]) for f, m in zip(fractions, marked, strict=True)
    ]
    out = np.concatenate(parts)
    return out / out.sum()


def refined_structure(scenario: Scenario, fractions: np.ndarray) -> Structure:
    """The scenario's structure on the mesh ``fractions``."""
    return mesh_structure(scenario, fractions)


def _fractions(solution: Solution) -> np.ndarray:
    if solution.fractions:
        return np.asarray(solution.fractions, dtype=float)
    return np.diff(solution.trajectory.t) / solution.trajectory.duration
