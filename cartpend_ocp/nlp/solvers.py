"""Built Ipopt solvers, cached per structure in each process, optionally compiled to C.

Building is the expensive, structure-only step: the collocation NLP
(:class:`~cartpend_ocp.nlp.transcription.CollocationProblem`), its assembled derivatives
(:mod:`cartpend_ocp.nlp.derivatives`) and the ``nlpsol`` instance. Everything a run changes
(model, obstacles, weights, limits, start and goal) is a parameter or a bound given at solve
time, so one built solver serves every scenario of its :class:`Structure` and Ipopt options.
:class:`SolverCache` keeps the solvers this process has built (:data:`DEFAULT_CACHE` for
:func:`cartpend_ocp.solve.single.solve_problem`).

With ``jit`` the derivative functions (gradient, Jacobian, Hessian of the Lagrangian, where
the evaluation time goes) are generated as C, compiled once by the system's C compiler
into a shared library under :func:`cache_dir` named by the hash of the code, and loaded from
there by every later build (also in other processes). An index by structure, CasADi version
and the package's sources names each structure's library, so a later build neither derives
nor generates anything: it loads the library. Without a compiler the NLP is evaluated by
CasADi's virtual machine as usual.

A warm start from a previous solution (primal and dual) needs Ipopt options of its own (bound
pushes, a small initial barrier parameter: :data:`WARM_START_OPTIONS`), so it has its own
solver in the cache.
"""

from __future__ import annotations

import atexit
import contextlib
import ctypes
import functools
import hashlib
import json
import os
import shutil
import subprocess
import tempfile
import time
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import casadi as ca

from cartpend_ocp.nlp.derivatives import derivative_functions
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
minimum degree ordering. On this banded KKT system an iteration costs 1.6-2.5x less than with
MUMPS' automatic choice (METIS) on the obstacle course (N = 100-400) and about 15 % less on
Kelly's swing-up. The factors differ by rounding only, but on the nonconvex course that can
change Ipopt's path and its iteration count either way. MUMPS' workspace is its estimate plus
100 % rather than Ipopt's default 1000 %: the same factors, but the course's solve at N = 100
fell from about 1.5 to 1.3 s, nearly all of it system time spent mapping the larger workspace
at every factorisation. Ipopt doubles the figure and refactorises if a factorisation ever
needs more."""
BLAS_LIBRARIES = (
    "libcasadi-tp-openblas.so.0",
    "libcasadi-tp-openblas.0.dylib",
    "libcasadi-tp-openblas.dll",
)
"""The OpenBLAS shipped with CasADi (MUMPS' dense kernels), by the name MUMPS links it under."""
BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")
"""Environment variables that set OpenBLAS' thread count: when one is set it is obeyed."""
COMPILE_FLAGS = ("-O2", "-shared", "-fPIC")
"""C compiler flags of the JIT libraries."""


@dataclass(frozen=True)
class BuiltSolver:
    """An Ipopt solver for one structure and option set.

    Attributes
    ----------
    problem : the NLP it solves.
    solver : the ``nlpsol`` Function.
    log_path : Ipopt's output file (appended to by every solve).
    build_seconds : time spent building it [s].
    compiled : path of the JIT library, or ``""`` when the NLP is not compiled.
    """

    problem: CollocationProblem
    solver: ca.Function
    log_path: str
    build_seconds: float
    compiled: str = ""


class SolverCache:
    """The solvers built in this process, by structure, options, warm start and JIT.

    Parameters
    ----------
    size : most solvers kept; the least recently used goes first.
    """

    def __init__(self, size: int = 16):
        self.size = size
        self._problems: OrderedDict[Structure, CollocationProblem] = OrderedDict()
        self._solvers: OrderedDict[tuple, BuiltSolver] = OrderedDict()

    def problem(self, structure: Structure) -> CollocationProblem:
        """The NLP of ``structure``, built on first use."""
        if structure not in self._problems:
            self._problems[structure] = CollocationProblem(structure)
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
    ) -> tuple[BuiltSolver, bool]:
        """The solver of ``problem`` with Ipopt options ``ipopt``; True if it was cached."""
        key = (id(problem), _options_key(ipopt), warm, jit and compiler() is not None)
        cached = key in self._solvers and self._solvers[key].problem is problem
        if not cached:
            self._solvers[key] = build_solver(problem, ipopt, warm=warm, jit=key[-1])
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


DEFAULT_CACHE = SolverCache()
"""The cache of this process (each batch worker has its own); cleared at exit, which removes
its solvers' Ipopt log files."""
atexit.register(DEFAULT_CACHE.clear)


