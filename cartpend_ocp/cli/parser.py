"""The ``cartpend-ocp`` argument parser: every subcommand, its options and examples.

What each subcommand does is :mod:`cartpend_ocp.cli.commands`; running one, with its exit
codes, is :func:`cartpend_ocp.cli.main.main`.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import textwrap
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from cartpend_ocp.cli import commands as commands_
from cartpend_ocp.cli import identification as identification_
from cartpend_ocp.cli import pictures
from cartpend_ocp.cli import tracking as tracking_
from cartpend_ocp.cli.codes import PROG
from cartpend_ocp.runs.plan import BATCH_WARM_STARTS, CHAIN_LENGTH


def _version() -> str:
    """The installed package's version."""
    try:
        return importlib.metadata.version("cartpend-ocp")
    except importlib.metadata.PackageNotFoundError:  # run from a source tree
        return "unknown"


Subparsers = Any
"""``argparse``'s subparsers action (its class is private)."""


# --- the parser ----------------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand."""
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="Plan cart-pendulum trajectories with CasADi and Ipopt.",
        epilog=_examples(
            "solve configs/obstacle_course.yaml --out runs",
            "batch configs/sweeps/pendulum_mass.yaml --workers 4",
            "plot runs/obstacle-course",
            "track runs/obstacle-course --plant configs/plants/aau_rig.yaml",
        )
        + "\n\nexit codes: 0 solved, 1 not verified, 2 bad input, 70 internal error, "
        "130 interrupted",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    commands = parser.add_subparsers(title="commands", metavar="COMMAND", required=True)
    adders = (_add_solve, _add_analytic, _add_batch, _add_plot, _add_animate, _add_portrait)
    for add in (*adders, _add_track, _add_identify, _add_excite):
        add(commands)
    return parser


def _examples(*lines: str) -> str:
    return "examples:\n" + "\n".join(f"  {PROG} {line}" for line in lines)


