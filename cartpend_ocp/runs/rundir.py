"""Run directories (``docs/run-directory.md``): what one run writes, and writing it atomically.

A run is produced in a hidden staging directory beside its final place
(``OUT/.<name>.tmp-<pid>-<token>``) and renamed to ``OUT/<name>`` only when complete, so a run
directory either holds a complete run or does not exist. :func:`produce_run` fills a staging
directory; it never raises for a failing solve, but records the failure in the run.

Layout of ``OUT/<name>/``:

- ``config.yaml``: the scenario resolved, every default filled in;
- ``trajectory.csv``: the optimal trajectory (absent when no solve result exists);
- ``analytic.csv``: the analytic trajectory of ``analytic.method`` (absent when the method made
  none: ``summary.json``'s ``analytic`` block says why);
- ``summary.json``: the figures of :func:`cartpend_ocp.check.figures.summarise`, plus ``run``;
- ``solve.log``: Ipopt's output, and any error's traceback;
- ``plots/``: the pictures of :func:`cartpend_ocp.runs.record.plot_run`.

Only a run directory (:func:`is_run_dir`) is ever replaced: anything else at ``OUT/<name>``
raises :class:`NotARunError` and is left as it is.
"""

from __future__ import annotations

import ctypes
import errno
import json
import os
import re
import secrets
import shutil
import socket
import time
import traceback
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from cartpend_ocp.nlp.interrupts import watch_interrupts
from cartpend_ocp.physics.files import read_limited
from cartpend_ocp.runs.layout import (
    CONFIG,
    DONE_MARK,
    LOG,
    MAX_SUMMARY_BYTES,
    PLOTS,
    RUN_FIELDS,
    SUMMARY,
)
from cartpend_ocp.scenario.errors import ScenarioError, read_yaml_mapping
from cartpend_ocp.scenario.schema import Scenario
from cartpend_ocp.solve.summary import json_ready

SolveFn = Callable[[Scenario], Any]
"""A scenario solver returning an :class:`cartpend_ocp.solve.single.Solution`."""

_TEMP = re.compile(r"^\.(?P<name>.+)\.tmp-(?P<pid>\d+)-[0-9a-f]+$")


class NotARunError(FileExistsError):
    """Something other than a run directory sits where a run is to go: it is never replaced.

    ``problems`` says what, one line each, naming the path.
    """

    def __init__(self, problems: list[str]) -> None:
        self.problems = list(problems)
        super().__init__(errno.EEXIST, "; ".join(self.problems))


def is_run_dir(path: Path) -> bool:
    """True when ``path`` is a run directory of this tool.

    A folder (not a symbolic link) holding ``config.yaml`` and a ``summary.json`` with every
    field of :data:`RUN_FIELDS`.
    """
    if path.is_symlink() or not path.is_dir() or not (path / CONFIG).is_file():
        return False
    summary = read_summary(path)
    return summary is not None and all(key in summary for key in RUN_FIELDS)


def not_a_run(path: Path) -> str | None:
    """Why ``path`` may not be replaced by a run; None when it is free or a run directory."""
    if not (path.exists() or path.is_symlink()) or is_run_dir(path):
        return None
    if path.is_symlink():
        what = "a symbolic link"
    elif not path.is_dir():
        what = "a file"
    elif not (path / CONFIG).is_file():
        what = f"a folder without {CONFIG}"
    else:
        what = f"a folder whose {SUMMARY} is missing or not a run's"
    return (
        f"{path}: exists and is not a run directory of cartpend-ocp ({what}); it is never "
        "replaced: move it away or write the runs elsewhere (--out)"
    )


def stage_dir(out: Path, name: str) -> Path:
    """Create and return a fresh staging directory for run ``name`` under ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    stage = out / f".{name}.tmp-{os.getpid()}-{secrets.token_hex(4)}"
    stage.mkdir()
    return stage


def commit(
    stage: Path,
    final: Path,
    *,
    replace: bool = True,
    ours: Callable[[Path], bool] = is_run_dir,
) -> Path:
    """Move a finished staging directory to ``final``.

    With ``replace`` an older one at ``final`` is swapped out in one atomic exchange (Linux
    ``renameat2``; elsewhere renamed aside first), so ``final`` never holds a mixture of two.
    Without it an existing ``final`` raises :class:`FileExistsError` and nothing moves;
    anything at ``final`` that ``ours`` does not recognise (by default: not a run directory,
    :func:`is_run_dir`) raises :class:`NotARunError` and is left alone.
    """
    (stage / DONE_MARK).unlink(missing_ok=True)
    if not (final.exists() or final.is_symlink()):
        stage.rename(final)  # refuses a non-empty directory created meanwhile
        return final
    if (problem := _not_ours(final, ours)) is not None:
        raise NotARunError([problem])
    if not replace:
        raise FileExistsError(errno.EEXIST, "a run directory already exists", str(final))
    if _exchange(stage, final):
        shutil.rmtree(stage, ignore_errors=True)  # now holds the old run
        return final
    aside = final.with_name(f".{final.name}.tmp-{os.getpid()}-{secrets.token_hex(4)}")
    final.rename(aside)
    stage.rename(final)
    shutil.rmtree(aside, ignore_errors=True)
    return final


def _not_ours(final: Path, ours: Callable[[Path], bool]) -> str | None:
    """Why ``final`` may not be replaced, or None when ``ours`` recognises it."""
    if ours is is_run_dir:
        return not_a_run(final)
    if not final.is_symlink() and ours(final):
        return None
    return (
        f"{final}: exists and is not what cartpend-ocp writes there; it is never replaced: "
        "move it away"
    )


def _exchange(a: Path, b: Path) -> bool:
    """Swap two directories atomically (``renameat2(RENAME_EXCHANGE)``); False if unsupported."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    at_fdcwd, rename_exchange = -100, 2
    done = renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange)
    return done == 0


