"""Compiled identification functions: C generated once per structure, found by an index after.

With ``jit`` the functions an identification or a design spends its time in (one sample
interval's Jacobian and Lagrangian Hessian; the design's information and its gradient) are
generated as C and compiled by the planner's machinery (:func:`cartpend_ocp.nlp.jit.
compile_functions`: one shared library per distinct code under
:func:`~cartpend_ocp.nlp.jit.cache_dir`, ``$CARTPEND_OCP_CACHE`` or ``~/.cache/cartpend_ocp``).
An index entry, keyed by what the code depends on (the structure, CasADi's version, the
compiler flags and the package's sources: :func:`~cartpend_ocp.nlp.jit.index_key`), names the
library, so a later process loads it without deriving or generating anything. Without a C
compiler, or when compiling fails, :func:`compiled` returns None and the caller keeps
CasADi's virtual machine.
"""

from __future__ import annotations

import json
import os
import subprocess
import tempfile
from collections.abc import Callable
from pathlib import Path

import casadi as ca

from cartpend_ocp.nlp.jit import cache_dir, compile_functions, compiler, index_key


def compiled(
    kind: str, structure: object, derive: Callable[[], list[ca.Function]]
) -> list[ca.Function] | None:
    """The functions ``derive()`` makes, loaded from their compiled library.

    Parameters
    ----------
    kind : what they are (``interval``, ``design``), part of the index entry's name.
    structure : everything the code depends on besides the sources (its ``repr`` is hashed).
    derive : makes the functions (called only when the index has no entry).

    Returns
    -------
    The loaded functions, in ``derive``'s order; None without a C compiler or when the
    compiler fails (the caller evaluates the uncompiled functions instead).
    """
    if compiler() is None:
        return None
    key = index_key(("identify", kind, structure))
    index = cache_dir() / "index" / f"identify-{kind}-{key}.json"
    entry = _read(index)
    if entry is None:
        functions = derive()
        try:
            library = compile_functions(functions)
        except (OSError, subprocess.CalledProcessError):
            return None
        entry = {"library": Path(library).name, "functions": [f.name() for f in functions]}
        _write(index, entry)
    library = str(cache_dir() / entry["library"])
    return [ca.external(name, library) for name in entry["functions"]]


def _read(index: Path) -> dict | None:
    """The index entry, or None when absent, unreadable, or its library is gone."""
    try:
        entry = json.loads(index.read_text())
        if (cache_dir() / entry["library"]).is_file() and isinstance(entry["functions"], list):
            return entry
    except (OSError, ValueError, KeyError, TypeError):
        pass
    return None


def _write(index: Path, entry: dict) -> None:
    """Write an index entry atomically (another process reads it whole or not at all)."""
    index.parent.mkdir(parents=True, exist_ok=True)
    handle, partial = tempfile.mkstemp(dir=index.parent, suffix=".partial")
    with os.fdopen(handle, "w") as file:
        json.dump(entry, file)
    os.replace(partial, index)