def _command(
    commands: Subparsers, name: str, help: str, examples: Sequence[str], run: Callable
) -> argparse.ArgumentParser:
    sub = commands.add_parser(
        name,
        help=help,
        description=textwrap.fill(help, 88),
        epilog=_examples(*examples),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub.set_defaults(command=run)
    return sub


def _add_solve(commands: Subparsers) -> None:
    sub = _command(
        commands,
        "solve",
        "Solve one scenario and write its run directory OUT/<name>/.",
        [
            "solve configs/obstacle_course.yaml",
            "solve runs/obstacle-course/config.yaml --json",
            "solve configs/hard/infeasible_wall.yaml --feasibility",
        ],
        commands_.solve_command,
    )
    sub.add_argument("file", metavar="FILE", type=Path, help="scenario file (YAML)")
    _add_out(sub)
    sub.add_argument(
        "--overwrite",
        action="store_true",
        help="replace an existing run directory OUT/<name> (default: refuse, exit 2)",
    )
    sub.add_argument(
        "--feasibility",
        action="store_true",
        help="only ask whether the task can be done: both objective weights set to 0",
    )
    sub.add_argument("--no-plots", action="store_true", help="skip the pictures in plots/")
    _add_json(sub)


def _add_analytic(commands: Subparsers) -> None:
    sub = _command(
        commands,
        "analytic",
        "Compute the analytic trajectory of a scenario (no solver): the completed five-phase "
        "one, or the seed's three phases (analytic.method or --method). Exit 1 when the "
        "method makes none; it says why.",
        [
            "analytic configs/two_posts.yaml",
            "analytic configs/obstacle_course.yaml --method seed --csv analytic.csv",
        ],
        commands_.analytic_command,
    )
    sub.add_argument("file", metavar="FILE", type=Path, help="scenario file (YAML)")
    sub.add_argument(
        "--method",
        choices=("seed", "complete"),
        help="the analytic method (default: the scenario's analytic.method, itself 'complete')",
    )
    sub.add_argument("--csv", type=Path, metavar="PATH", help="also write the trajectory CSV")
    _add_json(sub)


def _add_batch(commands: Subparsers) -> None:
    sub = _command(
        commands,
        "batch",
        "Solve many scenarios (files, folders, sweeps), each in its own worker process, "
        "into OUT/<run>/ and OUT/summary.csv; runs already complete in OUT are skipped, so "
        "an interrupted batch resumes.",
        [
            "batch configs/sweeps/pendulum_mass.yaml --workers 4",
            "batch configs/ --out runs --timeout 300",
            "batch configs/sweeps/ --scheduler tcp://10.0.0.5:8786",
            "batch configs/sweeps/pendulum_mass.yaml --warm-start neighbour",
        ],
        commands_.batch_command,
    )
    sub.add_argument("paths", metavar="FILE|DIR", nargs="+", type=Path, help="scenarios")
    _add_out(sub)
    sub.add_argument("--workers", type=int, metavar="N", help="runs at once (default: cores)")
    sub.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler, tcp://host:port")
    sub.add_argument("--timeout", type=float, metavar="SECONDS", help="limit per run")
    sub.add_argument("--retry-failed", action="store_true", help="re-solve unsolved runs too")
    sub.add_argument(
        "--warm-start",
        choices=BATCH_WARM_STARTS,
        default="own",
        help="own: each run from its scenario's warm start (default); neighbour: each run of "
        "a structure from the last solved run of its chain of --chain-length consecutive runs "
        "(sweep order; on Dask a chain is one task)",
    )
    sub.add_argument(
        "--chain-length",
        type=int,
        default=CHAIN_LENGTH,
        metavar="N",
        help=f"runs per neighbour chain (default {CHAIN_LENGTH})",
    )
    sub.add_argument("--no-plots", action="store_true", help="skip the pictures in plots/")
    sub.add_argument("--no-progress", action="store_true", help="no progress bar or run lines")
    _add_json(sub)


def _add_plot(commands: Subparsers) -> None:
    sub = _command(
        commands,
        "plot",
        "Draw a run directory's pictures into RUN_DIR/plots/.",
        ["plot runs/obstacle-course"],
        pictures.plot_command,
    )
    sub.add_argument("run_dir", metavar="RUN_DIR", type=Path, help="a run directory")


def _add_animate(commands: Subparsers) -> None:
    sub = _command(
        commands,
        "animate",
        "Animate a run's trajectory into RUN_DIR/plots/animation.<format>.",
        ["animate runs/obstacle-course", "animate runs/obstacle-course --speed 0.5 --format mp4"],
        pictures.animate_command,
    )
    sub.add_argument("run_dir", metavar="RUN_DIR", type=Path, help="a run directory")
    sub.add_argument("--speed", type=float, default=1.0, help="playback speed (default 1)")
    sub.add_argument(
        "--fps", type=float, default=25.0, help="frames per second (default 25, at most 100)"
    )
    sub.add_argument("--format", choices=("gif", "mp4"), default="gif", help="(default gif)")


def _add_portrait(commands: Subparsers) -> None:
    sub = _command(
        commands,
        "portrait",
        "Draw the phase portrait (theta, dtheta) of a scenario's reduced dynamics.",
        [
            "portrait configs/obstacle_course.yaml --force 2.0",
            "portrait FILE --run runs/obstacle-course --out portrait.png",
        ],
        pictures.portrait_command,
    )
    sub.add_argument("file", metavar="FILE", type=Path, help="scenario file (YAML)")
    sub.add_argument("--force", type=float, default=0.0, help="constant force F [N] (default 0)")
    sub.add_argument(
        "--run",
        type=Path,
        action="append",
        default=[],
        metavar="RUN_DIR",
        help="overlay this run's trajectories (repeatable)",
    )
    sub.add_argument(
        "--out",
        type=Path,
        metavar="PATH",
        help="picture file, its suffix the format (no suffix: .png), or a folder for "
        "<name>-portrait.png (default: that name here)",
    )


def _add_track(commands: Subparsers) -> None:
    sub = _command(
        commands,
        "track",
        "Design the rig's tracking controller along a run's verified trajectory, try it on a "
        "Monte Carlo of plants that differ from the model (closed loop and open loop), and "
        "write RUN_DIR/tracking/: gains.csv, gains.c, summary.json, plots/. Exit 0 when the "
        "closed loop reaches --target (or none is asked), 1 when not, 2 for bad input.",
        tracking_.EXAMPLES,
        tracking_.track_command,
    )
    tracking_.add_track(sub)


def _add_identify(commands: Subparsers) -> None:
    sub = _command(
        commands,
        "identify",
        "Estimate the cart mass and the frictions (or the parameters of --estimate) from a "
        "rig log t,x,theta,F, with their uncertainty, and write OUT/<log stem>/: "
        "identified.yaml (the scenario with the estimates), identification.json, plots/. "
        "Exit 0 identified, 1 not (the directory says why), 2 bad input.",
        identification_.IDENTIFY_EXAMPLES,
        identification_.identify_command,
    )
    identification_.add_identify(sub)


def _add_excite(commands: Subparsers) -> None:
    sub = _command(
        commands,
        "excite",
        "Design a force profile t,F for the rig that makes the parameters identifiable, on "
        "the rail and within the force limit, and write OUT/<name>-excitation/ with the "
        "standard deviations predicted for it and for a plain multisine of the same power.",
        identification_.EXCITE_EXAMPLES,
        identification_.excite_command,
    )
    identification_.add_excite(sub)


def _add_out(sub: argparse.ArgumentParser) -> None:
    help = "output folder (default: runs)"
    sub.add_argument("--out", type=Path, default=Path("runs"), metavar="DIR", help=help)


def _add_json(sub: argparse.ArgumentParser) -> None:
    sub.add_argument("--json", action="store_true", help="print JSON for scripts instead")