def discard(stage: Path) -> None:
    """Remove a staging directory (an interrupted or abandoned run)."""
    shutil.rmtree(stage, ignore_errors=True)


def clean_stale(out: Path) -> list[Path]:
    """Remove staging directories under ``out`` whose creating process is gone."""
    removed = []
    for path in _staging_dirs(out):
        pid = int(_TEMP.match(path.name)["pid"])
        if not _alive(pid):
            discard(path)
            removed.append(path)
    return removed


def _staging_dirs(out: Path) -> Iterator[Path]:
    if out.is_dir():
        yield from (p for p in out.iterdir() if p.is_dir() and _TEMP.match(p.name))


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


# --- reading runs --------------------------------------------------------------------------------
def read_summary(run_dir: Path) -> dict[str, Any] | None:
    """The run's ``summary.json`` (a JSON object), or None when absent or unreadable."""
    try:
        data = json.loads(read_limited(run_dir / SUMMARY, MAX_SUMMARY_BYTES, "summary.json"))
    except (OSError, ValueError, RecursionError):  # UnicodeDecodeError is a ValueError
        return None
    return data if isinstance(data, dict) else None


def read_config(run_dir: Path) -> dict[str, Any] | None:
    """The run's ``config.yaml`` as a mapping, or None (size and depth capped as a scenario)."""
    try:
        return read_yaml_mapping(run_dir / CONFIG)
    except ScenarioError:
        return None


