"""A run's ``tracking/`` directory: the gains along its verified plan and their Monte Carlo.

:func:`track_run` reads a run directory's verified trajectory (:func:`read_plan`), designs
the time-varying LQR along it, runs the Monte Carlo closed loop and open loop (in this
process, on a pool of worker processes, or on a Dask cluster: :func:`executor`), with
``tighten`` re-plans with wider margins until the target is reached
(:func:`cartpend_ocp.control.robust.tighten`), and writes ``RUN_DIR/tracking/`` atomically
(staged beside it, swapped in when complete):

- ``gains.csv``: the table (``docs/tracking.md``);
- ``gains.c``: the law as C code, the table in it;
- ``summary.json``: the settings, the Monte Carlo's figures, the rounds;
- ``config.yaml`` and ``trajectory.csv``: the scenario and the plan the gains track (the
  run's own, or the last round's with ``tighten``);
- ``plots/``: the funnel, the errors, the force, the distributions, an animation.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Executor, ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cartpend_ocp.control.export import c_source
from cartpend_ocp.control.gains import GainTable
from cartpend_ocp.control.montecarlo import MonteCarlo, monte_carlo
from cartpend_ocp.control.robust import Round, tighten
from cartpend_ocp.control.settings import geometry_of, plant_spec, success_of, tracking_settings
from cartpend_ocp.control.stepper import Geometry
from cartpend_ocp.control.tvlqr import TrackingError, design
from cartpend_ocp.physics.dense import with_simulated_sampler
from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.runs.rundir import (
    CONFIG,
    SUMMARY,
    commit,
    discard,
    read_summary,
    stage_dir,
    write_json,
)
from cartpend_ocp.scenario.errors import ScenarioError, in_file, read_yaml_mapping
from cartpend_ocp.scenario.loading import load_scenario, parse_scenario
from cartpend_ocp.scenario.schema import Scenario
from cartpend_ocp.solve.result import Solution
from cartpend_ocp.viz.tracking import (
    plot_distributions,
    plot_force,
    plot_funnel,
    plot_tracking_errors,
)
from cartpend_ocp.viz.tracking_animation import animate_closed_loop

FOLDER = "tracking"
"""The directory under a run that :func:`track_run` writes."""
PLANT_SECTIONS = ("plant", "tracking")
"""The sections a ``--plant`` file may hold."""


class TrackingInputError(ValueError):
    """A run directory or setting the tracking cannot use; ``problems`` holds one line each."""

    def __init__(self, problems: list[str]) -> None:
        self.problems = problems
        super().__init__("\n".join(problems))


@dataclass(frozen=True)
class TrackOptions:
    """What ``cartpend-ocp track`` was asked for.

    Attributes
    ----------
    runs : Monte Carlo runs per loop.
    seed : the seed the plants and the noise are drawn with.
    workers : worker processes (1: vectorised in this process).
    scheduler : a Dask scheduler's address, or None.
    plant_file : a YAML file whose ``plant:`` (and ``tracking:``) sections replace the run's.
    tighten : re-plan with wider margins until ``target`` is reached.
    target : the success rate to reach (with ``tighten`` 0.95 unless given); None: none.
    rounds : re-plans at most with ``tighten``.
    plots : draw ``plots/``.
    """

    runs: int = 200
    seed: int = 0
    workers: int = 1
    scheduler: str | None = None
    plant_file: Path | None = None
    tighten: bool = False
    target: float | None = None
    rounds: int = 5
    plots: bool = True

    @property
    def goal(self) -> float | None:
        """The success rate asked for (0.95 with ``tighten`` when none is given)."""
        return 0.95 if self.tighten and self.target is None else self.target


def read_plan(run_dir: Path) -> tuple[Scenario, Trajectory, dict[str, Any]]:
    """The run's scenario, its verified trajectory and its summary.

    The trajectory's sampler between the nodes is the model's flow under the held force from
    each node (``trajectory.csv`` holds the nodes alone).

    Raises
    ------
    TrackingInputError
        One line, when ``run_dir`` is not a run directory or holds no verified trajectory.
    """
    if not (run_dir / CONFIG).is_file():
        raise TrackingInputError([f"{run_dir}: not a run directory (no {CONFIG})"])
    summary = read_summary(run_dir) or {}
    status = summary.get("status", "no summary.json")
    csv = run_dir / "trajectory.csv"
    if status != "solved" or not csv.is_file():
        raise TrackingInputError([f"{run_dir}: no verified trajectory to track (status: {status})"])
    try:
        scenario = load_scenario(run_dir / CONFIG)
        plan = Trajectory.read_csv(csv, label="optimal")
    except (ScenarioError, ValueError) as err:
        lines = getattr(err, "problems", [str(err)])
        raise TrackingInputError([in_file(run_dir / CONFIG, line) for line in lines]) from None
    return scenario, with_simulated_sampler(scenario.model.to_model(), plan), summary


def with_plant_file(scenario: Scenario, path: Path) -> Scenario:
    """``scenario`` with the ``plant:`` and ``tracking:`` sections of the file at ``path``.

    Raises
    ------
    TrackingInputError
        One line per problem, naming the file and the key.
    """
    try:
        data = read_yaml_mapping(path)
        unknown = sorted(set(data) - set(PLANT_SECTIONS))
        if unknown:
            why = "unknown section (a plant file holds plant: and tracking:)"
            raise ScenarioError([f"{key}: {why}" for key in unknown])
        return parse_scenario({**scenario.to_dict(), **data})
    except ScenarioError as err:
        raise TrackingInputError([in_file(path, line) for line in err.problems]) from None


@contextlib.contextmanager
def executor(workers: int, scheduler: str | None) -> Iterator[tuple[Executor | None, int]]:
    """Where the Monte Carlo's jobs run, and how many jobs to cut its runs into.

    On a Dask cluster (``scheduler``: one job per Dask worker thread), on a pool of
    ``workers`` processes (one job each), or, with one worker, here in one vector (None).
    """
    if scheduler:
        from cartpend_ocp.runs.dask import connect

        client = connect(scheduler)
        try:
            threads = sum(client.nthreads().values()) or 1
            yield client.get_executor(), threads
        finally:
            client.close()
    elif workers > 1:
        context = multiprocessing.get_context("spawn")  # CasADi is not fork-safe
        with ProcessPoolExecutor(workers, mp_context=context) as pool:
            yield pool, workers
    else:
        yield None, 1


@dataclass(frozen=True, eq=False)
class Tracked:
    """One plan's controller and its Monte Carlo."""

    scenario: Scenario
    plan: Trajectory
    table: GainTable
    mc: MonteCarlo
    gains_seconds: float
    monte_carlo_seconds: float


