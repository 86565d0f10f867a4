"""Batches on a Dask distributed cluster: the same runs, the same run directories.

Each neighbour chain (a lone run is a chain of one) is one Dask task, submitted group by group.
A Dask worker produces its tasks in worker processes of its own
(:mod:`cartpend_ocp.runs.workers`), reused task after task (one per Dask thread) unless
``reuse_workers`` is False: the pool lives in a Dask worker plugin
(:class:`WorkerProcesses`), set up on each worker when a batch connects and closed with it.
"""

from __future__ import annotations

import pickle
import secrets
import shutil
import sys
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import distributed

from cartpend_ocp.runs.plan import RECYCLE, Chain, Outcome, Plan, SchedulerError, Tasks, unwritable
from cartpend_ocp.runs.rundir import commit, pack, read_summary, stage_dir, unpack, write_failure
from cartpend_ocp.runs.workers import Worker, WorkerPool, run_isolated
from cartpend_ocp.scenario.sweep import BatchRun

CONNECT_TIMEOUT = "10s"
"""How long to try reaching a Dask scheduler."""


# --- on a Dask cluster ---------------------------------------------------------------------------


def connect(address: str, timeout: str | None = None) -> Any:
    """A Dask client of the scheduler at ``address``; raises :class:`SchedulerError`."""
    try:
        wait = timeout or CONNECT_TIMEOUT
        return distributed.Client(address, timeout=wait, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as err:
        raise SchedulerError(f"--scheduler {address}: cannot connect ({err})") from None


def run_on_dask(
    todo: list[BatchRun],
    out: Path,
    client: Any,
    tasks: Tasks,
    timeout: float | None,
    report: Callable[[Outcome], None],
    reuse: bool,
    chains: Sequence[Sequence[BatchRun]] | None = None,
) -> None:
    """Produce ``todo`` on the cluster of ``client``.

    Committing each chain's runs under ``out`` as it comes back; an interrupt cancels what is in
    flight.
    """
    client.register_plugin(WorkerProcesses())
    stop = f"cartpend-ocp-stop-{secrets.token_hex(4)}"
    plan = Plan(todo, chains)  # group by group, each chain (a lone run: a chain of one) a task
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


def _submit(
    client: Any, chain: Chain, tasks: Tasks, timeout: float | None, stop: str, reuse: bool
) -> Any:
    items = [(run.scenario.to_dict(), pickle.dumps(tasks(run, chain))) for run in chain.runs]
    key = f"cartpend-ocp-{chain.runs[0].name}-{secrets.token_hex(4)}"
    args = (items, list(sys.path), timeout, stop, reuse)
    return client.submit(remote_chain, *args, key=key, pure=False, retries=0)


class WorkerProcesses(distributed.WorkerPlugin):
    """On each Dask worker: the pool of worker processes its runs are produced in.

    Reused run after run; closed when the Dask worker closes.
    """

    name = "cartpend-ocp-worker-processes"
    idempotent = True  # a second batch on the same cluster keeps the pool

    def __init__(self, recycle: int = RECYCLE) -> None:
        self.recycle = recycle
        self.pool: WorkerPool | None = None

    def setup(self, worker: Any) -> None:
        """Start with no worker processes."""
        self.pool = WorkerPool(self.recycle)

    def teardown(self, worker: Any) -> None:
        """Close the idle worker processes."""
        if self.pool is not None:
            self.pool.close()


def _worker_pool() -> WorkerPool:
    """The pool of the Dask worker this task runs on."""
    return distributed.get_worker().plugins[WorkerProcesses.name].pool


def remote_chain(
    items: list[tuple[dict[str, Any], bytes]],
    sys_path: list[str],
    timeout: float | None,
    stop: str | None = None,
    reuse: bool = True,
) -> list[dict[str, bytes]]:
    """On a Dask worker: produce runs ``(scenario, pickled task)`` in order in a worker process.

    Returns their files (:func:`pack`), in the same order.

    With ``reuse`` the worker process comes from the Dask worker's pool
    (:class:`WorkerProcesses`) and is kept for the whole chain (its runs after the first start
    from the last one it solved) and then for this Dask worker's later tasks; after a crash a
    fresh one takes the rest. Else each run has a fresh worker process of its own.
    ``timeout`` [s] limits each run.
    """
    check = _stop_flag(stop)
    pool = _worker_pool() if reuse else None
    worker, packed = None, []
    try:
        for scenario, task in items:
            if reuse and (worker is None or not worker.alive):
                if worker is not None:
                    pool.give(worker)  # closes a dead one
                worker = pool.take(sys_path)
            packed.append(_remote_run(scenario, task, sys_path, timeout, check, worker))
    finally:
        if worker is not None:
            pool.give(worker)
    return packed


def _remote_run(
    scenario: dict[str, Any],
    task: bytes,
    sys_path: list[str],
    timeout: float | None,
    stop: Callable[[], bool] | None,
    worker: Worker | None,
) -> dict[str, bytes]:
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
    event = distributed.Event(name)
    return event.is_set


def _receive(runs: list[BatchRun], future: Any, out: Path) -> list[Outcome]:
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
            outcomes.append(unwritable(run, stage, out, err))
    return outcomes


def _failed_remotely(run: BatchRun, out: Path, message: str) -> Outcome:
    stage = stage_dir(out, run.name)
    summary = write_failure(stage, run.scenario, "dask", message, 0.0)
    return Outcome(run, commit(stage, out / run.name), summary)
