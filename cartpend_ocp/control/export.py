"""The control law as C code for the rig: CasADi generates ``F = u(t, s)`` with its table.

The generated function ``tracking_law`` (CasADi's calling convention: inputs the time [s] and
the measured state (4,), output the force [N]) looks up the row ``i = floor(t / period)`` (held
within the table, so that after the last row its reference and gain hold) and returns
``clip(F_i - K_i . (s - s_i), -limit, limit)``: the law of :mod:`cartpend_ocp.control.gains`,
the table a static array in the C file. :func:`c_source` appends a plain entry point,
``double tracking_force(double t, const double s[4])``, with the work arrays it needs; the
file compiles on its own with any C99 compiler (``docs/tracking.md``).
"""

from __future__ import annotations

import ctypes
import shutil
import subprocess
from pathlib import Path

import casadi as ca
import numpy as np

from cartpend_ocp.control.gains import ROW_TOLERANCE, GainTable

LAW_NAME = "tracking_law"
"""The CasADi function's name in the C file."""
ENTRY_NAME = "tracking_force"
"""The plain C entry point's name."""
COLUMNS = 9
"""Numbers per row in the C table: reference (4), feedforward (1), gain (4)."""


def law_function(table: GainTable, name: str = LAW_NAME) -> ca.Function:
    """CasADi function ``(t, s[4]) -> F`` of the table's law, the table a constant in it."""
    t, s = ca.MX.sym("t"), ca.MX.sym("s", 4)
    rows = np.column_stack([table.reference, table.feedforward, table.gains])  # (n, 9)
    constant = ca.MX(ca.DM(rows.T))  # column i is row i: its nonzeros 9 i .. 9 i + 8
    index = ca.fmin(ca.fmax(ca.floor(t / table.period + ROW_TOLERANCE), 0), table.rows - 1)
    row = constant.get_nz(False, COLUMNS * index + ca.DM(np.arange(COLUMNS)))
    reference, feedforward, gain = row[0:4], row[4], row[5:9]
    force = feedforward - ca.dot(gain, s - reference)
    limit = table.force_limit
    return ca.Function(name, [t, s], [ca.fmin(ca.fmax(force, -limit), limit)], ["t", "s"], ["F"])


def c_source(table: GainTable, note: str = "") -> str:
    """The C file of the law: a comment naming the table, CasADi's code, the entry point.

    ``note`` is added to the leading comment (where the table comes from).
    """
    law = law_function(table)
    generator = ca.CodeGenerator("gains.c", {"with_header": False})
    generator.add(law)
    header = _comment(table, note)
    return header + generator.dump() + _entry_point(law)


def _comment(table: GainTable, note: str) -> str:
    lines = [
        "Tracking law of cartpend-ocp: F = clip(F_i - K_i . (s - s_i), -limit, limit)",
        f"with row i = floor(t / {table.period:.17g} + {ROW_TOLERANCE:g}) held within "
        f"0..{table.rows - 1};",
        f"{table.rows} rows, force limit {table.force_limit:g} N, plan final time "
        f"{table.final_time:.6g} s.",
        f"Entry point: double {ENTRY_NAME}(double t, const double s[4]), s = (x, theta, dx, "
        "dtheta) [m, rad, m/s, rad/s], t [s], F [N].",
    ]
    if note:
        lines.append(note)
    return "/*\n" + "".join(f" * {line}\n" for line in lines) + " */\n"


def _entry_point(law: ca.Function) -> str:
    counts = {"a": law.sz_arg(), "r": law.sz_res(), "i": law.sz_iw(), "w": law.sz_w()}
    sizes = {k: max(1, int(n)) for k, n in counts.items()}
    return f"""
/* The law at time t [s] for the measured state s[4]: the force [N]. Not reentrant. */
double {ENTRY_NAME}(double t, const double* s) {{
  static const casadi_real* arg[{sizes["a"]}];
  static casadi_real* res[{sizes["r"]}];
  static casadi_int iw[{sizes["i"]}];
  static casadi_real w[{sizes["w"]}];
  casadi_real time = t, state[4], force = 0;
  int k;
  for (k = 0; k < 4; ++k) state[k] = s[k];
  arg[0] = &time;
  arg[1] = state;
  res[0] = &force;
  {LAW_NAME}(arg, res, iw, w, 0);
  return force;
}}
"""


def compile_shared(c_file: str | Path, compiler: str = "cc") -> Path:
    """Compile a C file to a shared library beside it (``-O2 -shared -fPIC -std=c99``).

    Raises
    ------
    RuntimeError
        Without the C compiler, or when it fails (its message included).
    """
    c_file = Path(c_file)
    if shutil.which(compiler) is None:
        raise RuntimeError(f"export: no C compiler {compiler!r} on the PATH")
    library = c_file.with_suffix(".so")
    flags = ["-O2", "-shared", "-fPIC", "-std=c99"]
    command = [compiler, *flags, str(c_file), "-o", str(library), "-lm"]
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise RuntimeError(f"export: {' '.join(command)} failed: {done.stderr.strip()[:500]}")
    return library


def load_entry_point(library: str | Path) -> ctypes.CFUNCTYPE:
    """The compiled ``tracking_force(t, s)`` as a Python callable (for tests and checks)."""
    function = getattr(ctypes.CDLL(str(library)), ENTRY_NAME)
    function.restype = ctypes.c_double
    function.argtypes = [ctypes.c_double, ctypes.POINTER(ctypes.c_double)]
    return function


def evaluate_entry_point(
    function: ctypes.CFUNCTYPE, t: np.ndarray, states: np.ndarray
) -> np.ndarray:
    """The compiled law at times (K,) and states (K, 4): forces (K,) [N]."""
    states = np.ascontiguousarray(states, dtype=float)
    pointer = ctypes.POINTER(ctypes.c_double)
    return np.array(
        [function(float(ti), si.ctypes.data_as(pointer)) for ti, si in zip(t, states, strict=True)]
    )