# --- producing a run -----------------------------------------------------------------------------
def produce_run(
    scenario: Scenario,
    stage: Path,
    *,
    solve_fn: SolveFn | None = None,
    plots: bool = True,
    extra: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Solve ``scenario`` and write its complete run into ``stage``; returns the summary.

    Parameters
    ----------
    scenario : the resolved scenario.
    stage : an empty staging directory.
    solve_fn : the solver (default :func:`cartpend_ocp.solve.single.solve_scenario`).
    plots : draw ``plots/`` after the files are written.
    extra : more entries for the summary's ``run`` block (swept values...).
    """
    began = time.perf_counter()
    (stage / CONFIG).write_text(scenario.to_yaml())
    log: list[str] = []
    with watch_interrupts() as interrupt:  # one that CasADi turned into an error stops here
        analytic = _attempt(log, "analytic trajectory", _analytic, scenario)
        interrupt.check()
        solution = _attempt(log, "solve", solve_fn or _default_solver(), scenario)
        interrupt.check()
    _write_trajectories(stage, solution, analytic)
    summary = _summarise(log, scenario, solution, analytic)
    summary["run"] = run_block(time.perf_counter() - began, _error_of(solution, log), extra)
    summary["plots"] = None
    _write_log(stage, solution, log)
    write_json(stage / SUMMARY, summary)
    if plots:
        summary["plots"] = _plot(stage, log)
        write_json(stage / SUMMARY, summary)
    (stage / DONE_MARK).write_text("")
    return summary


def run_block(
    seconds: float, error: dict[str, str] | None, extra: dict[str, Any] | None = None
) -> dict[str, Any]:
    """The ``run`` entry of ``summary.json``: wall time, error, host, process id, any extras."""
    block = {"seconds": seconds, "error": error, "host": socket.gethostname(), "pid": os.getpid()}
    block.update(extra or {})
    return block


def write_failure(
    stage: Path, scenario: Scenario, kind: str, message: str, seconds: float
) -> dict[str, Any]:
    """Record in ``stage`` a run that produced no result (crash, timeout, lost worker)."""
    (stage / CONFIG).write_text(scenario.to_yaml())
    summary = failure_summary(scenario, scenario.name, message)
    summary["run"] = run_block(seconds, {"kind": kind, "message": message})
    summary["plots"] = None
    write_json(stage / SUMMARY, summary)
    with (stage / LOG).open("a") as log:
        log.write(f"--- run failed ({kind}): {message}\n")
    (stage / DONE_MARK).write_text("")
    return summary


def pack(stage: Path) -> dict[str, bytes]:
    """Every file under ``stage`` by relative path (to ship a run between machines)."""
    return {
        str(p.relative_to(stage)): p.read_bytes() for p in sorted(stage.rglob("*")) if p.is_file()
    }


def unpack(files: dict[str, bytes], stage: Path) -> None:
    """Write the files of :func:`pack` under ``stage``."""
    for relative, data in files.items():
        target = (stage / relative).resolve()
        if stage.resolve() not in target.parents:
            raise ValueError(f"refusing to write {relative!r} outside the run directory")
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(data)


def failure_summary(scenario: Scenario | None, name: str, message: str) -> dict[str, Any]:
    """A ``summary.json`` body for a run that produced no solution."""
    figures = ("objective", "final_time", "iterations", "solve_seconds", "max_abs_force")
    summary: dict[str, Any] = {"name": scenario.name if scenario else name, "status": "failed"}
    summary["message"] = message
    summary.update(dict.fromkeys((*figures, "min_clearance", "rail_margin", "verification")))
    summary["analytic"] = None
    return summary


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` by way of a hidden file beside it: all of it or nothing."""
    partial = path.with_name(f".{path.name}.tmp-{os.getpid()}-{secrets.token_hex(4)}")
    try:
        partial.write_text(text)
        partial.replace(path)
    except BaseException:
        partial.unlink(missing_ok=True)
        raise


def write_json(path: Path, data: dict[str, Any]) -> None:
    """Write ``data`` as JSON; non-finite numbers become ``null`` (strict JSON)."""
    path.write_text(json.dumps(json_ready(data), indent=2, allow_nan=False) + "\n")


def _attempt(log: list[str], what: str, fn: Callable[[Scenario], Any], scenario: Scenario) -> Any:
    """``fn(scenario)``, or None with the traceback appended to ``log``."""
    try:
        return fn(scenario)
    except Exception as err:  # a run's failure is recorded, never propagated
        log.append(f"--- {what} raised {type(err).__name__}: {err}\n{traceback.format_exc()}")
        return None


def _analytic(scenario: Scenario) -> Any:
    from cartpend_ocp.seed.method import analytic_solution

    return analytic_solution(scenario)


def _default_solver() -> SolveFn:
    from cartpend_ocp.solve.api import solve_scenario

    return solve_scenario


def _write_trajectories(stage: Path, solution: Any, analytic: Any) -> None:
    if solution is not None and getattr(solution, "trajectory", None) is not None:
        solution.trajectory.write_csv(stage / "trajectory.csv")
    if analytic is not None and analytic.trajectory is not None:
        analytic.trajectory.write_csv(stage / "analytic.csv")


def _summarise(log: list[str], scenario: Scenario, solution: Any, analytic: Any) -> dict:
    if solution is None:
        return failure_summary(scenario, scenario.name, _last_error(log) or "the solve raised")
    try:
        from cartpend_ocp.solve.summary import summarise

        return dict(summarise(scenario, solution, analytic))
    except Exception as err:  # keep the solve's result even if the comparison breaks
        log.append(f"--- summary raised {type(err).__name__}: {err}\n{traceback.format_exc()}")
        return _solution_summary(scenario, solution)


def _solution_summary(scenario: Scenario, solution: Any) -> dict[str, Any]:
    summary = failure_summary(scenario, scenario.name, solution.message)
    summary["status"] = solution.status
    for key in ("objective", "final_time", "iterations", "solve_seconds"):
        summary[key] = getattr(solution, key)
    check = solution.verification
    if check is not None:
        summary["verification"] = check.figures()
        for key in ("max_abs_force", "min_clearance", "rail_margin"):
            summary[key] = float(getattr(check, key))
    return summary


def _error_of(solution: Any, log: list[str]) -> dict[str, str] | None:
    if solution is None:
        return {"kind": "exception", "message": _last_error(log) or "the solve raised"}
    return None


def _last_error(log: list[str]) -> str:
    for entry in reversed(log):
        if entry.startswith("--- solve raised"):
            return entry.splitlines()[0].removeprefix("--- solve raised ").strip()
    return ""


def _write_log(stage: Path, solution: Any, log: list[str]) -> None:
    text = getattr(solution, "log", "") or ""
    (stage / LOG).write_text(text + "".join(f"\n{entry}" for entry in log))


def _plot(stage: Path, log: list[str]) -> dict[str, Any]:
    """Draw the run's pictures; the ``plots`` entry of its summary: ``files`` and ``error``.

    Pictures are not worth losing a solved run for: a failure is recorded (``error``, and the
    traceback in ``solve.log``) and ``plots/`` removed rather than left half-drawn.
    """
    try:
        from cartpend_ocp.runs.record import plot_run

        written = plot_run(stage)
    except Exception as err:
        message = f"--- plots raised {type(err).__name__}: {err}\n{traceback.format_exc()}"
        with (stage / LOG).open("a") as f:
            f.write("\n" + message)
        log.append(message)
        shutil.rmtree(stage / PLOTS, ignore_errors=True)
        return {"files": [], "error": f"{type(err).__name__}: {_reason(err)}"}
    return {"files": [Path(p).relative_to(stage).as_posix() for p in written], "error": None}


def _reason(err: Exception) -> str:
    """An error in words, its file named (an OSError's text names neither)."""
    if isinstance(err, OSError) and err.strerror:
        return f"{err.strerror}: {err.filename}" if err.filename else err.strerror
    return str(err)
