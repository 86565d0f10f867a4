"""One run in its own worker process: crashes, timeouts and stray output kept inside it.

CasADi and Ipopt keep global state, and a solve can crash or stall; so every run of a batch is
solved by a fresh ``python`` process (:class:`IsolatedRun`) that writes the run into a staging
directory (:func:`cartpend_ocp.rundir.produce_run`). The process runs in its own session (a
Ctrl-C at the terminal reaches only the supervisor), its stdout and stderr go to a file that is
folded into ``solve.log`` (nothing interleaves on the terminal), and it exits by itself when
its parent dies. :meth:`IsolatedRun.settle` records a crash, a kill or a timeout in the run.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cartpend_ocp.config import Scenario, parse_scenario
from cartpend_ocp.rundir import DONE_MARK, LOG, SolveFn, read_summary, write_failure

TASK_FILE = ".task.pkl"
OUTPUT_FILE = ".worker-output.txt"
PID_FILE = ".worker.pid"
"""The worker's process id, in its staging directory while it runs (for operators and tests)."""
_WORKER = "from cartpend_ocp.isolate import worker_main; worker_main()"
_CHILD_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MPLBACKEND": "Agg"}


@dataclass(frozen=True)
class Task:
    """What a worker needs: the scenario (as a mapping), the solver and the run's extras."""

    scenario: dict[str, Any]
    solve_fn: SolveFn | None = None
    plots: bool = True
    extra: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def of(cls, scenario: Scenario, **kwargs: Any) -> Task:
        """A task for a resolved scenario."""
        return cls(scenario.to_dict(), **kwargs)


@dataclass
class IsolatedRun:
    """A worker process producing one run in ``stage``.

    Attributes
    ----------
    stage : the run's staging directory.
    timeout : wall-clock limit [s], or None.
    """

    stage: Path
    timeout: float | None = None
    process: subprocess.Popen | None = None
    started: float = 0.0
    timed_out: bool = False

    def start(self, task: Task | bytes, sys_path: list[str] | None = None) -> IsolatedRun:
        """Write the task (a :class:`Task`, or one pickled) and launch the worker.

        ``sys_path`` (default: this process's) is prepended in the worker before the task is
        unpickled, so a solver defined in a test or a script can be found.
        """
        blob = task if isinstance(task, bytes) else pickle.dumps(task)
        payload = {"sys_path": list(sys.path if sys_path is None else sys_path), "task": blob}
        (self.stage / TASK_FILE).write_bytes(pickle.dumps(payload))
        with (self.stage / OUTPUT_FILE).open("wb") as output:
            self.process = subprocess.Popen(
                [sys.executable, "-c", _WORKER, str(self.stage), str(os.getpid())],
                stdin=subprocess.DEVNULL,
                stdout=output,
                stderr=subprocess.STDOUT,
                start_new_session=True,
                env={**_CHILD_ENV, **os.environ},
            )
        (self.stage / PID_FILE).write_text(f"{self.process.pid}\n")
        self.started = time.monotonic()
        return self

    def poll(self) -> bool:
        """True once the worker has exited (killing it first if it overran its timeout)."""
        if self.process.poll() is not None:
            return True
        if self.timeout is not None and time.monotonic() - self.started > self.timeout:
            self.timed_out = True
            self.kill()
            return True
        return False

    def kill(self) -> None:
        """Kill the worker and anything it started; waits for it."""
        with contextlib.suppress(ProcessLookupError):
            os.killpg(self.process.pid, signal.SIGKILL)
        self.process.wait()

    def settle(self, scenario: Scenario | dict[str, Any]) -> dict[str, Any]:
        """Finish the staging directory after the worker exited; returns its summary.

        A worker that died, was killed or timed out before finishing leaves a ``failed``
        summary naming why; the worker's own output is appended to ``solve.log``.
        """
        self.process.wait()
        (self.stage / PID_FILE).unlink(missing_ok=True)
        summary = read_summary(self.stage)
        if not (self.stage / DONE_MARK).exists() or summary is None:
            _drop_partial(self.stage)
            summary = self._record_failure(scenario)
        _fold_output(self.stage)
        (self.stage / TASK_FILE).unlink(missing_ok=True)
        return summary

    def _record_failure(self, scenario: Scenario | dict[str, Any]) -> dict[str, Any]:
        kind, message = self._why()
        if isinstance(scenario, dict):
            scenario = parse_scenario(scenario)
        seconds = time.monotonic() - self.started
        return write_failure(self.stage, scenario, kind, message, seconds)

    def _why(self) -> tuple[str, str]:
        code = self.process.returncode
        if self.timed_out:
            return "timeout", f"timed out after {self.timeout:g} s and was killed"
        if code is not None and code < 0:
            name = signal.Signals(-code).name if -code in signal.valid_signals() else -code
            return "crash", f"the worker process was killed by signal {name}"
        last = _last_line(self.stage / OUTPUT_FILE)
        return "crash", f"the worker process exited with code {code} before finishing" + (
            f": {last}" if last else ""
        )


