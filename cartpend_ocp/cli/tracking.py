"""``cartpend-ocp track RUN_DIR``: the gains along a run's verified plan and their Monte Carlo.

The parser's options are added by :func:`add_track`; :func:`track_command` checks them,
writes ``RUN_DIR/tracking/`` (:mod:`cartpend_ocp.runs.tracking`) and returns the exit code:
0 when the success rate reaches the target (or none was asked for), 1 when it does not, 2 for
bad input (nothing written).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from cartpend_ocp.cli.commands import (
    NOT_VERIFIED,
    SOLVED,
    BadInputError,
    print_json,
    scheduler_problems,
)

EXAMPLES = (
    "track runs/obstacle-course",
    "track runs/obstacle-course --plant configs/plants/aau_rig.yaml --runs 200 --workers 2",
    "track runs/obstacle-course --plant configs/plants/aau_rig.yaml --tighten --target 0.95",
    "track runs/obstacle-course --scheduler tcp://10.0.0.5:8786 --json",
)


def add_track(sub: argparse.ArgumentParser) -> None:
    """The ``track`` subcommand's arguments."""
    sub.add_argument("run_dir", metavar="RUN_DIR", type=Path, help="a solved run directory")
    sub.add_argument("--runs", type=int, default=200, metavar="N", help="Monte Carlo runs (200)")
    sub.add_argument("--seed", type=int, default=0, metavar="S", help="their seed (default 0)")
    sub.add_argument(
        "--workers", type=int, default=1, metavar="N", help="worker processes (default 1: here)"
    )
    sub.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler, tcp://host:port")
    sub.add_argument(
        "--plant",
        type=Path,
        metavar="FILE",
        help="YAML file whose plant: (and tracking:) sections replace the run's",
    )
    sub.add_argument(
        "--tighten",
        action="store_true",
        help="re-plan with the margins the Monte Carlo lacks until --target is reached",
    )
    sub.add_argument(
        "--target",
        type=float,
        metavar="RATE",
        help="closed-loop success rate to reach, in (0, 1] (with --tighten default 0.95); "
        "exit 1 when it is not",
    )
    sub.add_argument(
        "--rounds", type=int, default=5, metavar="N", help="re-plans at most (default 5)"
    )
    sub.add_argument("--no-plots", action="store_true", help="skip the pictures in plots/")
    sub.add_argument("--json", action="store_true", help="print summary.json for scripts")


def track_command(args: argparse.Namespace) -> int:
    """``track RUN_DIR [--runs N] [--seed S] [--workers N] [--scheduler ADDRESS] ...``."""
    from cartpend_ocp.runs.plan import SchedulerError
    from cartpend_ocp.runs.tracking import TrackingInputError, TrackOptions, track_run

    _check(args)
    options = TrackOptions(
        runs=args.runs,
        seed=args.seed,
        workers=args.workers,
        scheduler=args.scheduler,
        plant_file=args.plant,
        tighten=args.tighten,
        target=args.target,
        rounds=args.rounds,
        plots=not args.no_plots,
    )
    try:
        summary = track_run(args.run_dir, options)
    except (TrackingInputError, SchedulerError) as err:
        raise BadInputError(getattr(err, "problems", [str(err)])) from None
    folder = (args.run_dir / "tracking").resolve()
    if args.json:
        print_json({"tracking_dir": str(folder), **summary})
    else:
        print(format_tracking(summary, folder))
    return NOT_VERIFIED if summary["status"] == "not met" else SOLVED


def _check(args: argparse.Namespace) -> None:
    problems = []
    for option, value, least in (("--runs", args.runs, 1), ("--workers", args.workers, 1)):
        if value < least:
            problems.append(f"{option}: must be at least {least}, got {value}")
    if args.rounds < 0:
        problems.append(f"--rounds: must be at least 0, got {args.rounds}")
    if args.seed < 0:
        problems.append(f"--seed: must be at least 0, got {args.seed}")
    if args.target is not None and not 0 < args.target <= 1:
        problems.append(f"--target: must lie in (0, 1], got {args.target:g}")
    if args.plant is not None and not args.plant.is_file():
        problems.append(f"--plant {args.plant}: no such file")
    problems += scheduler_problems(args.scheduler)
    if problems:
        raise BadInputError(problems)


def format_tracking(summary: dict[str, Any], folder: Path) -> str:
    """The Monte Carlo on one screen: both loops' success and margins, the rounds, the path."""
    lines = [f"{summary['name']}: {_verdict(summary)}", ""]
    lines.append(f"  {'':26}{'closed loop':>14}{'open loop':>14}")
    for label, key, scale in (
        ("success", "success_rate", 100.0),
        ("least clearance [mm]", "least_clearance", 1000.0),
        ("least rail margin [mm]", "rail_margin", 1000.0),
        ("largest final |x error| [mm]", "final_error", 1000.0),
    ):
        row = [_figure(summary.get(loop), key, scale) for loop in ("closed_loop", "open_loop")]
        lines.append(f"  {label:26}{row[0]:>14}{row[1]:>14}")
    rounds = (summary.get("tighten") or {}).get("rounds") or []
    for number, r in enumerate(rounds):
        rate = r["success_rate"]
        shown = "not evaluated" if rate is None else f"{100 * rate:.1f} %"
        lines.append(
            f"  round {number}: clearance {1000 * r['clearance']:.1f} mm, rail "
            f"[{r['rail'][0]:.4f}, {r['rail'][1]:.4f}] m, plan {r['status']}: {shown}"
        )
    lines += ["", f"  {summary['runs']} runs, seed {summary['seed']}, {summary['seconds']:.1f} s"]
    return "\n".join([*lines, "", "tracking directory:", f"  {folder}"])


def _verdict(summary: dict[str, Any]) -> str:
    rate, target = 100 * summary["success_rate"], summary.get("target")
    if target is None:
        return f"closed loop succeeds in {rate:.1f} % of the runs"
    word = "reached" if summary["status"] == "met" else "NOT reached"
    return f"closed loop succeeds in {rate:.1f} % of the runs: target {100 * target:g} % {word}"


def _figure(loop: dict[str, Any] | None, key: str, scale: float) -> str:
    if not loop:
        return "-"
    if key == "success_rate":
        return f"{scale * loop[key]:.1f} %"
    if key == "final_error":
        value = (loop[key].get("x") or {}).get("p100")
    else:
        value = (loop.get(key) or {}).get("p0")
    return "-" if value is None else f"{scale * value:.2f}"
