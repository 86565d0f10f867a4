"""The benchmark suites; each returns plain data (written to JSON by :mod:`run`)."""

from __future__ import annotations

import time
from dataclasses import asdict
from typing import Any

import numpy as np
from cases import neighbour, scenario, sweep
from measure import Spread, build_and_solve, figures, in_fresh_process, repeat

from cartpend_ocp.nlp.jit import compiler
from cartpend_ocp.nlp.solvers import shared_cache
from cartpend_ocp.solve.api import solve_scenario


# --- build and solve against N ---------------------------------------------------------------
def scaling(case: str, meshes: list[int], repeats: int, guess: str) -> list[dict[str, Any]]:
    """Build and solve ``case`` from ``guess`` at each N, in a fresh process per N."""
    rows = []
    for intervals in meshes:
        row = in_fresh_process(_scaling_point, case, intervals, repeats, guess)
        rows.append({"case": case, "intervals": intervals, "guess": guess, **row})
    return rows


def _scaling_point(case: str, intervals: int, repeats: int, guess: str) -> dict[str, Any]:
    problem = scenario(case, intervals=intervals)
    return repeat(lambda: build_and_solve(problem, guess), repeats)


def fitted_exponent(rows: list[dict[str, Any]], key: str, low: int = 50) -> float:
    """Slope of ``log key`` against ``log N`` over the rows with ``N >= low``."""
    use = [r for r in rows if r["intervals"] >= low]
    if len(use) < 2:
        return float("nan")
    n = np.log([r["intervals"] for r in use])
    values = [r[key]["median"] if isinstance(r[key], dict) else r[key] for r in use]
    return float(np.polyfit(n, np.log(values), 1)[0])


# --- the peers and JIT -------------------------------------------------------------------------
def peers(plan: dict[str, Any]) -> dict[str, Any]:
    """Kelly's swing-up by cartpend_ocp and hand-written CasADi, each in fresh processes
    (``benchmarks/peers/compare.py``)."""
    from peers.compare import compare

    return compare(plan["meshes"], plan["repeats"], plan["resolves"])


def jit(meshes: list[int], repeats: int) -> list[dict[str, Any]]:
    """Kelly with ``ocp.jit``: first build (compiles), then builds from the disk cache."""
    if compiler() is None:
        return [{"skipped": "no C compiler found"}]
    rows = []
    for intervals in meshes:
        problem = scenario("kelly", intervals=intervals, jit=True)
        first = in_fresh_process(_jit_first, problem)
        cached = repeat(lambda p=problem: build_and_solve(p), repeats)
        rows.append(
            {"intervals": intervals, "first_build_seconds": first["build_seconds"], **cached}
        )
    return rows


def _jit_first(problem) -> dict[str, Any]:
    import os
    import tempfile

    with tempfile.TemporaryDirectory() as folder:
        os.environ["CARTPEND_OCP_CACHE"] = folder  # a cold disk cache (this process only)
        return build_and_solve(problem)


# --- warm starts ----------------------------------------------------------------------------
def warm_starts(case: str, intervals: int, repeats: int) -> dict[str, Any]:
    """Iterations and solve time from the analytic and linear guesses and from a neighbour,
    each one Ipopt solve on the scenario's own mesh; then mesh continuation."""
    base = scenario(case, intervals=intervals, coarse_meshes=())
    out: dict[str, Any] = {"case": case, "intervals": intervals}
    solutions = {}
    for guess in ("analytic", "linear"):
        solutions[guess] = solve_scenario(base, guess=guess, continuation=False)
        out[guess] = figures(solutions[guess])
    source = solutions["analytic"] if solutions["analytic"].solved else solutions["linear"]
    out["neighbour"] = _from_neighbour(case, base, source, repeats)
    out["mesh_continuation"] = _mesh_continuation(base, intervals)
    return out


def _from_neighbour(case, base, source, repeats: int) -> dict[str, Any]:
    """Re-solve the built NLP for a neighbouring scenario from ``source``'s primal-dual point."""
    other = neighbour(case, base)

    def resolve():
        return solve_scenario(other, neighbour=source.iterate, continuation=False)

    resolve()  # builds the warm solver
    runs = [figures(resolve()) for _ in range(repeats)]
    out = dict(runs[-1])
    out["solve_seconds"] = asdict(Spread.of([r["solve_seconds"] for r in runs]))
    out["change"] = "pendulum mass +3 %"
    return out


