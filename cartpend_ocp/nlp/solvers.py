"""Built Ipopt solvers, cached per structure, each with a deadline that does not rebuild it.

Building is the expensive, structure-only step: the collocation NLP
(:class:`~cartpend_ocp.nlp.transcription.CollocationProblem`), its assembled derivatives
(:mod:`cartpend_ocp.nlp.derivatives`, or their compiled library: :mod:`cartpend_ocp.nlp.jit`)
and the ``nlpsol`` instance. Everything a run changes (model, obstacles, weights, limits,
start and goal) is a parameter or a bound given at solve time, so one built solver serves
every scenario of its :class:`Structure` and Ipopt options. A :class:`SolverCache` keeps the
solvers built; the caller owns it and passes it down (:func:`shared_cache` is the one a
process uses when nobody passes another).

Wall time is limited without touching the options (which key the cache): every solver has a
:class:`Deadline`, an Ipopt iteration callback that stops the solve once a time set just
before the call has passed (Ipopt then returns ``User_Requested_Stop``).

A warm start from a previous solution (primal and dual) needs Ipopt options of its own (bound
pushes, a small initial barrier parameter: :data:`WARM_START_OPTIONS`), so it has its own
solver in the cache.

The backend ``fatrop`` (``solver.backend``) solves the same NLP laid out as stages
(:mod:`cartpend_ocp.nlp.stagewise`); its solver takes and returns the same arguments, but has
no iteration callback: its solves are not stopped at the deadline (only ``max_iter`` ends them).
"""

from __future__ import annotations

import atexit
import contextlib
import ctypes
import functools
import json
import os
import tempfile
import time
from collections import Counter, OrderedDict
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import casadi as ca

from cartpend_ocp.nlp.derivatives import derivative_functions
from cartpend_ocp.nlp.interrupts import Interrupt
from cartpend_ocp.nlp.jit import compiled_functions, compiler
from cartpend_ocp.nlp.phases import build_problem
from cartpend_ocp.nlp.stagewise import StagewiseSolver, build_fatrop
from cartpend_ocp.nlp.transcription import CollocationProblem, Structure

WARM_START_OPTIONS = {
    "warm_start_init_point": "yes",
    "warm_start_bound_push": 1e-9,
    "warm_start_bound_frac": 1e-9,
    "warm_start_slack_bound_push": 1e-9,
    "warm_start_slack_bound_frac": 1e-9,
    "warm_start_mult_bound_push": 1e-9,
    "mu_init": 1e-6,
}
"""Ipopt options for a primal-dual warm start: keep the given point and multipliers (tiny
pushes off the bounds) and start the barrier parameter near where the previous solve ended."""
LINEAR_SOLVER_OPTIONS = {"mumps_pivot_order": 0, "mumps_mem_percent": 100}
"""Ipopt options under every solver's own (which override them): MUMPS with the approximate
minimum degree ordering, and a workspace of its estimate plus 100 % rather than Ipopt's default
1000 % (Ipopt doubles it and refactorises if a factorisation ever needs more). Why: see
``benchmarks/README.md``."""
UNSCALED_MUMPS = {"mumps_permuting_scaling": 0, "mumps_scaling": 0}
"""Ipopt options that turn off MUMPS' own scaling of the KKT matrices (no column permutation,
no row and column scaling; Ipopt has scaled the NLP already): an iteration of the obstacle
course up to 1.9x faster at N = 200-400, the same at N = 100. Not for plans with Coulomb
friction, whose smoothed sign functions leave rows that MUMPS' scaling does help (measured
in ``benchmarks/README.md``); :func:`cartpend_ocp.solve.single.ipopt_options` decides."""
BLAS_LIBRARIES = (
    "libcasadi-tp-openblas.so.0",
    "libcasadi-tp-openblas.0.dylib",
    "libcasadi-tp-openblas.dll",
)
"""The OpenBLAS shipped with CasADi (MUMPS' dense kernels), by the name MUMPS links it under."""
BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")
BACKENDS = ("ipopt", "fatrop")
"""The NLP solvers (``solver.backend``)."""
"""Environment variables that set OpenBLAS' thread count: when one is set it is obeyed."""


