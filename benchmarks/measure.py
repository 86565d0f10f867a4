"""Measuring: timed repeats, Ipopt's own timing table, peak memory in a fresh process.

Each measurement that reports memory runs in its own ``spawn``-ed process: after a tiny solve
has loaded Ipopt, MUMPS and CVODES, the peak resident set is reset (Linux ``clear_refs``), and
the peak during the measurement (``VmHWM``) is reported with its increase over the resident
set before it.
"""

from __future__ import annotations

import multiprocessing
import re
import resource
import statistics
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

from cartpend_ocp.nlp.solvers import SolverCache
from cartpend_ocp.scenario.schema import Scenario
from cartpend_ocp.solve.context import SolveContext
from cartpend_ocp.solve.guess import make_guess
from cartpend_ocp.solve.ladder import coarse_meshes, solve_on_ladder
from cartpend_ocp.solve.result import Solution

_TIMING_LINE = re.compile(r"^\s*([A-Za-z0-9 ]+?)\.{2,}:\s+\S+ \(sys:\s+\S+ wall:\s+(\S+)\)")


@dataclass(frozen=True)
class Spread:
    """Median and range of repeated timings [s]."""

    median: float
    low: float
    high: float
    repeats: int

    @classmethod
    def of(cls, values: list[float]) -> Spread:
        """From the repeats' values."""
        return cls(statistics.median(values), min(values), max(values), len(values))

    def text(self, scale: float = 1.0, digits: int = 3) -> str:
        """``median (min-max)`` in units of ``1/scale``."""
        m, lo, hi = (scale * v for v in (self.median, self.low, self.high))
        return f"{m:.{digits}g} ({lo:.{digits}g}-{hi:.{digits}g})"


def ipopt_timing(log: str) -> dict[str, float]:
    """Wall seconds per entry of Ipopt's ``print_timing_statistics`` table (last solve)."""
    table = log[log.rfind("Timing Statistics") :]
    out: dict[str, float] = {}
    for line in table.splitlines():
        match = _TIMING_LINE.match(line)
        if match:
            out.setdefault(match.group(1).strip(), float(match.group(2)))
    return out


def time_shares(log: str) -> dict[str, float]:
    """Shares of Ipopt's wall time in function evaluations and in the linear solver."""
    table = ipopt_timing(log)
    total = table.get("OverallAlgorithm", float("nan"))
    return {
        "ipopt_seconds": total,
        "function_share": table.get("Function Evaluations", float("nan")) / total,
        "linear_solver_share": table.get("PDSystemSolverTotal", float("nan")) / total,
    }


def build_and_solve(scenario: Scenario, guess: str = "linear") -> dict[str, Any]:
    """Build fresh problems and solvers for ``scenario`` and solve it from ``guess``, by way of
    its coarse meshes if it has any (``ocp.coarse_meshes``, :mod:`cartpend_ocp.solve.ladder`); the
    figures, ``build_seconds`` and ``solve_seconds`` summed over the meshes, ``wall_seconds``
    everything from the guess on (with the bounds, the starts and the verification)."""
    cache = SolverCache()
    begin = time.perf_counter()
    start = make_guess(scenario, guess)
    meshes = coarse_meshes(scenario, guess)
    context = SolveContext.start(scenario, cache=cache)
    solution = solve_on_ladder(scenario, start, guess, context, meshes=meshes).solution
    wall = time.perf_counter() - begin
    return {
        **figures(solution),
        "build_seconds": solution.build_seconds,
        "wall_seconds": wall,
        "coarse_meshes": list(meshes),
    }


def figures(solution: Solution) -> dict[str, Any]:
    """What a benchmark records of one solve."""
    check = solution.verification
    return {
        "status": solution.status,
        "iterations": solution.iterations,
        "solve_seconds": solution.solve_seconds,
        "solution_build_seconds": solution.build_seconds,
        "objective": solution.objective,
        "max_defect": check.max_defect if check else float("nan"),
        **time_shares(solution.log),
    }


def repeat(work: Callable[[], dict[str, Any]], repeats: int) -> dict[str, Any]:
    """Run ``work`` ``repeats`` times: the last run's figures, timings as :class:`Spread`."""
    runs = [work() for _ in range(repeats)]
    out = dict(runs[-1])
    for key in ("build_seconds", "solve_seconds"):
        if key in out:
            out[key] = asdict(Spread.of([r[key] for r in runs]))
    both = [r.get("build_seconds", 0.0) + r["solve_seconds"] for r in runs]
    out["total_seconds"] = asdict(Spread.of(both))
    return out


def in_fresh_process(function: Callable[..., dict[str, Any]], *args: Any) -> dict[str, Any]:
    """``function(*args)`` in a new process, with its peak memory [MiB] added."""
    context = multiprocessing.get_context("spawn")
    with context.Pool(1) as pool:
        return pool.apply(_with_memory, (function, *args))


def _with_memory(function: Callable[..., dict[str, Any]], *args: Any) -> dict[str, Any]:
    _load_libraries()
    before = _reset_peak()
    out = function(*args)
    peak = _status_mib("VmHWM")
    return {**out, "peak_rss_mib": peak, "peak_increase_mib": peak - before}


def _load_libraries() -> None:
    """One tiny solve, so that Ipopt, MUMPS and CVODES are loaded before memory is counted."""
    from cases import scenario

    build_and_solve(scenario("kelly", intervals=5))


def _reset_peak() -> float:
    """Reset the peak resident set to the current one (Linux ``clear_refs``); that [MiB]."""
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
    except OSError:  # not Linux, or not permitted: the peak stays the lifetime's
        pass
    return _status_mib("VmRSS")


def _status_mib(field: str) -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(field + ":"):
                return int(line.split()[1]) / 1024.0
    return float(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss) / 1024.0
