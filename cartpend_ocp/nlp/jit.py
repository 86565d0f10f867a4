"""Compiled NLP functions: C code generated once per structure, loaded from a library after.

With ``ocp.jit`` the derivative functions (gradient, Jacobian, Hessian of the Lagrangian,
where the evaluation time goes) are generated as C, compiled by the system's C compiler into
a shared library under :func:`cache_dir` named by the hash of the code, and loaded from there
by every later build, also in other processes. An index keyed by the structure, CasADi's
version, the compiler flags and the package's sources names each structure's library, so a
later build neither derives nor generates anything. Without a compiler the NLP is evaluated
by CasADi's virtual machine as usual.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import shutil
import subprocess
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import casadi as ca

from cartpend_ocp.nlp.derivatives import derivative_functions
from cartpend_ocp.nlp.transcription import CollocationProblem, Structure

COMPILE_FLAGS = ("-O2", "-shared", "-fPIC")
"""C compiler flags of the JIT libraries."""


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


def compiled_functions(
    problem: CollocationProblem,
    derive: Callable[[Any], dict[str, ca.Function]] = derivative_functions,
    flavour: str = "",
) -> tuple[dict[str, ca.Function], str]:
    """The problem's derivative functions loaded from their compiled library, and its path.

    The library is the one the index names for the problem's structure (nothing derived or
    generated), else built by :func:`compile_functions` and entered in the index. ``derive``
    makes the functions of ``problem`` (by default Ipopt's, :func:`derivative_functions`); a
    ``flavour`` names another set of them for the same structure (``"fatrop"``: the stage-wise
    layout's, :mod:`cartpend_ocp.nlp.stagewise`).
    """
    index = cache_dir() / "index" / f"{_index_key(problem.structure, flavour)}.json"
    entry = _read_index(index)
    if entry is None:
        functions = derive(problem)
        library = compile_functions(list(functions.values()))
        names = {key: function.name() for key, function in functions.items()}
        entry = {"library": Path(library).name, "functions": names}
        _write_atomically(index, json.dumps(entry))
    library = str(cache_dir() / entry["library"])
    loaded = {key: ca.external(name, library) for key, name in entry["functions"].items()}
    return loaded, library


def _index_key(structure: Structure, flavour: str = "") -> str:
    """What a structure's compiled code depends on, hashed.

    The structure, CasADi's version, the compiler flags and the package's own sources (and the
    ``flavour`` of the functions, when there is one).
    """
    parts = [repr(structure), ca.__version__, COMPILE_FLAGS, _sources_digest()]
    text = json.dumps(parts + [flavour] if flavour else parts)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def saved_solver_path(structure: Structure, options: dict[str, Any]) -> Path:
    """Where a built solver of ``structure`` with ``options`` is kept (:func:`save_function`)."""
    text = json.dumps([_index_key(structure, "solver"), options], sort_keys=True, default=str)
    return cache_dir() / "solvers" / f"{hashlib.sha256(text.encode()).hexdigest()[:20]}.casadi"


def save_function(function: ca.Function, path: Path) -> None:
    """Serialise ``function`` to ``path`` atomically (a partial file is never visible)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, partial = tempfile.mkstemp(dir=path.parent, suffix=".partial")
    os.close(handle)
    try:
        function.save(partial)
        os.replace(partial, path)
    finally:
        Path(partial).unlink(missing_ok=True)


def load_function(path: Path) -> ca.Function | None:
    """The function serialised at ``path``, or None when there is none or it does not load."""
    if not path.is_file():
        return None
    try:
        return ca.Function.load(str(path))
    except RuntimeError:  # unreadable, or a library it calls is gone: built again
        return None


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


def index_key(structure: object) -> str:
    """The hash naming an index entry for ``structure`` of any room (its ``repr`` hashed).

    With CasADi's version, the compiler flags and the package's sources, as the planner's
    own entries (other rooms keep their compiled functions in the same cache).
    """
    return _index_key(structure)
