"""Runs in worker processes: crashes, timeouts and stray output kept inside the run.

CasADi and Ipopt keep global state, and a solve can crash or stall; so a batch's runs are
solved by ``python`` worker processes (:class:`Worker`), never by the supervisor. A worker
produces runs one after another, each into its own staging directory
(:func:`cartpend_ocp.runs.rundir.produce_run`), so its imports and its solver cache
(:mod:`cartpend_ocp.nlp.solvers`) serve every later run of the same structure. It runs in its own
session (a Ctrl-C at the terminal reaches only the supervisor), its stdout and stderr go, run by
run, to a file folded into that run's ``solve.log`` (nothing interleaves on the terminal), and it
exits by itself when its parent dies. A run whose producer raises out of ``produce_run`` ends its
worker (its state can no longer be trusted). :class:`IsolatedRun` is one run on a worker (a
fresh one unless given); :meth:`IsolatedRun.settle` records a crash, a kill or a timeout in the
run, and the supervisor starts a fresh worker for the runs after it.

The supervisor sends each run as a length-prefixed pickle on the worker's stdin and waits for a
``done`` line on its stdout; the worker redirects its own file descriptors 0-2 away from both.

A task of a neighbour chain (:attr:`Task.chain`) is solved by
:func:`~cartpend_ocp.solve.chains.solve_in_chain`: from the
primal-dual point of the last run of the same chain this worker solved and verified, if any,
falling back to the scenario's own warm start and continuation. The point stays in the worker
process (a fresh worker, after a crash, starts its chain's next run from the scenario's own
start).
"""

from __future__ import annotations

import contextlib
import functools
import os
import pickle
import select
import shutil
import signal
import struct
import subprocess
import sys
import threading
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from cartpend_ocp.runs.rundir import (
    DONE_MARK,
    LOG,
    SolveFn,
    produce_run,
    read_summary,
    write_failure,
)
from cartpend_ocp.scenario.loading import parse_scenario
from cartpend_ocp.scenario.schema import Scenario
from cartpend_ocp.solve.chains import ChainMemory, solve_in_chain

OUTPUT_FILE = ".worker-output.txt"
PID_FILE = ".worker.pid"
"""The worker's process id, in a run's staging directory while it runs (for operators and
tests)."""
_WORKER = "from cartpend_ocp.runs.workers import worker_main; worker_main()"
_CHILD_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MPLBACKEND": "Agg"}
_HEADER = struct.Struct("!Q")
_DONE = b"done\n"
CLOSE_GRACE = 5.0
"""Seconds an idle worker is given to exit after its input is closed, before it is killed."""


@dataclass(frozen=True)
class Task:
    """What a worker needs: the scenario (as a mapping), the solver and the run's extras."""

    scenario: dict[str, Any]
    solve_fn: SolveFn | None = None
    plots: bool = True
    extra: dict[str, Any] = field(default_factory=dict)
    chain: str | None = None
    """The neighbour chain the run is part of (solved by :func:`solve_in_chain`; only with the
    default solver), or None."""

    @classmethod
    def of(cls, scenario: Scenario, **kwargs: Any) -> Task:
        """A task for a resolved scenario."""
        return cls(scenario.to_dict(), **kwargs)


@dataclass
class Worker:
    """A worker process that produces the runs sent to it, one at a time.

    Attributes
    ----------
    sys_path : prepended to the worker's ``sys.path`` before each task is unpickled (default:
        this process's), so a solver defined in a test or a script can be found.
    process : the worker process, once started.
    runs : runs sent to it so far.
    """

    sys_path: list[str] | None = None
    process: subprocess.Popen | None = None
    runs: int = 0
    _replies: bytes = field(default=b"", repr=False)

    def start(self) -> Worker:
        """Launch the worker process."""
        self.process = subprocess.Popen(
            [sys.executable, "-c", _WORKER, str(os.getpid())],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
            env={**_CHILD_ENV, **os.environ},
        )
        os.set_blocking(self.process.stdout.fileno(), False)
        return self

    @property
    def alive(self) -> bool:
        """True while the worker process runs."""
        return self.process is not None and self.process.poll() is None

    def send(self, stage: Path, task: bytes) -> None:
        """Have the worker produce the pickled :class:`Task` ``task`` into ``stage``."""
        path = list(sys.path if self.sys_path is None else self.sys_path)
        payload = pickle.dumps({"stage": str(stage), "sys_path": path, "task": task})
        self.runs += 1
        self.process.stdin.write(_HEADER.pack(len(payload)) + payload)
        self.process.stdin.flush()

    def reply(self) -> bool | None:
        """True once the run sent last is done, False if the worker exited first, else None."""
        exited = self.process.poll() is not None  # before reading: then every reply is in
        with contextlib.suppress(BlockingIOError):
            self._replies += os.read(self.process.stdout.fileno(), 4096)
        if _DONE in self._replies:
            self._replies = self._replies.replace(_DONE, b"", 1)
            return True
        return False if exited else None

    def close(self, grace: float = CLOSE_GRACE) -> None:
        """Let an idle worker finish (it clears its solver cache); killed after ``grace`` s."""
        with contextlib.suppress(OSError):
            self.process.stdin.close()
        try:
            self.process.wait(grace)
        except subprocess.TimeoutExpired:
            self.kill()
        self._close_pipes()

    def kill(self) -> None:
        """Kill the worker and anything it started; waits for it."""
        if self.process is None:
            return
        if self.process.returncode is None:  # a reaped process's id may be someone else's
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.process.pid, signal.SIGKILL)
        self.process.wait()
        self._close_pipes()

    def _close_pipes(self) -> None:
        for pipe in (self.process.stdin, self.process.stdout):
            with contextlib.suppress(OSError):
                pipe.close()