def evaluator(
    options: TrackOptions, pool: Executor | None, jobs: int, physical: Geometry
) -> Callable[[Scenario, Trajectory], Tracked]:
    """``evaluate(scenario, plan)``: the gains along ``plan`` and their Monte Carlo.

    The runs are judged against the ``physical`` obstacles and rail, whatever margins the
    plan of ``scenario`` was made with.
    """

    def evaluate(scenario: Scenario, plan: Trajectory) -> Tracked:
        began = time.perf_counter()
        model = scenario.model.to_model()
        table = design(plan, model, scenario.limits.force, tracking_settings(scenario.tracking))
        designed = time.perf_counter()
        mc = monte_carlo(
            table,
            model,
            plant_spec(scenario.plant),
            physical,
            runs=options.runs,
            seed=options.seed,
            success=success_of(scenario.tracking),
            keep=options.plots,
            executor=pool,
            jobs=jobs,
            start=plan.initial,
        )
        done = time.perf_counter()
        return Tracked(scenario, plan, table, mc, designed - began, done - designed)

    return evaluate


def track_run(run_dir: Path, options: TrackOptions) -> dict[str, Any]:
    """Write ``run_dir/tracking/`` (see the module) and return its ``summary.json`` body.

    Raises
    ------
    TrackingInputError
        Before anything is written, for a run directory without a verified trajectory, a bad
        plant file, or a plan the controller cannot hold (one line each).
    """
    began = time.perf_counter()
    scenario, plan, run_summary = read_plan(run_dir)
    if options.plant_file is not None:
        scenario = with_plant_file(scenario, options.plant_file)
    with executor(options.workers, options.scheduler) as (pool, jobs):
        evaluate = evaluator(options, pool, jobs, geometry_of(scenario))
        tracked, rounds = _track(scenario, plan, run_summary, evaluate, options)
    summary = tracking_summary(tracked, rounds, options, time.perf_counter() - began)
    stage = stage_dir(run_dir, FOLDER)
    try:
        write_tracking(stage, tracked, summary, options.plots)
        commit(stage, run_dir / FOLDER, ours=is_tracking_dir)
    except BaseException:
        discard(stage)
        raise
    return summary