def build_solver(
    problem: CollocationProblem, ipopt: dict[str, Any], *, warm: bool = False, jit: bool = False
) -> BuiltSolver:
    """Build an Ipopt solver for ``problem`` (see the module docstring)."""
    start = time.perf_counter()
    single_threaded_blas()
    log_path = _log_path()
    warm_options = WARM_START_OPTIONS if warm else {}
    options = {**LINEAR_SOLVER_OPTIONS, **ipopt, **warm_options, "output_file": log_path}
    library = ""
    if jit and compiler() is not None:
        functions, library = compiled_functions(problem)
    else:
        functions = derivative_functions(problem)
    settings = {"ipopt": options, "print_time": False, "error_on_fail": False, **functions}
    solver = ca.nlpsol("ocp", "ipopt", problem.nlp, settings)
    return BuiltSolver(problem, solver, log_path, time.perf_counter() - start, library)


@functools.cache
def single_threaded_blas() -> bool:
    """Run CasADi's OpenBLAS on one thread (once per process); True when it was set here.

    The dense fronts MUMPS factorises in these banded KKT systems are small, and OpenBLAS'
    further threads mostly wait for work, spinning in the kernel: the obstacle course at
    N = 200 took 8.5 CPU seconds, 5.8 of them system time, with OpenBLAS' default of a thread
    per core, and 6.5 CPU seconds (0.03 system) with one, in the same wall time or less; a
    second solve on the other core (a batch, a Dask worker) no longer competes with them. A
    count set in the environment (:data:`BLAS_THREAD_VARIABLES`) is left as it is.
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


# --- JIT ---------------------------------------------------------------------------------------
def compiler() -> str | None:
    """The C compiler (``$CC``, ``gcc``, ``cc``, ``clang``), or None when there is none."""
    for name in (os.environ.get("CC"), "gcc", "cc", "clang"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


def cache_dir() -> Path:
    """Where compiled NLP libraries are kept: ``$CARTPEND_OCP_CACHE`` or ``~/.cache/...``."""
    root = os.environ.get("CARTPEND_OCP_CACHE") or Path.home() / ".cache" / "cartpend_ocp"
    return Path(root) / "jit"


def compiled_functions(problem: CollocationProblem) -> tuple[dict[str, ca.Function], str]:
    """The problem's derivative functions loaded from their compiled library, and its path.

    The library is the one the index names for the problem's structure (nothing derived or
    generated), else built by :func:`compile_functions` and entered in the index.
    """
    index = cache_dir() / "index" / f"{_index_key(problem.structure)}.json"
    entry = _read_index(index)
    if entry is None:
        functions = derivative_functions(problem)
        library = compile_functions(list(functions.values()))
        names = {key: function.name() for key, function in functions.items()}
        entry = {"library": Path(library).name, "functions": names}
        _write_atomically(index, json.dumps(entry))
    library = str(cache_dir() / entry["library"])
    loaded = {key: ca.external(name, library) for key, name in entry["functions"].items()}
    return loaded, library


def _index_key(structure: Structure) -> str:
    """What a structure's compiled code depends on, hashed: the structure, CasADi's version,
    the compiler flags and the package's own sources."""
    text = json.dumps([repr(structure), ca.__version__, COMPILE_FLAGS, _sources_digest()])
    return hashlib.sha256(text.encode()).hexdigest()[:20]


@functools.cache
def _sources_digest() -> str:
    """Hash of the package's Python sources (any change to them is a new index entry)."""
    digest = hashlib.sha256()
    package = Path(__file__).parents[1]
    for path in sorted(package.rglob("*.py")):
        digest.update(str(path.relative_to(package)).encode() + path.read_bytes())
    return digest.hexdigest()


def _read_index(index: Path) -> dict[str, Any] | None:
    """The index entry, or None when there is none, it is unreadable or its library is gone."""
    try:
        entry = json.loads(index.read_text())
        present = (cache_dir() / entry["library"]).is_file()
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return entry if present and isinstance(entry.get("functions"), dict) else None


def _write_atomically(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, partial = tempfile.mkstemp(dir=path.parent, suffix=".partial")
    with os.fdopen(handle, "w") as f:
        f.write(text)
    os.replace(partial, path)


def compile_functions(functions: list[ca.Function]) -> str:
    """Generate C for ``functions``, compile it (once per distinct code) and return the library."""
    generator = ca.CodeGenerator("nlp.c", {"with_header": False})
    for function in functions:
        generator.add(function)
    code = generator.dump()
    digest = hashlib.sha256(code.encode()).hexdigest()[:20]
    folder = cache_dir()
    library = folder / f"nlp_{digest}.so"
    if not library.is_file():
        folder.mkdir(parents=True, exist_ok=True)
        _compile(code, library)
    return str(library)


def _compile(code: str, library: Path) -> None:
    """Compile ``code`` into ``library`` atomically (a partial file is never visible)."""
    with tempfile.TemporaryDirectory(dir=library.parent) as work:
        source, partial = Path(work) / "nlp.c", Path(work) / library.name
        source.write_text(code)
        command = [compiler(), *COMPILE_FLAGS, str(source), "-o", str(partial), "-lm"]
        subprocess.run(command, check=True, capture_output=True)
        partial.replace(library)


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
