"""``analytic.method: seed | complete``: which analytic trajectory a scenario gets, and its facts.

- ``seed``: the seed report's three phases as they are
  (:func:`~cartpend_ocp.seed.analytic.analytic_trajectory`); they end wherever they land;
- ``complete`` (default): the five phases of :mod:`~cartpend_ocp.seed.complete`, at rest at
  the goal, or a status saying why there are none.

:func:`describe` is the method's part of the ``analytic`` block of ``summary.json``; the
figures of the trajectory (rail, clearance, objective, feasibility, by the check room's
verification) go beside it (:mod:`cartpend_ocp.solve.summary`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.scenario.schema import Scenario
from cartpend_ocp.seed.analytic import AnalyticSolution, analytic_trajectory
from cartpend_ocp.seed.angles import blocked_by
from cartpend_ocp.seed.complete import CompleteSolution, complete_trajectory, problems_of
from cartpend_ocp.seed.transfer import FORMULA

METHODS = ("seed", "complete")
"""The values of ``analytic.method``."""


@dataclass(frozen=True)
class NoSeedTrajectory:
    """The seed's method where its raise has no constant force: the reason, no trajectory.

    Attributes
    ----------
    reason : why (the seed's ``ValueError``).
    scenario : the scenario it was asked for.
    method, status, trajectory : ``"seed"``, ``"not_applicable"``, None.
    """

    reason: str
    scenario: Scenario = field(repr=False, compare=False)
    method: str = "seed"
    status: str = "not_applicable"
    trajectory: None = None


Analytic = AnalyticSolution | CompleteSolution | NoSeedTrajectory
"""What :func:`analytic_solution` returns."""


def analytic_solution(scenario: Scenario, method: str | None = None) -> Analytic:
    """The analytic trajectory of ``scenario`` by ``method`` (default ``analytic.method``).

    It never raises for the task: where the seed's raise has no constant force the result is
    a :class:`NoSeedTrajectory`, and a :class:`CompleteSolution` says itself when it has no
    trajectory (``status``, ``reason``).

    Raises
    ------
    ValueError
        For a method that is not one of :data:`METHODS`.
    """
    method = scenario.analytic.method if method is None else method
    if method == "complete":
        return complete_trajectory(scenario)
    if method != "seed":
        raise ValueError(f"analytic.method: {method!r} is not one of {', '.join(METHODS)}")
    try:
        return analytic_trajectory(scenario)
    except ValueError as err:
        return NoSeedTrajectory(str(err), scenario)


def describe(solution: Analytic) -> dict[str, Any]:
    """The method's part of the ``analytic`` block of ``summary.json`` (``docs/run-directory.md``).

    Keys: ``method``; ``status`` (``feasible``, ``infeasible``, ``no_angle``,
    ``not_applicable``; for a trajectory the method's own judgement by the seed's figures,
    which the summary replaces by the verification's); ``reason`` (one line, empty when
    feasible); ``forces_from`` (``frictionless formula`` or ``friction root find``; the seed's
    method always uses the frictionless ``F1``); ``target_angle``, ``mirror_angle`` [rad];
    ``phase_forces`` (each phase's constant force [N] by name; a carry's is ``(M+m) g
    tan(theta)``, to which the trajectory adds ``B_c(dx)`` with cart friction);
    ``carry_durations`` [s]; ``blocked_by`` (for ``no_angle``: how many raise angles each
    check stopped). Without a trajectory the numbers are None.
    """
    if isinstance(solution, CompleteSolution):
        return _complete(solution)
    if isinstance(solution, NoSeedTrajectory):
        return _body("seed", solution.status, solution.reason)
    problems = problems_of(solution.scenario, solution.figures)
    carry = solution.phase("carry")
    return _body(
        "seed",
        "infeasible" if problems else "feasible",
        "; ".join(problems),
        forces_from=FORMULA,
        target_angle=solution.target_angle,
        phase_forces={
            "raise": solution.raise_force,
            "carry": solution.carry_force,
            "lower": solution.raise_force,
        },
        carry_durations=[carry.end - carry.start],
    )


def _body(method: str, status: str, reason: str, **facts: Any) -> dict[str, Any]:
    """The block with every key, those not in ``facts`` None (``blocked_by`` empty)."""
    body: dict[str, Any] = {"method": method, "status": status, "reason": reason}
    for key in ("forces_from", "target_angle", "mirror_angle", "phase_forces", "carry_durations"):
        body[key] = facts.get(key)
    body["blocked_by"] = facts.get("blocked_by", {})
    return body


def _complete(solution: CompleteSolution) -> dict[str, Any]:
    """:func:`describe` of the completed method."""
    if not solution.transfers:
        blocked = blocked_by(solution.angles) if solution.status == "no_angle" else {}
        return _body("complete", solution.status, solution.reason, blocked_by=blocked)
    raised, swing, lower = solution.transfers
    model = solution.scenario.model
    weight = (model.cart_mass + model.pendulum_mass) * model.gravity
    forces = {
        "raise": raised.force,
        "carry": weight * math.tan(solution.target_angle),
        "swing": swing.force,
        "brake": weight * math.tan(solution.mirror_angle),
        "lower": lower.force,
    }
    return _body(
        "complete",
        solution.status,
        solution.reason,
        forces_from=solution.forces_from,
        target_angle=solution.target_angle,
        mirror_angle=solution.mirror_angle,
        phase_forces=forces,
        carry_durations=list(solution.carry_durations),
    )


def phases_of(trajectory: Trajectory | None) -> list[dict[str, Any]]:
    """The trajectory's phases as ``{"name", "start", "end"}`` [s]; empty without one."""
    if trajectory is None:
        return []
    return [{"name": p.name, "start": p.start, "end": p.end} for p in trajectory.phases]
