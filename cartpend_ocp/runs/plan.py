"""How a batch's runs are planned.

Grouped by structure, cut into neighbour chains, each run a task for a worker process, and each
finished run an :class:`Outcome`.

Shared by the local pool (:mod:`cartpend_ocp.runs.batch`) and the Dask cluster
(:mod:`cartpend_ocp.runs.dask`).
"""

from __future__ import annotations

import json
from collections import Counter, deque
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cartpend_ocp.nlp.transcription import Structure
from cartpend_ocp.runs.rundir import SolveFn, discard, failure_summary
from cartpend_ocp.runs.workers import Task
from cartpend_ocp.scenario.schema import Scenario
from cartpend_ocp.scenario.sweep import BatchRun

BATCH_WARM_STARTS = ("own", "neighbour")
"""``run_batch(warm_start=...)``: each run from its scenario's own warm start, or chained."""


CHAIN_LENGTH = 10
"""Runs per neighbour chain (the first of each starts cold): long enough that cold starts are
few, short enough that a sweep of a few dozen runs still keeps every worker busy."""


@dataclass(frozen=True)
class Outcome:
    """A run of the batch, finished now or found complete (``skipped``)."""

    run: BatchRun
    path: Path
    summary: dict[str, Any] = field(repr=False)
    skipped: bool = False

    @property
    def status(self) -> str:
        """The run's status (``solved``, ``infeasible``, ``max_iter``, ``failed``)."""
        return str(self.summary.get("status", "failed"))


def neighbour_chains(runs: Sequence[BatchRun], length: int) -> list[list[BatchRun]]:
    """The runs cut into chains: each :func:`structure_key` group.

    In the order of ``runs``, into consecutive pieces of ``length`` runs (the last may be shorter);
    groups in order of their first run. Fixed by ``runs`` alone.
    """
    groups: dict[tuple, list[BatchRun]] = {}
    for run in runs:
        groups.setdefault(structure_key(run.scenario), []).append(run)
    return [
        group[start : start + length]
        for group in groups.values()
        for start in range(0, len(group), length)
    ]


@dataclass(frozen=True)
class Tasks:
    """Makes the :class:`Task` of each run: its solver, pictures and chain."""

    solve_fn: SolveFn | None
    plots: bool
    chained: bool = False

    def __call__(self, run: BatchRun, chain: Chain | None = None) -> Task:
        """The task of ``run``, a member of ``chain`` when the runs are chained."""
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
    solver = json.dumps(scenario.to_dict()["solver"], sort_keys=True, default=str)
    return (Structure.of(scenario), scenario.ocp.jit, solver)


@dataclass
class Chain:
    """Runs one worker solves in order: a neighbour chain, or a single run.

    ``name`` is the chain's first run in the sweep (its id); ``members`` the names of every
    run of the chain, complete ones too (positions); ``runs`` those still to start.
    """

    name: str
    members: list[str]
    runs: deque[BatchRun]
    started: bool = False


class Plan:
    """The chains not yet started, grouped by :func:`structure_key`, each group in order.

    ``runs`` are the runs to solve; ``chains`` (default: each run alone) cut them into
    chains, as :func:`neighbour_chains` (a chain's runs may be only part of it: the others
    complete), in sweep order.
    """

    def __init__(
        self, runs: Sequence[BatchRun], chains: Sequence[Sequence[BatchRun]] | None = None
    ) -> None:
        todo = {run.name for run in runs}
        self.groups: dict[tuple, deque[Chain]] = {}
        for chain in chains if chains is not None else [[run] for run in runs]:
            left = deque(run for run in chain if run.name in todo)
            if left:
                key = structure_key(chain[0].scenario)
                members = [run.name for run in chain]
                self.groups.setdefault(key, deque()).append(Chain(members[0], members, left))

    def __bool__(self) -> bool:
        return bool(self.groups)

    def take(self, key: tuple | None, attended: Counter) -> tuple[tuple, Chain]:
        """The next chain for a worker last on group ``key``.

        That group's while it lasts, else one of the group with the fewest workers on it (the larger
        on a tie).
        """
        if key not in self.groups:
            key = min(self.groups, key=lambda k: (attended[k], -len(self.groups[k])))
        group = self.groups[key]
        chain = group.popleft()
        if not group:
            del self.groups[key]
        return key, chain


def unwritable(run: BatchRun, stage: Path, out: Path, err: OSError) -> Outcome:
    """A run whose directory cannot be written: its stage dropped, failed in memory alone."""
    discard(stage)
    message = f"the run could not be written: {err.strerror or err}"
    return Outcome(run, out / run.name, failure_summary(run.scenario, run.name, message))


class SchedulerError(RuntimeError):
    """The Dask scheduler cannot be reached."""