@dataclass
class IsolatedRun:
    """One run produced in ``stage`` by a worker process.

    Attributes
    ----------
    stage : the run's staging directory.
    timeout : wall-clock limit [s], or None.
    worker : the worker producing it.
    done : the worker reported the run finished (it lives on for the next run).
    """

    stage: Path
    timeout: float | None = None
    worker: Worker | None = None
    started: float = 0.0
    timed_out: bool = False
    done: bool = False

    def start(
        self,
        task: Task | bytes,
        sys_path: list[str] | None = None,
        *,
        worker: Worker | None = None,
    ) -> IsolatedRun:
        """Send the task (a :class:`Task`, or one pickled) to ``worker``.

        Without ``worker`` a fresh one is started for this run alone (``sys_path`` as
        :attr:`Worker.sys_path`), and exits after it.
        """
        blob = task if isinstance(task, bytes) else pickle.dumps(task)
        alone = worker is None
        self.worker = Worker(sys_path).start() if alone else worker
        (self.stage / PID_FILE).write_text(f"{self.worker.process.pid}\n")
        self.started = time.monotonic()
        with contextlib.suppress(BrokenPipeError):  # a worker gone already: settle says so
            self.worker.send(self.stage, blob)
            if alone:
                self.worker.process.stdin.close()
        return self

    @property
    def process(self) -> subprocess.Popen | None:
        """The worker process."""
        return self.worker.process if self.worker else None

    def poll(self) -> bool:
        """True once the run is done or its worker has exited (killed first on a timeout)."""
        reply = self.worker.reply()
        if reply is not None:
            self.done = reply
            return True
        if self.timeout is not None and time.monotonic() - self.started > self.timeout:
            self.timed_out = True
            self.kill()
            return True
        return False

    def kill(self) -> None:
        """Kill the worker and anything it started; waits for it."""
        if self.worker is not None:
            self.worker.kill()

    def settle(self, scenario: Scenario | dict[str, Any]) -> dict[str, Any]:
        """Finish the staging directory after the run ended; returns its summary.

        A worker that died, was killed or timed out before finishing leaves a ``failed``
        summary naming why; the worker's output during the run is appended to ``solve.log``.
        """
        if not self.done:
            self.process.wait()
        (self.stage / PID_FILE).unlink(missing_ok=True)
        summary = read_summary(self.stage)
        if not self.done or not (self.stage / DONE_MARK).exists() or summary is None:
            _drop_partial(self.stage)
            summary = self._record_failure(scenario)
        _fold_output(self.stage)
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


class WorkerPool:
    """Idle worker processes of this process, each lent to one caller at a time.

    A Dask worker keeps one (:func:`cartpend_ocp.runs.batch.remote_chain`): its runs then share a
    worker process's imports and built solvers as a local batch's do, and a Dask worker with
    several threads gets a worker process per thread. A worker is lent again only while it
    lives and has produced fewer than ``recycle`` runs.
    """

    def __init__(self, recycle: int) -> None:
        self.recycle = recycle
        self._idle: list[Worker] = []
        self._lock = threading.Lock()

    def take(self, sys_path: list[str] | None) -> Worker:
        """An idle live worker (its ``sys_path`` set), else a fresh one."""
        with self._lock:
            while self._idle:
                worker = self._idle.pop()
                if worker.alive:
                    worker.sys_path = sys_path
                    return worker
                worker.kill()
        return Worker(sys_path).start()

    def give(self, worker: Worker) -> None:
        """Take back a worker whose run finished; a spent or dead one is closed."""
        if not worker.alive or worker.runs >= self.recycle:
            worker.close()
            return
        with self._lock:
            self._idle.append(worker)

    def close(self) -> None:
        """Close every idle worker."""
        with self._lock:
            idle, self._idle = self._idle, []
        for worker in idle:
            worker.close()


