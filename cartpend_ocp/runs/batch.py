"""Batches: many runs, solved in worker processes, here or on a Dask cluster.

:func:`run_batch` skips the runs already complete in the output folder (same resolved
config), solves the others at most ``workers`` at a time in worker processes (see
:mod:`cartpend_ocp.runs.workers`), commits every run directory as it finishes, and writes
``summary.csv`` over all the batch's runs at the end, also when interrupted or ended early by an
error. One run's exception, crash, kill or timeout fails that run only, and is recorded in its
directory.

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

import csv
import io
import os
import select
import time
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cartpend_ocp.runs.plan import (
    BATCH_WARM_STARTS,
    CHAIN_LENGTH,
    RECYCLE,
    Chain,
    Outcome,
    Plan,
    Tasks,
    neighbour_chains,
    unwritable,
)
from cartpend_ocp.runs.rundir import (
    NotARunError,
    SolveFn,
    clean_stale,
    commit,
    discard,
    not_a_run,
    read_config,
    read_summary,
    stage_dir,
)
from cartpend_ocp.runs.workers import IsolatedRun, Worker
from cartpend_ocp.scenario.errors import ScenarioError
from cartpend_ocp.scenario.loading import parse_scenario
from cartpend_ocp.scenario.names import RESERVED, reserved, safe_name
from cartpend_ocp.scenario.schema import Scenario
from cartpend_ocp.scenario.sweep import BatchRun

SUMMARY_CSV = RESERVED[0]
"""The batch's summary table in its output folder (a name no run may take)."""
RESERVED_LINE = f"a run may not be named {SUMMARY_CSV}: the batch writes its summary table there"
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
    runs: Sequence[BatchRun | Scenario],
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

    Raises
    ------
    NotARunError
        Before anything is written, when ``out`` holds something other than a run directory
        where a run is to go, or a run takes the name of the summary table.
    """
    out = Path(out)
    runs = [r if isinstance(r, BatchRun) else BatchRun(safe_name(r.name), r) for r in runs]
    _check_places(runs, out)
    chained = _check_warm_start(warm_start, chain_length, solve_fn, reuse_workers)
    chains = neighbour_chains(runs, chain_length if chained else 1)
    client = _connect(scheduler) if scheduler else None  # before anything is written
    interrupted = False
    try:
        out.mkdir(parents=True, exist_ok=True)
        clean_stale(out)
        report = _Collector(on_outcome)
        todo = [run for run in runs if not report.known(_complete(run, out, retry_failed))]
        if on_start is not None:
            on_start(len(todo), len(runs) - len(todo))
        tasks = Tasks(solve_fn, plots, chained)
        places = workers or default_workers()
        interrupted = _execute(
            todo, chains, out, client, places, tasks, timeout, report, reuse_workers
        )
    finally:  # the table lists the runs complete in ``out``, whatever ended the batch
        if client is not None:
            client.close()
        table = write_summary_csv(runs, out) if out.is_dir() else out / SUMMARY_CSV
    return BatchResult(report.outcomes, table, len(runs), interrupted)


def _execute(
    todo: list[BatchRun],
    chains: Sequence[Sequence[BatchRun]],
    out: Path,
    client: Any,
    workers: int,
    tasks: Tasks,
    timeout: float | None,
    report: Callable[[Outcome], None],
    reuse: bool,
) -> bool:
    """Solve ``todo`` (here by ``chains``); True when interrupted (Ctrl-C or SIGTERM)."""
    try:
        if client is not None:
            from cartpend_ocp.runs.dask import run_on_dask

            run_on_dask(todo, out, client, tasks, timeout, report, reuse, chains)
        else:
            _run_local(todo, out, workers, tasks, timeout, report, reuse, chains)
    except KeyboardInterrupt:
        return True
    return False


# --- planning ------------------------------------------------------------------------------------
def _check_places(runs: Sequence[BatchRun], out: Path) -> None:
    """Refuse (:class:`NotARunError`) runs that would replace what is not a run.

    And runs that would take the name of the summary table.
    """
    problems = [f"{out / run.name}: {RESERVED_LINE}" for run in runs if reserved(run.name)]
    problems += [line for run in runs if (line := not_a_run(out / run.name)) is not None]
    if problems:
        raise NotARunError(problems)


def _check_warm_start(
    warm_start: str, chain_length: int, solve_fn: SolveFn | None, reuse: bool
) -> bool:
    """True when the runs are to be chained; ValueError for a combination that cannot be."""
    if warm_start not in BATCH_WARM_STARTS:
        raise ValueError(f"warm_start: one of {', '.join(BATCH_WARM_STARTS)}, got {warm_start!r}")
    if warm_start == "own":
        return False
    if chain_length < 1:
        raise ValueError(f"chain_length: must be at least 1, got {chain_length}")
    if solve_fn is not None or not reuse:
        raise ValueError("warm_start='neighbour' needs the default solver and reuse_workers")
    return chain_length > 1


def _complete(run: BatchRun, out: Path, retry_failed: bool) -> Outcome | None:
    """The run's outcome if ``out`` already holds it for the same resolved config."""
    path = out / run.name
    summary = read_summary(path)
    if summary is None or not _same_config(path, run.scenario):
        return None
    if retry_failed and summary.get("status") != "solved":
        return None
    return Outcome(run, path, summary, skipped=True)


