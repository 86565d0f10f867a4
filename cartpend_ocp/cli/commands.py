"""What the ``solve``, ``analytic`` and ``batch`` subcommands do, and the checks all share.

The parser is :mod:`cartpend_ocp.cli.parser`, the picture commands :mod:`cartpend_ocp.cli.pictures`.
Each command takes the parsed arguments and returns an exit code; bad input is raised as
:class:`BadInputError` before anything is written.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import json
import os
import sys
from pathlib import Path
from typing import Any

from cartpend_ocp.cli.codes import BAD_INPUT as BAD_INPUT  # re-exported
from cartpend_ocp.cli.codes import INTERNAL_ERROR as INTERNAL_ERROR  # re-exported
from cartpend_ocp.cli.codes import (
    INTERRUPTED,
    NOT_VERIFIED,
    PROG,
    SOLVED,
    BadInputError,
)
from cartpend_ocp.cli.terminal import (
    BatchProgress,
    format_analytic,
    format_batch,
    format_run,
    stdout_to_stderr,
)
from cartpend_ocp.runs.rundir import (
    NotARunError,
    commit,
    discard,
    not_a_run,
    produce_run,
    stage_dir,
    write_atomic,
)
from cartpend_ocp.scenario.errors import ScenarioError, in_file
from cartpend_ocp.scenario.loading import load_scenario
from cartpend_ocp.scenario.names import safe_name
from cartpend_ocp.scenario.schema import Scenario
from cartpend_ocp.solve.summary import json_ready


# --- solve and analytic --------------------------------------------------------------------------
def solve_command(args: argparse.Namespace) -> int:
    """``solve FILE [--out DIR] [--overwrite] [--feasibility] [--no-plots] [--json]``.

    An existing run directory is refused (exit 2, nothing touched) unless ``--overwrite``,
    which replaces it atomically once the new run is complete. ``--feasibility`` zeroes the
    objective weights (recorded in the run's ``config.yaml``): any verified trajectory will do.
    """
    scenario = read_scenario(args.file)
    if args.feasibility:
        from cartpend_ocp.solve.api import feasibility_scenario

        scenario = feasibility_scenario(scenario)
    check_out(args.out)
    target = args.out / safe_name(scenario.name)
    check_place(target, overwrite=args.overwrite)
    try:
        with stdout_to_stderr():  # what C libraries print while solving is not the result
            path, summary = solve_into(
                scenario, args.out, plots=not args.no_plots, overwrite=args.overwrite
            )
    except OSError as err:
        print(f"{PROG}: error: cannot write {target}: {_reason(err)}", file=sys.stderr)
        return NOT_VERIFIED
    warn_pictures(summary, path)
    if args.json:
        print_json({"run_dir": str(path.resolve()), **summary})
    else:
        print(format_run(summary, path.resolve()))
    return SOLVED if summary.get("status") == "solved" else NOT_VERIFIED


def solve_into(
    scenario: Scenario, out: Path, *, plots: bool = True, overwrite: bool = True
) -> tuple[Path, dict]:
    """Produce the run of ``scenario`` in this process and commit it to ``out/<name>``.

    Nothing is left behind on failure. Without ``overwrite`` an existing run raises
    :class:`BadInputError` (it may have appeared while solving), as does anything at
    ``out/<name>`` that is not a run directory, with or without ``overwrite``. With
    ``solver.starts`` > 1 the starts are solved on a pool of worker processes
    (:func:`~cartpend_ocp.solve.starts.start_pool`) that lives for this run.
    """
    from cartpend_ocp.solve.api import solve_scenario
    from cartpend_ocp.solve.starts import start_pool

    name = safe_name(scenario.name)
    stage = stage_dir(out, name)
    try:
        with start_pool(scenario) or contextlib.nullcontext() as pool:
            solve = functools.partial(solve_scenario, executor=pool) if pool else None
            summary = produce_run(scenario, stage, solve_fn=solve, plots=plots)
        return commit(stage, out / name, replace=overwrite), summary
    except NotARunError as err:
        discard(stage)
        raise BadInputError(err.problems) from None
    except FileExistsError:
        discard(stage)
        check_place(out / name, overwrite=False)
        raise
    except BaseException:
        discard(stage)
        raise


def check_place(target: Path, *, overwrite: bool) -> None:
    """Refuse to put a run where something other than a run directory is.

    Without ``overwrite``, also where a run directory is already.
    """
    problem = not_a_run(target)
    if problem is not None:
        raise BadInputError([problem])
    if target.exists() and not overwrite:
        raise BadInputError(
            [f"{target}: a run directory exists already (use --overwrite to replace it)"]
        )


def warn_pictures(summary: dict[str, Any], path: Path) -> None:
    """Say on stderr when the run's pictures could not be drawn (the run itself is kept)."""
    error = (summary.get("plots") or {}).get("error")
    if error:
        print(
            f"{PROG}: warning: the pictures of {path.resolve()} were not drawn: {error} "
            f"(the run is complete; '{PROG} plot RUN_DIR' draws them again)",
            file=sys.stderr,
        )


def _reason(err: OSError) -> str:
    return err.strerror or str(err)


def analytic_command(args: argparse.Namespace) -> int:
    """``analytic FILE [--method seed|complete] [--csv PATH] [--json]``.

    Exit 0 when the method made a trajectory (feasible or not: the figures say), 1 when it
    made none (the status and reason say why; no CSV is written).
    """
    from cartpend_ocp.seed.method import analytic_solution

    scenario = read_scenario(args.file)
    if args.csv is not None:
        check_file_target("--csv", args.csv)
    solution = analytic_solution(scenario, args.method)
    if args.csv is not None and solution.trajectory is not None:
        try:
            write_atomic(args.csv, solution.trajectory.to_csv())
        except OSError as err:
            print(f"{PROG}: error: cannot write {args.csv}: {_reason(err)}", file=sys.stderr)
            return NOT_VERIFIED
    body = _analytic_body(scenario, solution)
    if args.json:
        print_json(body)
    else:
        print(format_analytic(body, args.csv if solution.trajectory is not None else None))
    return SOLVED if solution.trajectory is not None else NOT_VERIFIED


def _analytic_body(scenario: Scenario, solution: Any) -> dict[str, Any]:
    """The method's facts, the raise and carry forces, phases and the seed room's figures."""
    from cartpend_ocp.seed.method import describe, phases_of

    body: dict[str, Any] = {"name": scenario.name, **describe(solution)}
    body["raise_force"] = getattr(solution, "raise_force", None)
    body["carry_force"] = getattr(solution, "carry_force", None)
    body["phases"] = phases_of(solution.trajectory)
    if solution.trajectory is not None:
        body.update(solution.figures.as_dict())
    return json_ready(body)


# --- batch ---------------------------------------------------------------------------------------
def batch_command(args: argparse.Namespace) -> int:
    """``batch FILE|DIR ...``: many runs into ``--out``.

    Options: ``--workers N``, ``--scheduler ADDRESS``, ``--warm-start own|neighbour``,
    ``--chain-length N``, ``--out DIR`` and more (``cartpend-ocp batch --help``).
    """
    from cartpend_ocp.runs.batch import run_batch
    from cartpend_ocp.runs.plan import SchedulerError
    from cartpend_ocp.scenario.sweep import collect_runs

    _check_batch_options(args)
    try:
        runs = collect_runs(args.paths)
    except ScenarioError as err:
        raise BadInputError(err.problems) from None
    check_out(args.out)  # and run_batch refuses what is not a run where a run is to go
    progress = BatchProgress(args.out, enabled=not (args.no_progress or args.json))
    try:
        result = run_batch(
            runs,
            args.out,
            args.workers,
            timeout=args.timeout,
            plots=not args.no_plots,
            retry_failed=args.retry_failed,
            scheduler=args.scheduler,
            warm_start=args.warm_start,
            chain_length=args.chain_length,
            on_start=progress.start,
            on_outcome=progress,
        )
    except SchedulerError as err:
        raise BadInputError([str(err)]) from None
    except NotARunError as err:
        raise BadInputError(err.problems) from None
    finally:
        progress.close()
    if args.json:
        print_json(_batch_body(result))
    else:
        print(format_batch(result))
    if result.interrupted:
        return INTERRUPTED
    return SOLVED if result.all_solved else NOT_VERIFIED


def _check_batch_options(args: argparse.Namespace) -> None:
    problems = []
    if args.workers is not None and args.workers < 1:
        problems.append(f"--workers: must be at least 1, got {args.workers}")
    if args.timeout is not None and not args.timeout > 0:
        problems.append(f"--timeout: must be > 0 seconds, got {args.timeout:g}")
    if args.chain_length < 1:
        problems.append(f"--chain-length: must be at least 1, got {args.chain_length}")
    problems += scheduler_problems(args.scheduler)
    if problems:
        raise BadInputError(problems)


def scheduler_problems(scheduler: str | None) -> list[str]:
    """Why ``--scheduler`` cannot be used (Dask distributed is not installed), if given."""
    if not scheduler:
        return []
    from cartpend_ocp.runs.batch import import_distributed

    try:
        import_distributed()
    except ImportError as err:
        return [str(err)]
    return []


def _batch_body(result: Any) -> dict[str, Any]:
    runs = [
        {
            "name": o.run.name,
            "status": o.status,
            "path": str(o.path.resolve()),
            "skipped": o.skipped,
        }
        for o in result.outcomes
    ]
    return {
        "summary_csv": str(result.summary_csv.resolve()),
        "total": result.total,
        "interrupted": result.interrupted,
        "runs": runs,
    }


# --- shared --------------------------------------------------------------------------------------
def read_scenario(path: Path) -> Scenario:
    """:func:`load_scenario`, its problems turned into :class:`BadInputError` naming the file."""
    try:
        return load_scenario(path)
    except ScenarioError as err:
        raise BadInputError([in_file(path, line) for line in err.problems]) from None


def check_out(out: Path) -> None:
    """Refuse an output folder that cannot be one (a file, below a file, not writable)."""
    if out.exists() and not out.is_dir():
        raise BadInputError([f"--out {out}: exists and is not a folder"])
    parent = next((p for p in (out, *out.parents) if p.exists()), Path("."))
    if not parent.is_dir():
        raise BadInputError([f"--out {out}: {parent} is a file, not a folder"])
    if not os.access(parent, os.W_OK):
        raise BadInputError([f"--out {out}: {parent} is not writable"])


def check_file_target(option: str, path: Path) -> None:
    """Refuse a file to write that cannot be one: a folder, or in a folder that is not one."""
    if path.is_dir():
        raise BadInputError([f"{option} {path}: is a folder, not a file"])
    if not path.parent.is_dir():
        raise BadInputError([f"{option} {path}: {path.parent} is not a folder"])
    if not os.access(path.parent, os.W_OK):
        raise BadInputError([f"{option} {path}: {path.parent} is not writable"])


def check_run_dir(run_dir: Path) -> None:
    """Refuse a path that is not a run directory."""
    if not (run_dir / "config.yaml").is_file():
        raise BadInputError([f"{run_dir}: not a run directory (no config.yaml)"])


def print_json(data: Any) -> None:
    """Strict JSON on stdout."""
    print(json.dumps(json_ready(data), indent=2, allow_nan=False))