def _mesh_continuation(base, intervals: int) -> dict[str, Any]:
    """The package's mesh continuation (:mod:`cartpend_ocp.solve.ladder`) from the scenario's own
    warm start: N/2 intervals first, then N from that solution."""
    laddered = base.with_changes(ocp={"coarse_meshes": (intervals // 2,)})
    begin = time.perf_counter()
    solution = solve_scenario(laddered, continuation=False)
    total = time.perf_counter() - begin
    coarse, fine = solution.attempts
    return {
        "coarse": {"status": coarse.status, "iterations": coarse.iterations},
        "fine": {**figures(solution), "iterations": fine.iterations},
        "total_seconds": total,
        "nlp_seconds": solution.build_seconds + solution.solve_seconds,
    }


# --- batch throughput -----------------------------------------------------------------------
MODES = ("rebuild", "reuse", "neighbour")
"""How a sweep's runs are solved: ``rebuild`` the solver per run; ``reuse`` the built solver
of the structure (each run from its own warm start); ``neighbour``: reuse, and each run
warm-started from the last solved run of its chain of ``CHAIN_LENGTH`` (as
``cartpend-ocp batch --warm-start neighbour``)."""


def throughput(case: str, runs: int, intervals: int, workers: int, mode: str) -> dict[str, Any]:
    """Runs per second of a one-structure sweep on ``workers`` processes, solved as ``mode``.

    Each task of the pool is a chain of runs solved in order (:func:`_sweep_chain`): with
    ``neighbour`` the chains of ``cartpend-ocp batch`` (:func:`neighbour_chains`, fixed by
    the sweep), else one run each."""
    import multiprocessing

    from cartpend_ocp.runs.plan import CHAIN_LENGTH

    scenarios = sweep(case, runs, intervals=intervals, warm_start="linear")
    length = CHAIN_LENGTH if mode == "neighbour" else 1
    chains = [scenarios[i : i + length] for i in range(0, len(scenarios), length)]
    context = multiprocessing.get_context("spawn")
    with context.Pool(workers, initializer=_warm_up) as pool:
        pool.map(_sleep, [0.2] * workers)  # every worker started and imported
        begin = time.perf_counter()
        done = pool.map(_sweep_chain, [(c, mode) for c in chains], chunksize=1)
        wall = time.perf_counter() - begin
    results = [r for chain in done for r in chain]
    return {
        **_throughput(case, intervals, runs, workers, mode, wall),
        "solved": sum(r["status"] == "solved" for r in results),
        "neighbour_starts": sum(r["warm_start"] == "neighbour" for r in results),
        "median_iterations": float(np.median([r["iterations"] for r in results])),
        "mean_iterations": float(np.mean([r["iterations"] for r in results])),
        "nlp_seconds": float(sum(r["nlp_seconds"] for r in results)),
        "objectives": [r["objective"] for r in results],
    }


def _warm_up() -> None:
    import cartpend_ocp.solve.single  # noqa: F401


def _sleep(seconds: float) -> None:
    time.sleep(seconds)


def _sweep_chain(item) -> list[dict[str, Any]]:
    """Solve a chain of scenarios in order: one Ipopt attempt each (``continuation=False``),
    with ``neighbour`` from the last solved run's primal-dual point when there is one (the
    scenario's own warm start if that is not verified)."""
    chain, mode = item
    out, previous = [], None
    for scenario_ in chain:
        if mode == "rebuild":
            shared_cache().clear()
        solution, nlp = None, 0.0
        if previous is not None:
            solution = solve_scenario(scenario_, neighbour=previous, continuation=False)
            nlp = solution.build_seconds + solution.solve_seconds
        if solution is None or not solution.solved:
            solution = solve_scenario(scenario_, continuation=False)
            nlp += solution.build_seconds + solution.solve_seconds
        if mode == "neighbour" and solution.solved:
            previous = solution.iterate
        out.append(
            {
                "status": solution.status,
                "warm_start": solution.warm_start,
                "iterations": solution.iterations,
                "nlp_seconds": nlp,
                "objective": solution.objective,
            }
        )
    return out


def batch_throughput(
    case: str,
    runs: int,
    intervals: int,
    workers: int,
    mode: str,
    dask: bool = False,
    *,
    plots: bool = False,
    guess: str = "linear",
) -> dict[str, Any]:
    """Runs per second of ``cartpend-ocp batch``'s own :func:`run_batch` on a one-structure
    sweep from the warm start ``guess``: ``rebuild`` a fresh process per run; ``reuse`` worker
    processes reused per structure; ``neighbour`` that and ``warm_start="neighbour"`` (chains
    of the sweep). With ``dask`` on a local Dask cluster of ``workers`` single-threaded worker
    processes, started (and its workers' imports done) before the clock starts; with
    ``plots`` every run draws its pictures too (the command's default)."""
    import contextlib
    import tempfile
    from pathlib import Path

    from cartpend_ocp.runs.batch import run_batch

    scenarios = sweep(case, runs, intervals=intervals, warm_start=guess)
    named = [s.model_copy(update={"name": f"{case}-{i:03d}"}) for i, s in enumerate(scenarios)]
    start = "neighbour" if mode == "neighbour" else "own"
    cluster = _dask_cluster(workers) if dask else contextlib.nullcontext()
    with tempfile.TemporaryDirectory() as out, cluster as local:
        scheduler = local.scheduler_address if dask else None
        begin = time.perf_counter()
        result = run_batch(
            named, Path(out), workers, plots=plots, reuse_workers=mode != "rebuild",
            warm_start=start, scheduler=scheduler,
        )  # fmt: skip
        wall = time.perf_counter() - begin
        pictures = len(list(Path(out).glob("*/plots/*.png")))
    summaries = [o.summary for o in result.outcomes]
    return {
        **_throughput(case, intervals, runs, workers, mode, wall),
        "plots": plots,
        "pictures": pictures,
        "solved": result.count("solved"),
        "neighbour_starts": sum(s.get("warm_start") == "neighbour" for s in summaries),
        "processes": len({s["run"]["pid"] for s in summaries}),
        "run_seconds": float(np.median([s["run"]["seconds"] for s in summaries])),
        "median_iterations": float(np.median([s["iterations"] for s in summaries])),
        "nlp_seconds": float(sum(s["build_seconds"] + s["solve_seconds"] for s in summaries)),
    }


def pictures(plan: list[tuple[str, int, int, str]]) -> list[dict[str, Any]]:
    """What drawing each run's pictures costs a batch: :func:`batch_throughput` on one reused
    worker, without and with plots, for each ``(case, runs, intervals, guess)`` of ``plan``."""
    return [
        batch_throughput(case, runs, intervals, 1, "reuse", plots=plots, guess=guess)
        for case, runs, intervals, guess in plan
        for plots in (False, True)
    ]


def dask_throughput(runs: int, intervals: int) -> list[dict[str, Any]]:
    """:func:`batch_throughput` of Kelly's sweep on Dask with 1 and 2 Dask workers, worker
    processes reused, alone (mode ``dask``) and with neighbour chains (``dask-neighbour``);
    none without Dask installed."""
    try:
        import dask.distributed  # noqa: F401
    except ImportError:
        return []
    modes = {"reuse": "dask", "neighbour": "dask-neighbour"}
    return [
        {**batch_throughput("kelly", runs, intervals, w, mode, dask=True), "mode": name}
        for mode, name in modes.items()
        for w in (1, 2)
    ]


def _dask_cluster(workers: int):
    """A local Dask cluster of ``workers`` processes with one thread each, imports done."""
    import logging

    from dask.distributed import Client, LocalCluster

    cluster = LocalCluster(
        n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
        dashboard_address=None, silence_logs=logging.ERROR,
    )  # fmt: skip
    with Client(cluster) as client:
        client.run(_warm_up)
    return cluster


def parallel_capacity(repeats: int = 3, loops: int = 3_000_000) -> dict[str, Any]:
    """The machine's own ceiling for 2 workers: the throughput of two processes running a
    pure-Python loop at once over one running it alone (2.0 on two free cores).

    Both workers spin once untimed first; the ratio is then taken from the least time of
    ``repeats`` for each (as ``timeit`` does), since a neighbour's load only ever adds time.
    ``ratios`` keeps each repeat's own ratio, which can stray above 2 on a noisy machine.
    """
    import multiprocessing

    alone, both = [], []
    with multiprocessing.get_context("spawn").Pool(2) as pool:
        pool.map(_spin, [loops // 10] * 2, chunksize=1)
        for _ in range(repeats):
            alone.append(pool.apply(_spin, (loops,)))
            both.append(max(pool.map(_spin, [loops, loops], chunksize=1)))
    ratios = [2 * a / b for a, b in zip(alone, both, strict=True)]
    return {"ratio": 2 * min(alone) / min(both), "ratios": ratios, "loops": loops}


def _spin(loops: int) -> float:
    begin, total = time.perf_counter(), 0
    for i in range(loops):
        total += i * i
    return time.perf_counter() - begin


# --- time to accuracy -----------------------------------------------------------------------
def accuracy(degrees: list[int], meshes: list[int], target: float = 1e-6) -> list[dict]:
    """Per degree: the least solve time whose verified interval defect is below ``target``."""
    rows = []
    for degree in degrees:
        tried = []
        for intervals in meshes:
            problem = scenario("kelly", intervals=intervals, degree=degree)
            fig = build_and_solve(problem)
            tried.append({"intervals": intervals, **fig})
            if fig["status"] == "solved" and fig["max_defect"] < target:
                break
        good = [t for t in tried if t["status"] == "solved" and t["max_defect"] < target]
        best = min(good, key=lambda t: t["solve_seconds"]) if good else None
        rows.append({"degree": degree, "target": target, "best": best, "tried": tried})
    return rows


def _throughput(case: str, intervals: int, runs: int, workers: int, mode: str, wall: float):
    """The fields every throughput record shares; ``wall`` [s] for all ``runs``."""
    return {
        "case": case,
        "intervals": intervals,
        "runs": runs,
        "workers": workers,
        "mode": mode,
        "reuse": mode != "rebuild",
        "seconds": wall,
        "runs_per_second": runs / wall,
    }