@dataclass(frozen=True)
class BuiltSolver:
    """An Ipopt solver for one structure and option set.

    Attributes
    ----------
    problem : the NLP it solves.
    solver : the ``nlpsol`` Function (Ipopt), or the stage-wise fatrop solver that takes and
        returns the same arguments.
    log_path : Ipopt's output file (appended to by every solve).
    build_seconds : time spent building it [s].
    deadline : the iteration callback that stops a solve at a set time.
    compiled : path of the JIT library, or ``""`` when the NLP is not compiled.
    """

    problem: CollocationProblem
    solver: ca.Function | StagewiseSolver
    log_path: str
    build_seconds: float
    deadline: Deadline
    compiled: str = ""

    def __call__(
        self,
        until: float | None = None,
        interrupt: Interrupt | None = None,
        stop: Callable[[], bool] | None = None,
        **arguments: Any,
    ) -> dict[str, Any]:
        """Solve with ``nlpsol`` arguments, stopping at ``time.perf_counter()`` ``until``.

        Ipopt is also stopped at an iteration where ``stop()`` is true, and once
        ``interrupt`` is requested, and then ``KeyboardInterrupt`` raised: CasADi catches the
        one a Ctrl-C raises inside Ipopt (:mod:`.interrupts`).
        """
        self.deadline.until = float("inf") if until is None else until
        self.deadline.interrupt = interrupt or Interrupt()
        self.deadline.stop = stop
        try:
            return self.solver(**arguments)
        finally:
            self.deadline.interrupt.check()


class Deadline(ca.Callback):
    """An Ipopt iteration callback that stops Ipopt: past :attr:`until`, or on :attr:`interrupt`.

    Parameters
    ----------
    nx, ng, np_ : sizes of the NLP's variables, constraints and parameters.
    """

    def __init__(self, nx: int, ng: int, np_: int) -> None:
        ca.Callback.__init__(self)
        self._sizes = {"x": nx, "lam_x": nx, "g": ng, "lam_g": ng, "lam_p": np_, "f": 1}
        self.until = float("inf")
        """``time.perf_counter()`` value [s] after which the solve stops."""
        self.interrupt = Interrupt()
        """Stops the solve once requested."""
        self.stop: Callable[[], bool] | None = None
        """Asked at every iteration, when set: true stops the solve."""
        self.construct("deadline", {})

    def get_n_in(self) -> int:  # noqa: D102 - CasADi's callback protocol
        return ca.nlpsol_n_out()

    def get_n_out(self) -> int:  # noqa: D102
        return 1

    def get_name_in(self, i: int) -> str:  # noqa: D102
        return ca.nlpsol_out(i)

    def get_name_out(self, i: int) -> str:  # noqa: D102
        return "stop"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:  # noqa: D102
        return ca.Sparsity.dense(self._sizes.get(ca.nlpsol_out(i), 0), 1)

    def eval(self, arg: list) -> list:  # noqa: D102
        stopped = self.interrupt.requested or (self.stop is not None and self.stop())
        return [1 if stopped or time.perf_counter() > self.until else 0]


class SolverCache:
    """The solvers built, by structure, options, warm start and JIT.

    Parameters
    ----------
    size : most solvers kept; the least recently used goes first.

    Attributes
    ----------
    builds : how many times each ``(structure, options, warm, jit)`` was built, with the
        backend after them when it is not Ipopt (a solver dropped from the cache and built
        again counts twice).
    """

    def __init__(self, size: int = 16) -> None:
        self.size = size
        self.builds: Counter[tuple] = Counter()
        self._problems: OrderedDict[Structure, CollocationProblem] = OrderedDict()
        self._solvers: OrderedDict[tuple, BuiltSolver] = OrderedDict()

    def problem(self, structure: Structure) -> CollocationProblem:
        """The NLP of ``structure``, built on first use (with phases: a ``PhaseProblem``)."""
        if structure not in self._problems:
            self._problems[structure] = build_problem(structure)
        self._problems.move_to_end(structure)
        _trim(self._problems, self.size)
        return self._problems[structure]

    def solver(
        self,
        problem: CollocationProblem,
        ipopt: dict[str, Any],
        *,
        warm: bool = False,
        jit: bool = False,
        backend: str = "ipopt",
    ) -> tuple[BuiltSolver, bool]:
        """The solver of ``problem`` with Ipopt options ``ipopt``; True if it was cached."""
        options = _options_key(ipopt)
        compiled = jit and compiler() is not None
        flavour = () if backend == "ipopt" else (backend,)
        key = (id(problem), options, warm, compiled, *flavour)
        cached = key in self._solvers and self._solvers[key].problem is problem
        if not cached:
            built = build_solver(problem, ipopt, warm=warm, jit=compiled, backend=backend)
            self._solvers[key] = built
            self.builds[(problem.structure, options, warm, compiled, *flavour)] += 1
        self._solvers.move_to_end(key)
        for dropped in _trim(self._solvers, self.size):
            _remove(dropped.log_path)
        return self._solvers[key], cached

    def clear(self) -> None:
        """Forget every built solver and problem."""
        self._problems.clear()
        for entry in self._solvers.values():
            _remove(entry.log_path)
        self._solvers.clear()