def _same_config(run_dir: Path, scenario: Scenario) -> bool:
    """True when the run directory's ``config.yaml`` resolves to ``scenario``.

    Compared as mappings first, then as parsed scenarios, so that a run written before a change
    in how ``config.yaml`` is written (``box: null`` was) still counts as complete.
    """
    config = read_config(run_dir)
    if config is None:
        return False
    if config == scenario.to_dict():
        return True
    try:
        return parse_scenario(config) == scenario
    except ScenarioError:
        return False


class _Collector:
    def __init__(self, on_outcome: Callable[[Outcome], None] | None) -> None:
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


@dataclass
class _Slot:
    """One of the ``workers`` places: its worker process, its group, its chain, its job."""

    worker: Worker | None = None
    key: tuple | None = None
    chain: Chain | None = None
    job: tuple[BatchRun, IsolatedRun] | None = None

    @property
    def busy(self) -> bool:
        """Solving a run, or with runs of its chain still to start."""
        return self.job is not None or bool(self.chain and self.chain.runs)

    def begin(self, tasks: Tasks, out: Path, timeout: float | None, reuse: bool) -> None:
        """Start the next run of the chain on this slot's worker.

        A fresh worker if it has none or it is dead; one spent is replaced only between chains.
        """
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
    todo: list[BatchRun],
    out: Path,
    workers: int,
    tasks: Tasks,
    timeout: float | None,
    report: Callable[[Outcome], None],
    reuse: bool = True,
    chains: Sequence[Sequence[BatchRun]] | None = None,
) -> None:
    plan = Plan(todo, chains)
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


def _settle(run: BatchRun, job: IsolatedRun, out: Path) -> Outcome:
    """Commit a finished worker's run; a run that cannot be written fails alone."""
    try:
        summary = job.settle(run.scenario)
        return Outcome(run, commit(job.stage, out / run.name), summary)
    except OSError as err:  # a full disk, say: drop the partial run, go on with the batch
        return unwritable(run, job.stage, out, err)


def _connect(scheduler: str) -> Any:
    """A client of the Dask scheduler at ``scheduler`` (:func:`cartpend_ocp.runs.dask.connect`)."""
    import_distributed()
    from cartpend_ocp.runs.dask import connect

    return connect(scheduler)


def import_distributed() -> Any:
    """``dask.distributed``, or an ImportError saying how to install it."""
    try:
        import dask.distributed as distributed
    except ImportError as err:
        raise ImportError(
            "--scheduler needs Dask distributed: pip install 'cartpend-ocp[distributed]'"
        ) from err
    return distributed


# --- the summary table ---------------------------------------------------------------------------
def write_summary_csv(runs: Sequence[BatchRun], out: Path) -> Path:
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
    target = out / SUMMARY_CSV
    partial = out / f".{SUMMARY_CSV}.tmp-{os.getpid()}"
    partial.write_text(buffer.getvalue())
    partial.replace(target)
    return target


def _row(run: BatchRun, summary: dict[str, Any]) -> dict[str, Any]:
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