def run_isolated(
    stage: Path,
    scenario: dict[str, Any],
    task: Task | bytes,
    *,
    sys_path: list[str] | None = None,
    timeout: float | None = None,
    stop: Callable[[], bool] | None = None,
) -> dict[str, Any]:
    """Produce one run in ``stage`` in a worker process and wait for it; returns its summary.

    ``stop``, polled about once a second, kills the worker when it returns true.
    """
    run = IsolatedRun(stage, timeout).start(task, sys_path)
    try:
        _wait(run, stop)
    except BaseException:
        run.kill()
        raise
    return run.settle(scenario)


def _wait(run: IsolatedRun, stop: Callable[[], bool] | None) -> None:
    last = time.monotonic()
    while not run.poll():
        time.sleep(0.05)
        if stop is not None and time.monotonic() - last > 1.0:
            last = time.monotonic()
            if stop():
                run.kill()
                raise InterruptedError("the batch was stopped")


def _last_line(path: Path) -> str:
    try:
        lines = path.read_text(errors="replace").strip().splitlines()
    except OSError:
        return ""
    return lines[-1].strip() if lines else ""


def _drop_partial(stage: Path) -> None:
    """Remove what a worker that did not finish wrote: none of it can be trusted."""
    for path in stage.iterdir():
        if path.name in (TASK_FILE, OUTPUT_FILE):
            continue
        if path.is_dir():
            shutil.rmtree(path, ignore_errors=True)
        else:
            path.unlink(missing_ok=True)


def _fold_output(stage: Path) -> None:
    """Append the worker's stdout/stderr (if any) to ``solve.log`` and drop the file."""
    output = stage / OUTPUT_FILE
    text = output.read_text(errors="replace").strip() if output.exists() else ""
    if text:
        with (stage / LOG).open("a") as log:
            log.write(f"\n--- worker output (stdout and stderr) ---\n{text}\n")
    output.unlink(missing_ok=True)


# --- inside the worker ---------------------------------------------------------------------------
def worker_main() -> None:
    """Entry point of a worker process: ``STAGE PARENT_PID`` on the command line."""
    stage, parent = Path(sys.argv[1]), int(sys.argv[2])
    _exit_with_parent(parent)
    payload = pickle.loads((stage / TASK_FILE).read_bytes())
    sys.path[:0] = [p for p in payload["sys_path"] if p not in sys.path]
    task: Task = pickle.loads(payload["task"])
    from cartpend_ocp.rundir import produce_run

    scenario = parse_scenario(task.scenario)
    produce_run(scenario, stage, solve_fn=task.solve_fn, plots=task.plots, extra=task.extra)


def _exit_with_parent(parent: int, interval: float = 0.5) -> None:
    """Exit at once should the supervising process die (no orphaned solves)."""

    def watch() -> None:
        while True:
            if os.getppid() != parent:
                os._exit(70)
            time.sleep(interval)

    threading.Thread(target=watch, daemon=True, name="parent-watch").start()
