"""Batches: many runs, solved in worker processes, here or on a Dask cluster.

:func:`run_batch` skips the runs already complete in the output folder (same resolved
config), solves the others at most ``workers`` at a time in worker processes (see
:mod:`cartpend_ocp.runs.workers`), commits every run directory as it finishes, and writes
``summary.csv`` over all the batch's runs at the end, also when interrupted. One run's
exception, crash, kill or timeout fails that run only, and is recorded in its directory.

Here, the runs are grouped by :func:`structure_key` and a worker process solves the runs of
its group one after another, so its imports and its built solver (the per-process cache of
:mod:`cartpend_ocp.nlp.solvers`) serve them all; a free worker joins the group with the fewest
workers on it, so a large group is shared by every worker. A worker that crashes, is killed or
overruns the timeout fails its run alone and is replaced by a fresh one for the rest.
With ``scheduler`` the same runs go to a Dask distributed cluster instead, one task per run
(per neighbour chain, below), submitted group by group; each Dask worker produces its tasks in
worker processes of its own, reused task after task (one per Dask thread) unless
``reuse_workers`` is False.

With ``warm_start="neighbour"`` (opt-in) each structure group is cut, in sweep order, into
neighbour chains of ``chain_length`` consecutive runs (:func:`neighbour_chains`: fixed by the
sweep alone, whatever the number of workers); one worker solves a chain's runs in order, each
from the primal-dual point of the chain's last run it solved and verified
(:func:`cartpend_ocp.runs.workers.solve_in_chain`), the first of a chain from its own warm start.
So the results do not depend on ``workers``; they may differ, within the solver's tolerance
(or, on a non-convex problem, by landing in another local optimum), from the same run solved
alone. A run's ``summary.json`` says which start was used (``warm_start`` and ``attempts``;
the run block's ``chain``). A run resumed or retried is solved with the chain's runs still to
do: a run whose predecessors are already complete has no neighbour and starts from its own
warm start. On Dask a chain is one task, its runs produced in order by one worker process and
committed when the whole chain is back (an interrupted batch redoes the chains in flight).
"""

from __future__ import annotations

import atexit
import csv
import io
import json
import os
import pickle
import secrets
import select
import shutil
import sys
import tempfile
import time
from collections import Counter, deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cartpend_ocp.scenario.schema import Scenario
from cartpend_ocp.runs.workers import IsolatedRun, Task, Worker, WorkerPool, run_isolated
from cartpend_ocp.runs.rundir import (
    SolveFn,
    clean_stale,
    commit,
    discard,
    failure_summary,
    pack,
    read_config,
    read_summary,
    stage_dir,
    unpack,
    write_failure,
)
from cartpend_ocp.scenario.names import safe_name
from cartpend_ocp.scenario.sweep import Run

CSV_FIGURES = (
    "status",
    "final_time",
    "objective",
    "max_abs_force",
    "min_clearance",
    "warm_start",
    "iterations",
    "solve_seconds",
)
"""Columns of ``summary.csv`` from each run's ``summary.json``, after the name and swept keys;
then ``seconds`` (the run's wall time) and ``message``."""


WARM_STARTS = ("own", "neighbour")
"""``run_batch(warm_start=...)``: each run from its scenario's own warm start, or chained."""
CHAIN_LENGTH = 10
"""Runs per neighbour chain (the first of each starts cold): long enough that cold starts are
few, short enough that a sweep of a few dozen runs still keeps every worker busy."""

CONNECT_TIMEOUT = "10s"
"""How long to try reaching a Dask scheduler."""


@dataclass(frozen=True)
class Outcome:
    """A run of the batch, finished now or found complete (``skipped``)."""

    run: Run
    path: Path
    summary: dict[str, Any] = field(repr=False)
    skipped: bool = False

    @property
    def status(self) -> str:
        """The run's status (``solved``, ``infeasible``, ``max_iter``, ``failed``)."""
        return str(self.summary.get("status", "failed"))


