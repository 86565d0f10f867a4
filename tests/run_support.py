"""Small scenarios and injectable solvers for the tests of the command line and batches.

The solvers are module-level functions so that a worker process can unpickle them (the batch
passes its ``sys.path`` on, so this module is found there too).
"""

from __future__ import annotations

import copy
import errno
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import yaml

from cartpend_ocp.runs.layout import RUN_FIELDS
from cartpend_ocp.scenario.schema import Scenario

SMALL: dict[str, Any] = {
    "name": "small",
    "model": {"cart_mass": 1.0, "pendulum_mass": 0.2, "rod_length": 0.3},
    "limits": {"rail": [-0.5, 0.5], "force": 20.0},
    "task": {
        "start": {"x": -0.2, "theta": 3.141592653589793, "dx": 0.0, "dtheta": 0.0},
        "goal": {"x": 0.2, "theta": 3.141592653589793, "dx": 0.0, "dtheta": 0.0},
        "duration": {"min": 0.5, "max": 4.0},
    },
    "ocp": {"intervals": 20, "warm_start": "linear"},
}
"""A rest-to-rest transfer without obstacles: solved in well under a second."""

OBSTACLES = {
    "clearance": 0.02,
    "items": [
        {"box": {"x": [-0.05, 0.05], "y": [-1.0, -0.1]}, "name": "post under the rail"},
        {"circle": {"center": [0.25, 0.2], "radius": 0.05}, "name": "ball above the rail"},
    ],
}
"""The seed's kind of course: a post under the rail, a ball above it."""

SWEEP = {"model.pendulum_mass": [0.1, 0.2, 0.3], "task.goal.x": [0.1, 0.2]}
"""Six small runs."""


def small(**changes: Any) -> dict[str, Any]:
    """A copy of :data:`SMALL` with top-level sections replaced."""
    data = copy.deepcopy(SMALL)
    data.update(copy.deepcopy(changes))
    return data


def course() -> dict[str, Any]:
    """:data:`SMALL` on the rail ``[-0.5, 0.5]`` from -0.35 to 0.35, past :data:`OBSTACLES`."""
    data = small(obstacles=OBSTACLES)
    data["task"]["start"]["x"], data["task"]["goal"]["x"] = -0.35, 0.35
    return data


def write_yaml(path: Path, data: dict[str, Any]) -> Path:
    """Write ``data`` as YAML to ``path``; returns ``path``."""
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def sweep_file(folder: Path, name: str = "sweep", sweep: dict | None = None) -> Path:
    """A scenario file of :data:`SMALL` with a ``sweep:`` section (default :data:`SWEEP`)."""
    return write_yaml(folder / f"{name}.yaml", small(name=name, sweep=sweep or SWEEP))


def real_solve(scenario: Scenario) -> Any:
    """The package's solver."""
    from cartpend_ocp.solve.api import solve_scenario

    return solve_scenario(scenario)


def slow_solve(scenario: Scenario) -> Any:
    """The real solver after a pause, so that a test can interrupt a batch midway."""
    time.sleep(1.5)
    return real_solve(scenario)


def slower_solve(scenario: Scenario) -> Any:
    """:func:`slow_solve` with a longer pause: a wide window in which to interrupt a batch
    whose worker processes, reused from run to run, are otherwise quick."""
    time.sleep(4.0)
    return real_solve(scenario)


def misbehaving_solve(scenario: Scenario) -> Any:
    """Fails by the pendulum mass: 0.1 raises, 0.2 exits, 0.3 is SIGKILLed, 0.4 hangs."""
    mass = scenario.model.pendulum_mass
    if mass == 0.1:
        raise RuntimeError("injected failure for m = 0.1")
    if mass == 0.2:
        os._exit(3)
    if mass == 0.3:
        os.kill(os.getpid(), signal.SIGKILL)
    if mass == 0.4:
        time.sleep(60)
    return real_solve(scenario)


def raising_solve(scenario: Scenario) -> Any:
    """Always raises."""
    raise ValueError(f"injected failure in {scenario.name}")


def full_disk_solve(scenario: Scenario) -> Any:
    """The real solver; for a pendulum mass of 0.2 the disk then fills up (ENOSPC).

    From then on every ``Path.write_text`` in this process writes half its text and raises
    ``OSError(ENOSPC)``, as a full disk does, so the run's files are left half-written.
    """
    solution = real_solve(scenario)
    if scenario.model.pendulum_mass == 0.2:
        Path.write_text = _half_written
    return solution


def _half_written(self: Path, data: str, *args: Any, **kwargs: Any) -> int:
    with open(self, "w") as f:
        f.write(data[: len(data) // 2])
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(self))


def batch_process(paths: list[Path], out: Path, *args: str, solve: str = "slow_solve"):
    """``cartpend-ocp batch PATHS --out OUT ARGS`` in a process, solving with ``solve`` of
    this module (default :func:`slow_solve`, so that the batch can be stopped midway).

    The process turns SIGINT into KeyboardInterrupt whatever it inherited: Python leaves an
    inherited "ignore SIGINT" as it is, and a shell gives it to every background job
    (``pytest ... &`` in a script), so a Ctrl-C test would otherwise see its SIGINT ignored
    and the batch finish with exit 0."""
    script = (
        "import signal; signal.signal(signal.SIGINT, signal.default_int_handler)\n"
        "import sys, cartpend_ocp.runs.batch as b, run_support\n"
        "real = b.run_batch\n"
        f"b.run_batch = lambda *a, **k: real(*a, solve_fn=run_support.{solve}, **k)\n"
        "from cartpend_ocp.cli.main import main\n"
        "sys.exit(main(sys.argv[1:]))\n"
    )
    command = [sys.executable, "-c", script, "batch", *map(str, paths), "--out", str(out), *args]
    here = str(Path(__file__).resolve().parent)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([here, *sys.path])}
    return subprocess.Popen(
        command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, text=True
    )


SUMMARY_KEYS = set(RUN_FIELDS)
"""The fields of summary.json that every run has (docs/run-directory.md; checked against it in
tests/runs/test_no_clobbering.py)."""
