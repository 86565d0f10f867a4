"""The solve room: from a scenario to a verified optimal trajectory.

- :mod:`~cartpend_ocp.solve.api`: :func:`solve_scenario`, :func:`check_feasibility`;
- :mod:`~cartpend_ocp.solve.result`: :class:`Solution`, :class:`Attempt`, :class:`Iterate`;
- :mod:`~cartpend_ocp.solve.context`: :class:`SolveContext` (cache, budget, tolerances);
- :mod:`~cartpend_ocp.solve.single`: one Ipopt run of a built problem, verified;
- :mod:`~cartpend_ocp.solve.guess`: warm starts as trajectories;
- :mod:`~cartpend_ocp.solve.ladder`: coarse meshes first;
- :mod:`~cartpend_ocp.solve.refine`: intervals that fail the dense check split;
- :mod:`~cartpend_ocp.solve.friction`: plans with Coulomb friction (eased solves, then
  :mod:`~cartpend_ocp.solve.phase_mesh` and :mod:`~cartpend_ocp.solve.grading`: a mesh cut at
  the reversals, solved by :mod:`~cartpend_ocp.solve.phases`);
- :mod:`~cartpend_ocp.solve.continuation`: the attempts until one is verified;
- :mod:`~cartpend_ocp.solve.chains`: neighbour chains of a sweep;
- :mod:`~cartpend_ocp.solve.summary`: the body of ``summary.json``.
"""

from cartpend_ocp.solve.api import check_feasibility, solve_scenario
from cartpend_ocp.solve.context import SolveContext
from cartpend_ocp.solve.result import Attempt, Iterate, Solution

__all__ = ["Attempt", "Iterate", "Solution", "SolveContext", "check_feasibility", "solve_scenario"]