@dataclass
class BatchResult:
    """Every outcome of the batch, the summary table, and whether it was interrupted."""

    outcomes: list[Outcome]
    summary_csv: Path
    total: int
    interrupted: bool = False

    @property
    def all_solved(self) -> bool:
        """True when every run of the batch is complete and solved."""
        done = len(self.outcomes) == self.total
        return done and all(o.status == "solved" for o in self.outcomes)

    def count(self, status: str) -> int:
        """How many outcomes have ``status``."""
        return sum(o.status == status for o in self.outcomes)


def default_workers() -> int:
    """The cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def run_batch(
    runs: Sequence[Run | Scenario],
    out: str | Path,
    workers: int | None = None,
    *,
    solve_fn: SolveFn | None = None,
    timeout: float | None = None,
    plots: bool = True,
    retry_failed: bool = False,
    scheduler: str | None = None,
    reuse_workers: bool = True,
    warm_start: str = "own",
    chain_length: int = CHAIN_LENGTH,
    on_start: Callable[[int, int], None] | None = None,
    on_outcome: Callable[[Outcome], None] | None = None,
) -> BatchResult:
    """Solve every run not yet complete in ``out``; write ``out/summary.csv``.

    Parameters
    ----------
    runs : the runs (or bare scenarios, named after themselves); names must be unique.
    out : the output folder; run ``r`` goes to ``out/<r.name>``.
    workers : runs solved at once (default: the machine's cores); ignored with ``scheduler``.
    solve_fn : the solver, a picklable module-level function (default
        :func:`cartpend_ocp.solve.single.solve_scenario`).
    timeout : wall-clock limit of one run [s]; an overrun is killed and recorded as failed.
    plots : draw each run's ``plots/``.
    retry_failed : solve again the complete runs that did not end ``solved``.
    scheduler : address of a Dask scheduler (``tcp://host:port``) to run on instead.
    reuse_workers : let a worker process solve run after run, grouped by
        :func:`structure_key`, reusing its imports and built solvers; False: a fresh
        process per run. Either way a run's crash, kill or timeout fails that run only.
    warm_start : ``"own"``: every run from its scenario's own warm start; ``"neighbour"``:
        runs chained (module docstring), each from the last solved run of its chain; needs
        the default solver and ``reuse_workers``.
    chain_length : runs per neighbour chain.
    on_start : called once planned, with the number of runs to solve and already complete.
    on_outcome : called with each outcome (the skipped ones first) as it is known.
    """
    out = Path(out)
    runs = [r if isinstance(r, Run) else Run(safe_name(r.name), r) for r in runs]
    chained = _check_warm_start(warm_start, chain_length, solve_fn, reuse_workers)
    chains = neighbour_chains(runs, chain_length if chained else 1)
    client = connect(scheduler) if scheduler else None  # before anything is written
    try:
        out.mkdir(parents=True, exist_ok=True)
        clean_stale(out)
        report = _Collector(on_outcome)
        todo = [run for run in runs if not report.known(_complete(run, out, retry_failed))]
        if on_start is not None:
            on_start(len(todo), len(runs) - len(todo))
        tasks = _Tasks(solve_fn, plots, chained)
        places = workers or default_workers()
        interrupted = _execute(
            todo, chains, out, client, places, tasks, timeout, report, reuse_workers
        )
    finally:
        if client is not None:
            client.close()
    table = write_summary_csv(runs, out)
    return BatchResult(report.outcomes, table, len(runs), interrupted)


def _execute(todo, chains, out, client, workers, tasks, timeout, report, reuse) -> bool:
    """Solve ``todo`` (here by ``chains``); True when interrupted (Ctrl-C or SIGTERM)."""
    try:
        if client is not None:
            _run_dask(todo, out, client, tasks, timeout, report, reuse, chains)
        else:
            _run_local(todo, out, workers, tasks, timeout, report, reuse, chains)
    except KeyboardInterrupt:
        return True
    return False


# --- planning ------------------------------------------------------------------------------------
def _check_warm_start(warm_start, chain_length, solve_fn, reuse) -> bool:
    """True when the runs are to be chained; ValueError for a combination that cannot be."""
    if warm_start not in WARM_STARTS:
        raise ValueError(f"warm_start: one of {', '.join(WARM_STARTS)}, got {warm_start!r}")
    if warm_start == "own":
        return False
    if chain_length < 1:
        raise ValueError(f"chain_length: must be at least 1, got {chain_length}")
    if solve_fn is not None or not reuse:
        raise ValueError("warm_start='neighbour' needs the default solver and reuse_workers")
    return chain_length > 1


def neighbour_chains(runs: Sequence[Run], length: int) -> list[list[Run]]:
    """The runs cut into chains: each :func:`structure_key` group, in the order of ``runs``,
    into consecutive pieces of ``length`` runs (the last may be shorter); groups in order of
    their first run. Fixed by ``runs`` alone."""
    groups: dict[tuple, list[Run]] = {}
    for run in runs:
        groups.setdefault(structure_key(run.scenario), []).append(run)
    return [
        group[start : start + length]
        for group in groups.values()
        for start in range(0, len(group), length)
    ]


def _complete(run: Run, out: Path, retry_failed: bool) -> Outcome | None:
    """The run's outcome if ``out`` already holds it for the same resolved config."""
    path = out / run.name
    summary = read_summary(path)
    if summary is None or read_config(path) != run.scenario.to_dict():
        return None
    if retry_failed and summary.get("status") != "solved":
        return None
    return Outcome(run, path, summary, skipped=True)


class _Collector:
    def __init__(self, on_outcome: Callable[[Outcome], None] | None):
        self.outcomes: list[Outcome] = []
        self.on_outcome = on_outcome

    def known(self, outcome: Outcome | None) -> bool:
        if outcome is not None:
            self(outcome)
        return outcome is not None

    def __call__(self, outcome: Outcome) -> None:
        self.outcomes.append(outcome)
        if self.on_outcome is not None:
            self.on_outcome(outcome)


@dataclass(frozen=True)
class _Tasks:
    solve_fn: SolveFn | None
    plots: bool
    chained: bool = False

    def __call__(self, run: Run, chain: _Chain | None = None) -> Task:
        extra: dict[str, Any] = {
            "sweep": run.swept,
            "source": str(run.source) if run.source else None,
        }
        if not (self.chained and chain is not None):
            return Task.of(run.scenario, solve_fn=self.solve_fn, plots=self.plots, extra=extra)
        position = chain.members.index(run.name)
        extra["chain"] = {"id": chain.name, "position": position, "neighbour": None}
        return Task.of(run.scenario, plots=self.plots, extra=extra, chain=chain.name)


# --- here, worker processes reused per structure -------------------------------------------------
RECYCLE = 200
"""Runs one worker process produces before it is replaced by a fresh one (bounds whatever a
long-lived process might accumulate)."""


def structure_key(scenario: Scenario) -> tuple:
    """What two runs must share for one built solver to serve both.

    The NLP's :class:`~cartpend_ocp.nlp.transcription.Structure` (mesh, degree, collocation,
    obstacle kinds, box form, friction or none), JIT and the solver settings; everything else
    a run changes is a parameter or a bound of the same NLP.
    """
    from cartpend_ocp.nlp.transcription import Structure

    solver = json.dumps(scenario.to_dict()["solver"], sort_keys=True, default=str)
    return (Structure.of(scenario), scenario.ocp.jit, solver)


@dataclass
class _Chain:
    """Runs one worker solves in order: a neighbour chain, or a single run.

    ``name`` is the chain's first run in the sweep (its id); ``members`` the names of every
    run of the chain, complete ones too (positions); ``runs`` those still to start."""

    name: str
    members: list[str]
    runs: deque[Run]
    started: bool = False


class _Plan:
    """The chains not yet started, grouped by :func:`structure_key`, each group in order.

    ``runs`` are the runs to solve; ``chains`` (default: each run alone) cut them into
    chains, as :func:`neighbour_chains` (a chain's runs may be only part of it: the others
    complete), in sweep order."""

    def __init__(self, runs: Sequence[Run], chains: Sequence[Sequence[Run]] | None = None):
        todo = {run.name for run in runs}
        self.groups: dict[tuple, deque[_Chain]] = {}
        for chain in chains if chains is not None else [[run] for run in runs]:
            left = deque(run for run in chain if run.name in todo)
            if left:
                key = structure_key(chain[0].scenario)
                members = [run.name for run in chain]
                self.groups.setdefault(key, deque()).append(_Chain(members[0], members, left))

    def __bool__(self) -> bool:
        return bool(self.groups)

    def take(self, key: tuple | None, attended: Counter) -> tuple[tuple, _Chain]:
        """The next chain for a worker last on group ``key``: that group's while it lasts,
        else one of the group with the fewest workers on it (the larger on a tie)."""
        if key not in self.groups:
            key = min(self.groups, key=lambda k: (attended[k], -len(self.groups[k])))
        group = self.groups[key]
        chain = group.popleft()
        if not group:
            del self.groups[key]
        return key, chain


@dataclass
class _Slot:
    """One of the ``workers`` places: its worker process, its group, its chain, its job."""

    worker: Worker | None = None
    key: tuple | None = None
    chain: _Chain | None = None
    job: tuple[Run, IsolatedRun] | None = None

    @property
    def busy(self) -> bool:
        """Solving a run, or with runs of its chain still to start."""
        return self.job is not None or bool(self.chain and self.chain.runs)

    def begin(self, tasks: _Tasks, out: Path, timeout, reuse: bool) -> None:
        """Start the next run of the chain on this slot's worker (a fresh one if it has none
        or it is dead; one spent is replaced only between chains)."""
        fresh_chain, self.chain.started = not self.chain.started, True
        spent = self.worker is not None and self.worker.runs >= RECYCLE
        if self.worker is not None and (not self.worker.alive or (spent and fresh_chain)):
            self.worker.close()
            self.worker = None
        if reuse and self.worker is None:
            self.worker = Worker().start()
        run = self.chain.runs.popleft()
        job = IsolatedRun(stage_dir(out, run.name), timeout)
        self.job = (run, job)  # before starting: an interrupt discards it
        job.start(tasks(run, self.chain), worker=self.worker)

    def finish(self, out: Path) -> Outcome | None:
        """The running job's outcome once it ended; a worker that did not survive is dropped."""
        run, job = self.job
        if not job.poll():
            return None
        outcome = _settle(run, job, out)
        if self.worker is None or not job.done:  # a worker of this run alone, or dead
            job.worker.close()
            self.worker = None  # the next run gets a fresh one
        self.job = None
        return outcome

    def stop(self, graceful: bool) -> None:
        """Close the idle worker (``graceful``), or kill it and drop the running job's stage."""
        if self.job is not None:
            self.job[1].kill()
            discard(self.job[1].stage)
            self.job = None
        elif self.worker is not None and graceful:
            self.worker.close()
        if self.worker is not None:
            self.worker.kill()  # gone already after a graceful close: only its pipes closed
        self.worker = None


def _run_local(
    todo: list[Run],
    out: Path,
    workers: int,
    tasks: _Tasks,
    timeout: float | None,
    report,
    reuse: bool = True,
    chains: Sequence[Sequence[Run]] | None = None,
) -> None:
    plan = _Plan(todo, chains)
    slots = [_Slot() for _ in range(min(workers, len(todo)))]
    graceful = False
    try:
        while plan or any(slot.busy for slot in slots):
            for slot in slots:
                if slot.job is None and not slot.busy and plan:
                    attended = Counter(s.key for s in slots if s.busy)
                    slot.key, slot.chain = plan.take(slot.key, attended)
                if slot.job is None and slot.busy:
                    slot.begin(tasks, out, timeout, reuse)
            finished = False
            for slot in slots:
                if slot.job is not None and (outcome := slot.finish(out)) is not None:
                    report(outcome)
                    finished = True
            if not finished:  # a freed slot starts its next run before anything waits
                _await_reply([slot.job[1] for slot in slots if slot.job is not None])
        graceful = True
    finally:
        for slot in slots:
            slot.stop(graceful)


POLL = 0.02
"""Longest wait [s] between two looks at the running jobs (timeouts, dead workers)."""


def _await_reply(jobs: list[IsolatedRun]) -> None:
    """Wait until a job's worker writes (a reply, or its end: EOF), at most :data:`POLL` s."""
    if not jobs:
        return
    pipes = [job.process.stdout for job in jobs if job.process and not job.process.stdout.closed]
    if pipes:
        select.select(pipes, [], [], POLL)
    else:
        time.sleep(POLL)


def _settle(run: Run, job: IsolatedRun, out: Path) -> Outcome:
    """Commit a finished worker's run; a run that cannot be written fails alone."""
    try:
        summary = job.settle(run.scenario)
        return Outcome(run, commit(job.stage, out / run.name), summary)
    except OSError as err:  # a full disk, say: drop the partial run, go on with the batch
        return _unwritable(run, job.stage, out, err)


def _unwritable(run: Run, stage: Path, out: Path, err: OSError) -> Outcome:
    """A run whose directory cannot be written: its stage dropped, failed in memory alone."""
    discard(stage)
    message = f"the run could not be written: {err.strerror or err}"
    return Outcome(run, out / run.name, failure_summary(run.scenario, run.name, message))


# --- on a Dask cluster ---------------------------------------------------------------------------
class SchedulerError(RuntimeError):
    """The Dask scheduler cannot be reached."""


def connect(address: str, timeout: str | None = None) -> Any:
    """A Dask client of the scheduler at ``address``; raises :class:`SchedulerError`."""
    distributed = import_distributed()
    try:
        wait = timeout or CONNECT_TIMEOUT
        return distributed.Client(address, timeout=wait, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as err:
        raise SchedulerError(f"--scheduler {address}: cannot connect ({err})") from None


def _run_dask(todo: list[Run], out: Path, client: Any, tasks: _Tasks, timeout, report, reuse,
              chains: Sequence[Sequence[Run]] | None = None) -> None:  # fmt: skip
    distributed = import_distributed()
    stop = f"cartpend-ocp-stop-{secrets.token_hex(4)}"
    plan = _Plan(todo, chains)  # group by group, each chain (a lone run: a chain of one) a task
    futures = {
        _submit(client, chain, tasks, timeout, stop, reuse): list(chain.runs)
        for group in plan.groups.values()
        for chain in group
    }
    try:
        for future in distributed.as_completed(list(futures), loop=client.loop):
            for outcome in _receive(futures[future], future, out):
                report(outcome)
    except BaseException:
        distributed.Event(stop, client=client).set()
        client.cancel(list(futures))
        raise


def import_distributed() -> Any:
    """``dask.distributed``, or an ImportError saying how to install it."""
    try:
        import dask.distributed as distributed
    except ImportError as err:
        raise ImportError(
            "--scheduler needs Dask distributed: pip install 'cartpend-ocp[distributed]'"
        ) from err
    return distributed


def _submit(client: Any, chain: _Chain, tasks: _Tasks, timeout, stop: str, reuse: bool) -> Any:
    items = [(run.scenario.to_dict(), pickle.dumps(tasks(run, chain))) for run in chain.runs]
    key = f"cartpend-ocp-{chain.runs[0].name}-{secrets.token_hex(4)}"
    args = (items, list(sys.path), timeout, stop, reuse)
    return client.submit(remote_chain, *args, key=key, pure=False, retries=0)


REMOTE_WORKERS = WorkerPool(RECYCLE)
"""In a Dask worker process: the worker processes its runs are produced in, reused."""
atexit.register(REMOTE_WORKERS.close)


def remote_chain(
    items: list[tuple[dict[str, Any], bytes]],
    sys_path: list[str],
    timeout: float | None,
    stop: str | None = None,
    reuse: bool = True,
) -> list[dict[str, bytes]]:
    """On a Dask worker: produce runs ``(scenario, pickled task)`` in order in a worker process;
    returns their files (:func:`pack`), in the same order.

    With ``reuse`` the worker process is one of :data:`REMOTE_WORKERS`, kept for the whole
    chain (its runs after the first start from the last one it solved) and then for this
    Dask worker's later tasks; after a crash a fresh one takes the rest. Else each run has a
    fresh worker process of its own. ``timeout`` [s] limits each run.
    """
    check = _stop_flag(stop)
    worker, packed = None, []
    try:
        for scenario, task in items:
            if reuse and (worker is None or not worker.alive):
                if worker is not None:
                    REMOTE_WORKERS.give(worker)  # closes a dead one
                worker = REMOTE_WORKERS.take(sys_path)
            packed.append(_remote_run(scenario, task, sys_path, timeout, check, worker))
    finally:
        if worker is not None:
            REMOTE_WORKERS.give(worker)
    return packed


def _remote_run(scenario, task, sys_path, timeout, stop, worker) -> dict[str, bytes]:
    stage = Path(tempfile.mkdtemp(prefix="cartpend-ocp-run-"))
    try:
        run_isolated(
            stage, scenario, task, sys_path=sys_path, timeout=timeout, stop=stop, worker=worker
        )
        return pack(stage)
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def _stop_flag(name: str | None) -> Callable[[], bool] | None:
    if name is None:
        return None
    from dask.distributed import Event

    event = Event(name)
    return event.is_set


def _receive(runs: list[Run], future: Any, out: Path) -> list[Outcome]:
    """Commit a finished future's runs; a lost or failed task is recorded as failed in each."""
    try:
        packed = future.result()
    except Exception as err:  # the task itself failed (worker lost, cancelled...)
        message = f"the Dask task failed: {type(err).__name__}: {err}"
        return [_failed_remotely(run, out, message) for run in runs]
    outcomes = []
    for run, files in zip(runs, packed, strict=True):
        stage = stage_dir(out, run.name)
        try:
            unpack(files, stage)
            summary = read_summary(stage) or {}
            outcomes.append(Outcome(run, commit(stage, out / run.name), summary))
        except OSError as err:  # a full disk, say: that run fails, the others are kept
            outcomes.append(_unwritable(run, stage, out, err))
    return outcomes


def _failed_remotely(run: Run, out: Path, message: str) -> Outcome:
    stage = stage_dir(out, run.name)
    summary = write_failure(stage, run.scenario, "dask", message, 0.0)
    return Outcome(run, commit(stage, out / run.name), summary)


# --- the summary table ---------------------------------------------------------------------------
def write_summary_csv(runs: Sequence[Run], out: Path) -> Path:
    """Write ``out/summary.csv``: one row per run of ``runs`` complete in ``out``."""
    swept = list(dict.fromkeys(key for run in runs for key in run.swept))
    columns = ["name", *swept, *CSV_FIGURES, "seconds", "message"]
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, columns, extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    for run in runs:
        summary = read_summary(out / run.name)
        if summary is not None:
            writer.writerow(_row(run, summary))
    target = out / "summary.csv"
    partial = out / f".summary.csv.tmp-{os.getpid()}"
    partial.write_text(buffer.getvalue())
    partial.replace(target)
    return target


def _row(run: Run, summary: dict[str, Any]) -> dict[str, Any]:
    row: dict[str, Any] = {"name": run.name}
    row.update({key: _cell(value) for key, value in run.swept.items()})
    row.update({key: _cell(summary.get(key)) for key in CSV_FIGURES})
    block = summary.get("run") or {}
    row["seconds"] = _cell(block.get("seconds"))
    row["message"] = (block.get("error") or {}).get("message") or summary.get("message", "")
    return row


def _cell(value: Any) -> Any:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, list | dict):
        return str(value)
    return value