def is_tracking_dir(path: Path) -> bool:
    """True for a ``tracking/`` folder this command wrote: ``gains.csv`` and ``summary.json``."""
    return path.is_dir() and (path / "gains.csv").is_file() and (path / "summary.json").is_file()


def _track(
    scenario: Scenario,
    plan: Trajectory,
    run_summary: dict[str, Any],
    evaluate: Callable[[Scenario, Trajectory], Tracked],
    options: TrackOptions,
) -> tuple[Tracked, list[Round] | None]:
    """The evaluated plan to write, and the tightening rounds (None without ``tighten``)."""
    try:
        if not options.tighten:
            return evaluate(scenario, plan), None
        last: list[Tracked] = []  # tighten's result is the plan evaluated last

        def round_of(changed: Scenario, solution: Solution) -> MonteCarlo:
            last[:] = [evaluate(changed, solution.trajectory)]
            return last[0].mc

        first = Solution(
            "solved", str(run_summary.get("message", "")), trajectory=plan,
            objective=float(run_summary.get("objective") or float("nan")),
            final_time=plan.duration,
        )  # fmt: skip
        result = tighten(scenario, first, round_of, target=options.goal, rounds=options.rounds)
        return last[0], list(result.rounds)
    except TrackingError as err:
        raise TrackingInputError([str(err)]) from None


def tracking_summary(
    tracked: Tracked, rounds: list[Round] | None, options: TrackOptions, seconds: float
) -> dict[str, Any]:
    """The body of ``tracking/summary.json`` (``docs/tracking.md``)."""
    mc, table, scenario = tracked.mc, tracked.table, tracked.scenario
    rate = mc.rate()
    goal = options.goal
    body: dict[str, Any] = {
        "name": scenario.name,
        "status": "met" if goal is not None and rate >= goal else "not met" if goal else "done",
        "success_rate": rate,
        "target": goal,
        "settings": {
            **scenario.tracking.model_dump(mode="json"),
            "period": table.period,
            "rows": table.rows,
            "force_limit": table.force_limit,
        },
        **mc.summary(),
        "plan": {
            "final_time": tracked.plan.duration,
            "clearance": scenario.obstacles.clearance,
            "rail": list(scenario.limits.rail),
            "tightened": bool(rounds and len(rounds) > 1),
        },
        "tighten": None if rounds is None else {"rounds": [r.as_dict() for r in rounds]},
        "gains_seconds": tracked.gains_seconds,
        "monte_carlo_seconds": tracked.monte_carlo_seconds,
        "workers": options.workers,
        "scheduler": options.scheduler,
        "seconds": seconds,
    }
    return body


def write_tracking(stage: Path, tracked: Tracked, summary: dict[str, Any], plots: bool) -> None:
    """The files of ``tracking/`` into the staging directory ``stage``."""
    note = f"Plan: {tracked.scenario.name}, tracked at {1 / tracked.table.period:g} Hz."
    (stage / "gains.csv").write_text(tracked.table.to_csv())
    (stage / "gains.c").write_text(c_source(tracked.table, note))
    (stage / CONFIG).write_text(tracked.scenario.to_yaml())
    tracked.plan.write_csv(stage / "trajectory.csv")
    if plots:
        summary["plots"] = draw_tracking(stage / "plots", tracked)
    write_json(stage / SUMMARY, summary)


def draw_tracking(folder: Path, tracked: Tracked) -> list[str]:
    """The pictures of ``tracking/plots/``; returns their file names."""
    mc, table, plan, scenario = tracked.mc, tracked.table, tracked.plan, tracked.scenario
    plot_funnel(scenario, plan, mc, folder / "funnel.png")
    plot_tracking_errors(mc, table, plan, folder / "tracking_errors.png")
    plot_force(mc, table, folder / "force.png")
    plot_distributions(mc, folder / "distributions.png")
    animate_closed_loop(scenario, plan, mc, table, folder / "animation.gif")
    return sorted(p.name for p in folder.iterdir())
