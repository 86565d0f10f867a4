"""The picture subcommands: ``plot``, ``animate`` and ``portrait``.

Each checks its numbers and paths first (exit 2, one line, nothing written) and reads a run
directory as :func:`cartpend_ocp.runs.record.load_run` does: a damaged one is bad input naming
the file. Pictures come from :mod:`cartpend_ocp.viz`; nothing is drawn here.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

from cartpend_ocp.cli.codes import NOT_VERIFIED, PROG, SOLVED, BadInputError
from cartpend_ocp.cli.commands import check_file_target, check_run_dir, read_scenario
from cartpend_ocp.scenario.names import safe_name

MAX_FPS = 100.0
"""Most frames per second of an animation: a GIF shows a frame for whole hundredths of a
second (and most viewers slow anything above 50)."""
PORTRAIT_FORMATS = ("png", "pdf", "svg", "jpg", "jpeg", "tif", "tiff", "webp", "eps", "ps")
"""The suffixes ``portrait --out`` takes (the picture's format; none means ``.png``)."""


def plot_command(args: argparse.Namespace) -> int:
    """``plot RUN_DIR``: the run's pictures under ``RUN_DIR/plots/``."""
    from cartpend_ocp.runs.record import DamagedRunError, plot_run

    check_run_dir(args.run_dir)
    try:
        written = plot_run(args.run_dir)
    except DamagedRunError as err:
        raise BadInputError(err.problems) from None
    except OSError as err:
        return _cannot_write(args.run_dir / "plots", err)
    if not written:
        raise BadInputError(
            [f"{args.run_dir}: neither trajectory.csv nor analytic.csv: nothing to draw"]
        )
    for path in written:
        print(Path(path).resolve())
    return SOLVED


def animate_command(args: argparse.Namespace) -> int:
    """``animate RUN_DIR [--speed X] [--fps N] [--format gif|mp4]``."""
    from cartpend_ocp.runs.record import DamagedRunError, animate_run
    from cartpend_ocp.viz.animation import TooManyFramesError

    check_run_dir(args.run_dir)
    _check_playback(args.speed, args.fps)
    try:
        path = animate_run(args.run_dir, speed=args.speed, fps=args.fps, fmt=args.format)
    except DamagedRunError as err:
        raise BadInputError(err.problems) from None
    except TooManyFramesError as err:
        raise BadInputError([f"--speed {args.speed:g} --fps {args.fps:g}: {err}"]) from None
    except (RuntimeError, FileNotFoundError) as err:
        raise BadInputError([str(err)]) from None
    except OSError as err:
        return _cannot_write(args.run_dir / "plots", err)
    print(Path(path).resolve())
    return SOLVED


def _check_playback(speed: float, fps: float) -> None:
    """``--speed``: a finite number > 0; ``--fps``: > 0 and at most :data:`MAX_FPS`."""
    problems = []
    if not (speed > 0 and math.isfinite(speed)):
        problems.append(f"--speed: must be > 0 and finite, got {speed:g}")
    if not 0 < fps <= MAX_FPS:
        problems.append(f"--fps: must be > 0 and at most {MAX_FPS:g}, got {fps:g}")
    if problems:
        raise BadInputError(problems)


def portrait_command(args: argparse.Namespace) -> int:
    """``portrait FILE [--force F] [--run RUN_DIR]... [--out PATH]``.

    ``--out`` a folder: ``<name>-portrait.png`` in it; a path without suffix gets ``.png``.
    The path printed is the file written.
    """
    from cartpend_ocp.viz.portrait import force_bound, plot_portrait

    scenario = read_scenario(args.file)
    model = scenario.model.to_model()
    if not abs(args.force) <= force_bound(model):
        bound = force_bound(model)
        raise BadInputError(
            [f"--force {args.force:g}: must be a finite force of at most {bound:.4g} N in size"]
        )
    for run_dir in args.run:
        check_run_dir(run_dir)
    trajectories = [t for run_dir in args.run for t in _run_trajectories(run_dir, len(args.run))]
    path = portrait_path(args.out, safe_name(scenario.name))
    partial = path.with_name(f".{path.stem}.partial{path.suffix}")
    try:
        plot_portrait(model, args.force, trajectories=trajectories, path=partial)
        os.replace(partial, path)
    except OSError as err:
        partial.unlink(missing_ok=True)
        return _cannot_write(path, err)
    print(path.resolve())
    return SOLVED


def portrait_path(out: Path | None, name: str) -> Path:
    """Where ``portrait --out OUT`` writes (:class:`BadInputError` for a place it cannot)."""
    if out is None:
        out = Path(f"{name}-portrait.png")
    elif out.is_dir():
        out = out / f"{name}-portrait.png"
    elif not out.suffix:
        out = out.with_name(out.name + ".png")
    if out.suffix.lower().lstrip(".") not in PORTRAIT_FORMATS:
        formats = ", ".join(PORTRAIT_FORMATS)
        raise BadInputError([f"--out {out}: unknown picture format {out.suffix} (use {formats})"])
    check_file_target("--out", out)
    return out


def _run_trajectories(run_dir: Path, runs: int) -> list:
    from cartpend_ocp.physics.trajectory import Trajectory

    found = []
    for label, file in (("optimal", "trajectory.csv"), ("analytic", "analytic.csv")):
        if (run_dir / file).is_file():
            name = label if runs == 1 else f"{run_dir.name} {label}"
            try:
                found.append(Trajectory.read_csv(run_dir / file, label=name))
            except ValueError as err:  # it names the file and the line
                raise BadInputError([str(err)]) from None
    return found


def _cannot_write(path: Path, err: OSError) -> int:
    """Say that ``path`` could not be written (a full disk, say): exit 1."""
    print(f"{PROG}: error: cannot write {path}: {err.strerror or err}", file=sys.stderr)
    return NOT_VERIFIED
