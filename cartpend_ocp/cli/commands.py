"""What each ``cartpend-ocp`` subcommand does (the parser is in :mod:`cartpend_ocp.cli.main`).

Each command takes the parsed arguments and returns an exit code; bad input is raised as
:class:`BadInputError` before anything is written. Pictures come from :mod:`cartpend_ocp.viz.plots`,
:mod:`cartpend_ocp.viz.animation` and :mod:`cartpend_ocp.seed.portrait`; nothing is drawn here.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import json
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from cartpend_ocp.cli.terminal import BatchProgress, format_analytic, format_batch, format_run
from cartpend_ocp.runs.rundir import commit, discard, produce_run, stage_dir
from cartpend_ocp.scenario.errors import ScenarioError, in_file
from cartpend_ocp.scenario.loading import load_scenario
from cartpend_ocp.scenario.names import safe_name
from cartpend_ocp.scenario.schema import Scenario
from cartpend_ocp.solve.summary import json_ready

SOLVED = 0
"""Exit code: solved and verified (for ``analytic``, ``plot``...: done)."""
NOT_VERIFIED = 1
"""Exit code: the solver did not reach a verified solution; the run directory says why."""
BAD_INPUT = 2
"""Exit code: bad input, one line per problem on stderr, nothing written."""
INTERNAL_ERROR = 70
"""Exit code: a bug in cartpend-ocp (``EX_SOFTWARE`` of sysexits.h); one line on stderr."""
INTERRUPTED = 130
"""Exit code: Ctrl-C or SIGTERM; nothing half-written is left."""
PROG = "cartpend-ocp"


class BadInputError(Exception):
    """Input refused before anything is written; ``problems`` holds one line each."""

    def __init__(self, problems: Sequence[str]) -> None:
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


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
    if not args.overwrite:
        check_free(target)
    try:
        path, summary = solve_into(
            scenario, args.out, plots=not args.no_plots, overwrite=args.overwrite
        )
    except OSError as err:
        print(f"{PROG}: error: cannot write {target}: {_reason(err)}", file=sys.stderr)
        return NOT_VERIFIED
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
    :class:`BadInputError` (it may have appeared while solving). With ``solver.starts`` > 1
    the starts are solved on a pool of worker processes (:func:`~cartpend_ocp.solve.starts.
    start_pool`) that lives for this run.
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
    except FileExistsError:
        discard(stage)
        check_free(out / name)
        raise
    except BaseException:
        discard(stage)
        raise


def check_free(target: Path) -> None:
    """Refuse to write a run where one exists already."""
    if target.exists():
        raise BadInputError(
            [f"{target}: a run directory exists already (use --overwrite to replace it)"]
        )


def _reason(err: OSError) -> str:
    return err.strerror or str(err)


def analytic_command(args: argparse.Namespace) -> int:
    """``analytic FILE [--csv PATH] [--json]``."""
    from cartpend_ocp.seed.analytic import analytic_trajectory

    scenario = read_scenario(args.file)
    try:
        solution = analytic_trajectory(scenario)
    except ValueError as err:
        print(f"{PROG}: {scenario.name}: no analytic trajectory: {err}")
        return NOT_VERIFIED
    if args.csv is not None:
        solution.trajectory.write_csv(args.csv)
    body = _analytic_body(scenario, solution)
    if args.json:
        print_json(body)
    else:
        print(format_analytic(body, args.csv))
    return SOLVED


def _analytic_body(scenario: Scenario, solution: Any) -> dict[str, Any]:
    phases = [{"name": p.name, "start": p.start, "end": p.end} for p in solution.trajectory.phases]
    body = {
        "name": scenario.name,
        "target_angle": solution.target_angle,
        "raise_force": solution.raise_force,
        "carry_force": solution.carry_force,
        "phases": phases,
        **solution.figures.as_dict(),
    }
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
    check_out(args.out)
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
    if args.scheduler:
        from cartpend_ocp.runs.batch import import_distributed

        try:
            import_distributed()
        except ImportError as err:
            problems.append(str(err))
    if problems:
        raise BadInputError(problems)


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


# --- pictures ------------------------------------------------------------------------------------
def plot_command(args: argparse.Namespace) -> int:
    """``plot RUN_DIR``: the run's pictures under ``RUN_DIR/plots/``."""
    from cartpend_ocp.runs.record import plot_run

    check_run_dir(args.run_dir)
    for path in plot_run(args.run_dir):
        print(Path(path).resolve())
    return SOLVED


def animate_command(args: argparse.Namespace) -> int:
    """``animate RUN_DIR [--speed X] [--fps N] [--format gif|mp4]``."""
    from cartpend_ocp.runs.record import animate_run

    check_run_dir(args.run_dir)
    for option, value in (("--speed", args.speed), ("--fps", args.fps)):
        if not value > 0:
            raise BadInputError([f"{option}: must be > 0, got {value:g}"])
    try:
        path = animate_run(args.run_dir, speed=args.speed, fps=args.fps, fmt=args.format)
    except (RuntimeError, FileNotFoundError) as err:
        raise BadInputError([str(err)]) from None
    print(Path(path).resolve())
    return SOLVED


def portrait_command(args: argparse.Namespace) -> int:
    """``portrait FILE [--force F] [--run RUN_DIR]... [--out PATH]``."""
    from cartpend_ocp.viz.portrait import plot_portrait

    scenario = read_scenario(args.file)
    for run_dir in args.run:
        check_run_dir(run_dir)
    trajectories = [t for run_dir in args.run for t in _run_trajectories(run_dir, len(args.run))]
    path = args.out or Path(f"{safe_name(scenario.name)}-portrait.png")
    model = scenario.model.to_model()
    plot_portrait(model, args.force, trajectories=trajectories, path=path)
    print(path.resolve())
    return SOLVED


def _run_trajectories(run_dir: Path, runs: int) -> list:
    from cartpend_ocp.physics.trajectory import Trajectory

    found = []
    for label, file in (("optimal", "trajectory.csv"), ("analytic", "analytic.csv")):
        if (run_dir / file).is_file():
            name = label if runs == 1 else f"{run_dir.name} {label}"
            found.append(Trajectory.read_csv(run_dir / file, label=name))
    return found


# --- shared --------------------------------------------------------------------------------------
def read_scenario(path: Path) -> Scenario:
    """:func:`load_scenario`, its problems turned into :class:`BadInputError` naming the file."""
    try:
        return load_scenario(path)
    except ScenarioError as err:
        raise BadInputError([in_file(path, line) for line in err.problems]) from None


def check_out(out: Path) -> None:
    """Refuse an output folder that cannot be one."""
    if out.exists() and not out.is_dir():
        raise BadInputError([f"--out {out}: exists and is not a folder"])
    parent = next((p for p in (out, *out.parents) if p.exists()), Path("."))
    if not os.access(parent, os.W_OK):
        raise BadInputError([f"--out {out}: {parent} is not writable"])


def check_run_dir(run_dir: Path) -> None:
    """Refuse a path that is not a run directory."""
    if not (run_dir / "config.yaml").is_file():
        raise BadInputError([f"{run_dir}: not a run directory (no config.yaml)"])


def print_json(data: Any) -> None:
    """Strict JSON on stdout."""
    print(json.dumps(json_ready(data), indent=2, allow_nan=False))