def run_isolated(
    stage: Path,
    scenario: dict[str, Any],
    task: Task | bytes,
    *,
    sys_path: list[str] | None = None,
    timeout: float | None = None,
    stop: Callable[[], bool] | None = None,
    worker: Worker | None = None,
) -> dict[str, Any]:
    """Produce one run in ``stage`` in a worker process and wait for it; its summary.

    The worker is ``worker`` (left to the caller, alive unless the run crashed, was killed or
    timed out), or a fresh one for this run alone. ``stop``, polled about once a second, kills
    the worker when it returns true.
    """
    run = IsolatedRun(stage, timeout).start(task, sys_path, worker=worker)
    try:
        _wait(run, stop)
    except BaseException:
        run.kill()
        raise
    summary = run.settle(scenario)
    if worker is None:
        run.worker.close()
    return summary


def _wait(run: IsolatedRun, stop: Callable[[], bool] | None) -> None:
    last = time.monotonic()
    while not run.poll():
        select.select([run.process.stdout], [], [], 0.05)  # wakes at the worker's reply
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
        if path.name == OUTPUT_FILE:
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
    """Entry point of a worker process: ``PARENT_PID`` on the command line, tasks on stdin."""
    _exit_with_parent(int(sys.argv[1]))
    tasks, replies = os.fdopen(os.dup(0), "rb"), os.dup(1)
    quiet = os.open(os.devnull, os.O_RDWR)
    for fd in (0, 1, 2):
        os.dup2(quiet, fd)
    memory = ChainMemory()  # the neighbour chain this process is on
    try:
        while (payload := _next_task(tasks)) is not None:
            _produce(payload, quiet, memory)
            os.write(replies, _DONE)
    finally:
        _clear_solvers()


def _next_task(tasks: IO[bytes]) -> dict[str, Any] | None:
    """The next task sent by the supervisor, or None once it closed the pipe."""
    header = tasks.read(_HEADER.size)
    if len(header) < _HEADER.size:
        return None
    (size,) = _HEADER.unpack(header)
    return pickle.loads(tasks.read(size))


def _produce(payload: dict[str, Any], quiet: int, memory: ChainMemory) -> None:
    """Produce one run with stdout and stderr in its output file; exit if it raises."""
    stage = Path(payload["stage"])
    output = os.open(stage / OUTPUT_FILE, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
    _redirect(output)
    try:
        sys.path[:0] = [p for p in payload["sys_path"] if p not in sys.path]
        task: Task = pickle.loads(payload["task"])
        scenario = parse_scenario(task.scenario)
        solve_fn = task.solve_fn
        if task.chain is not None:
            solve_fn = functools.partial(
                solve_in_chain, chain=task.chain, memory=memory, notes=task.extra
            )
        produce_run(scenario, stage, solve_fn=solve_fn, plots=task.plots, extra=task.extra)
    except BaseException as err:  # the run is unfinished and this process suspect: end it
        traceback.print_exc()
        sys.stderr.flush()
        code = err.code if isinstance(err, SystemExit) else 1
        os._exit(code if isinstance(code, int) else 1)
    _redirect(quiet)
    os.close(output)


def _redirect(fd: int) -> None:
    """Point stdout and stderr (Python's and the C library's) at ``fd``."""
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    os.dup2(fd, 1)
    os.dup2(fd, 2)


def _clear_solvers() -> None:
    """Forget the built solvers (removes their Ipopt log files) before exiting."""
    solvers = sys.modules.get("cartpend_ocp.nlp.solvers")
    if solvers is not None:
        solvers.shared_cache().clear()


def _exit_with_parent(parent: int, interval: float = 0.5) -> None:
    """Exit at once should the supervising process die (no orphaned solves)."""

    def watch() -> None:
        while True:
            if os.getppid() != parent:
                os._exit(70)
            time.sleep(interval)

    threading.Thread(target=watch, daemon=True, name="parent-watch").start()
