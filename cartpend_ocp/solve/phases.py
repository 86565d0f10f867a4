"""One Ipopt run on a mesh of phases, verified: :func:`solve_on_phases`.

The phase NLP (:class:`~cartpend_ocp.nlp.phases.PhaseProblem`) comes from the context's cache
like any other, keyed by its structure (which holds the phase counts); the mesh itself (the
shares, the fractions within each phase and the pinned velocities: a
:class:`~cartpend_ocp.nlp.phases.PhaseDesign`) is given at solve time, so every mesh of one
layout is served by one built solver. The result is a :class:`Solution` as
:func:`~cartpend_ocp.solve.single.solve_problem` makes it, on the mesh the solve ended with
(the shares move).
"""

from __future__ import annotations

import time

import numpy as np

from cartpend_ocp.check.verification import verify
from cartpend_ocp.nlp.phases import PhaseDesign, PhaseProblem
from cartpend_ocp.nlp.solvers import log_size, read_log
from cartpend_ocp.nlp.transcription import scenario_parameters
from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.scenario.schema import Scenario
from cartpend_ocp.solve.context import SolveContext
from cartpend_ocp.solve.guess import initial_variables
from cartpend_ocp.solve.result import Solution
from cartpend_ocp.solve.single import _plain, _status, ipopt_options, optimal_trajectory, unpacked


def solve_on_phases(
    problem: PhaseProblem,
    design: PhaseDesign,
    scenario: Scenario,
    guess: Trajectory,
    name: str,
    context: SolveContext,
) -> Solution:
    """Solve ``scenario`` on the phases of ``design`` from ``guess``.

    Parameters
    ----------
    problem : the phase NLP, of ``scenario``'s structure with the layout's phase counts.
    design : the shares, the fractions within the phases and the pins.
    scenario : the numbers to solve it for (its Ipopt options, ``solver``).
    guess : the warm start, sampled on the designed mesh.
    name : the warm start's name, for the result.
    context : the solver cache, the deadline and the tolerances.

    Returns
    -------
    Solution
        Its trajectory the collocation polynomial on the mesh the solve ended with, verified
        at the scenario's own smoothing; ``fractions`` that mesh.
    """
    built = time.perf_counter()
    entry, cached = context.cache.solver(problem, ipopt_options(scenario), jit=scenario.ocp.jit)
    build_seconds = 0.0 if cached else problem.build_seconds + time.perf_counter() - built
    designed = problem.on_phases(design.shares, design.local)
    x0 = np.concatenate([initial_variables(designed, scenario, guess).vector(), design.shares])
    parameters = problem.parameters(scenario_parameters(scenario), design.local)
    offset = log_size(entry.log_path)
    until = context.budget.deadline()
    begin = time.perf_counter()
    bounds = problem.bounds(scenario, design)
    result = entry(until, context.interrupt, context.budget.stop, p=parameters, x0=x0, **bounds)
    solve_seconds = time.perf_counter() - begin
    stats = _plain(entry.solver.stats())
    variables, shares = problem.split_all(np.asarray(result["x"]).ravel())
    mesh = problem.on_phases(shares, design.local)
    trajectory = optimal_trajectory(mesh, variables)
    check = verify(scenario, trajectory, context.tolerances)
    context.interrupt.check()  # CVODES turns one into an unverifiable trajectory
    return unpacked(
        _status(stats, check, stopped=context.budget.stopped),
        result,
        stats,
        trajectory,
        check,
        objective=float(problem.objective(result["x"], parameters)),
        final_time=variables.T,
        solve_seconds=solve_seconds,
        build_seconds=build_seconds,
        warm_start=name,
        log=read_log(entry.log_path, offset),
        fractions=tuple(float(f) for f in mesh.fractions),
    )