@functools.cache
def shared_cache() -> SolverCache:
    """The solver cache of this process, for callers that pass none.

    Cleared at exit (which removes its solvers' Ipopt log files).
    """
    cache = SolverCache()
    atexit.register(cache.clear)
    return cache


def build_solver(
    problem: CollocationProblem,
    ipopt: dict[str, Any],
    *,
    warm: bool = False,
    jit: bool = False,
    backend: str = "ipopt",
) -> BuiltSolver:
    """Build an Ipopt (or fatrop) solver for ``problem`` (see the module docstring)."""
    start = time.perf_counter()
    single_threaded_blas()
    log_path = _log_path()
    warm_options = WARM_START_OPTIONS if warm else {}
    nlp = problem.nlp
    deadline = Deadline(nlp["x"].numel(), nlp["g"].numel(), nlp["p"].numel())
    if backend == "fatrop":
        solver, library = build_fatrop(problem, {**ipopt, **warm_options}, jit=jit)
        seconds = time.perf_counter() - start
        return BuiltSolver(problem, solver, log_path, seconds, deadline, library)
    options = {**LINEAR_SOLVER_OPTIONS, **ipopt, **warm_options, **own_files(log_path)}
    library = ""
    if jit and compiler() is not None:
        functions, library = compiled_functions(problem)
    else:
        functions = derivative_functions(problem)
    settings = {
        "ipopt": options,
        "print_time": False,
        "error_on_fail": False,
        "iteration_callback": deadline,
        **functions,
    }
    solver = ca.nlpsol("ocp", "ipopt", nlp, settings)
    seconds = time.perf_counter() - start
    return BuiltSolver(problem, solver, log_path, seconds, deadline, library)


def own_files(log_path: str) -> dict[str, str]:
    """The Ipopt options that name files: its output file ``log_path``, and no options file.

    Without ``option_file_name: ""`` Ipopt reads ``./ipopt.opt`` from the working folder.
    """
    return {"output_file": log_path, "option_file_name": ""}


@functools.cache
def single_threaded_blas() -> bool:
    """Run CasADi's OpenBLAS on one thread (once per process); True when it was set here.

    The dense fronts MUMPS factorises in these banded KKT systems are small, and OpenBLAS'
    further threads mostly wait for work, spinning in the kernel (``benchmarks/README.md``);
    with one thread a second solve on the other core (a batch, a Dask worker) does not compete
    with them. A count set in the environment (:data:`BLAS_THREAD_VARIABLES`) is left as is.
    """
    if any(os.environ.get(name) for name in BLAS_THREAD_VARIABLES):
        return False
    folder = Path(ca.__file__).parent
    for name in BLAS_LIBRARIES:
        if (folder / name).exists():
            try:
                ctypes.CDLL(str(folder / name)).openblas_set_num_threads(1)
            except (OSError, AttributeError):  # not loadable, or not an OpenBLAS after all
                return False
            return True
    return False


# --- helpers -----------------------------------------------------------------------------------
def _options_key(options: dict[str, Any]) -> str:
    return json.dumps(options, sort_keys=True, default=str)


def _trim(table: OrderedDict, size: int) -> list[Any]:
    """Drop the least recently used entries beyond ``size``; the dropped values."""
    dropped = []
    while len(table) > size:
        dropped.append(table.popitem(last=False)[1])
    return dropped


def _remove(path: str) -> None:
    with contextlib.suppress(OSError):
        os.unlink(path)


def _log_path() -> str:
    handle, path = tempfile.mkstemp(prefix="ipopt-", suffix=".txt")
    os.close(handle)
    return path


def read_log(path: str, offset: int) -> str:
    """Ipopt's output written to ``path`` since byte ``offset`` (all of it if rewritten)."""
    try:
        with open(path, "rb") as f:
            size = f.seek(0, os.SEEK_END)
            f.seek(offset if size >= offset else 0)
            return f.read().decode(errors="replace")
    except OSError:
        return ""


def log_size(path: str) -> int:
    """Bytes in Ipopt's output file now."""
    try:
        return os.path.getsize(path)
    except OSError:
        return 0
