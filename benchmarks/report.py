"""``results.md`` from the benchmark results (see :mod:`run`)."""

from __future__ import annotations

import math
from typing import Any

import explore_suite
import tracking_suite
from suites import fitted_exponent

NOTE = (
    "Measured on a shared 2-core machine (other sessions may load it): "
    "absolute times are noisy (load average at the start: {load}); ratios come from the same "
    "run. Times are medians of the repeats with min-max in brackets."
)

NOTES = """How it is measured:

- *build* is everything structure-only: the collocation NLP, its derivatives, the Ipopt
  instance (a fresh solver cache each repeat); *solve* is the Ipopt call alone. Guess
  construction and the independent verification are in neither (they are in the throughput).
- Every solve is the package's first attempt (`solve_scenario(..., continuation=False)` or
  `solve_problem`); its fallback attempts and refinement (`continuation.py`) are not measured
  here. On the obstacle course that first attempt goes by way of coarser meshes
  (`ocp.coarse_meshes: auto`, `cartpend_ocp/ladder.py`: N/2, N/4... down to 50 intervals, each
  solved from the last, the real mesh last): rows `course`, with build and solve summed over
  the meshes and the iterations of all of them. Rows `course-direct` are the same course in one
  Ipopt solve on its own mesh (`coarse_meshes: []`), as are the warm-start comparisons, so
  that the warm starts compare like with like.
- The headline compares the package with hand-written CasADi as an expert writes it
  (`benchmarks/peers/`: Opti with MX; Opti expanded with `detect_simple_bounds`; SX symbols and
  `nlpsol`; one SX interval function mapped over the mesh), each tool in fresh processes and
  timed the same way (`benchmarks/peers/protocol.py`).
- Build and solve against N run in a fresh process per N, so peak memory is that run's own.
- Throughput uses persistent worker processes (multiprocessing), rebuilding the solver per
  run, reusing it, or reusing it with each run warm-started from its neighbour in the sweep;
  `cartpend-ocp batch`'s own throughput (a process per run, worker processes reused per
  structure, those with `--warm-start neighbour`, and on a local Dask cluster) is measured
  separately through `run_batch`. The issue's 4x target is checked for both reuse alone and
  reuse with the neighbour warm start, in wall time (with each run's verification) and in
  build + solve. The 2-worker targets have the machine's own ceiling beside them: two
  processes of a pure-Python loop against one.
"""


COURSE_NOTE = """Why the course's iteration count grows with N when it is solved directly
(`course-direct`; measured, not fixed): the interval
where the cart passes the box moves across the mesh by a few intervals per iteration (at N = 400
from interval 185 to 280 and back to 245, the last stretch at ~0.14 intervals per iteration
for ~250 iterations), and the steps are cut by the box's separating-line rows of the intervals
at the crossing. The free final time is not the cause: with T fixed at its optimum the counts
are 49, 53, 259, 250 at N = 50, 100, 200, 400. No Ipopt option tried (perturbation factors,
alpha_for_y, mu_init, barrier_tol_factor, scaling, multiplier initialisation...) and no other
start (the converged N = 50 solution: 40 iterations at N = 100, 189 at 200, 381 at 400) removes
the growth. The dual (OBCA-style) form of the box's line, `ocp.separation: dual` (four face
multipliers >= 0 as bounds, no free offset, no corner rows; rows `course-dual` above), takes
fewer iterations at fine meshes but ends in other local optima (worse at N = 100: 29.37
instead of 28.02), so it is an option, not the default.

What works is to let a coarse mesh settle where the box is crossed: on N = 50 that takes about
60 iterations, each a fraction of the cost of one at N = 400, and each finer mesh then starts
from the coarser solution with a small barrier parameter (`course` rows, the package's
default). On the way up the line form still moves, at N = 200, to a better optimum, which costs
it dozens of fine iterations (its optima here are the best of the three forms); the dual form
stays in its first basin and its time grows about linearly in N (`course-dual` rows), at
optima a few per cent worse. The better optimum belongs to the finer mesh, not to the line
form: started from the line form's N = 100 solution, the dual form too moves at N = 200 to
26.02 (75 iterations; 27.49 on N = 100), and skipping a rung costs more (50 -> 200: 186 fine
iterations, 100 -> 200: 143). The ladder's peak memory is above one solve's (N = 200, in one
process: 84 MiB over the imports against 63). About a third of the difference is the coarse
meshes' solvers, kept in the cache for the next run of a batch (78 MiB with a cache of one
solver), about half the heap that glibc keeps after the coarse solves (69 MiB with that and
`malloc_trim` before each solve; not done in the package). What the meshes hold is bounded by
N + N/2 + ... < 2N, linear, but the fit over N = 50-400 includes the step from one mesh at
N = 50 to two at N = 100.

The next two paragraphs were measured with MUMPS' own scaling on. The package now turns it
off for plans without Coulomb friction (`UNSCALED_MUMPS`, a third fewer seconds for the
course at N = 400, 201 iterations against 209); their counts were not measured again.

Why an iteration costs more than one factorisation: in about two thirds of them (the first
52 of 76 at N = 100 in one solve) MUMPS finds one or two negative eigenvalues more than Ipopt
needs, and Ipopt's regularisation takes two to four factorisations. The equality Jacobian has
full rank, and fixing T does not remove it: the reduced Hessian at an iterate (N = 50) has one
negative eigenvalue, whose direction is the forces and the angular rates over a stretch of
intervals, a mode of the pendulum's dynamics, not of the separating lines. Ipopt's
inertia-free curvature test (`neg_curv_test_tol` 1e-11 or 1e-12) ends in a local optimum of
about twice the cost (53.4).

Why an iteration of the course costs more at finer meshes (`course-direct` solve per
iteration, exponent above 1) while Kelly's does not: the factorisation itself is linear in N
(MUMPS' factors hold 0.51 million numbers at N = 100 and 1.01 million at 200; 7.0 and 16.5 ms
a factorisation, Ipopt's log at `file_print_level` 6), but the iterations at the finer mesh
solve more systems with each factorisation: 2.2 back solves an iteration at N = 100, 3.9 at
200, from second-order corrections (10 and 45 in the solve) and iterative refinement, the line
search of the slow crossing above. Turning the corrections off (`max_soc` 0) did not pay:
the default course at N = 200 took 178 iterations and 6.96 s against 164 and 7.19 s.
"""


def markdown(r: dict[str, Any]) -> str:
    """The whole report."""
    load = ", ".join(f"{x:.2f}" for x in r["machine"]["load_average"])
    parts = [
        f"# cartpend_ocp speed benchmarks ({r['mode']} mode, {r['seconds']:.0f} s)\n",
        NOTE.format(load=load) + "\n",
        f"CasADi {r['machine']['casadi']}, Python {r['machine']['python']}, "
        f"{r['machine']['cpus']} CPUs.\n",
        NOTES,
        "## Headline\n",
        headline(r),
        "## Targets\n",
        targets(r),
        "## Build and solve against N\n",
        scaling_table(SCALING_CASES, r),
        exponents(r),
        COURSE_NOTE,
        "## Warm starts\n",
        warm_table(r["warm_starts"]),
        "## Batch throughput\n",
        throughput_table(r["throughput"]),
        "## cartpend-ocp batch throughput\n",
        batch_table(r.get("batch", []) + r.get("dask", [])),
        "## What pictures cost a batch\n",
        pictures_table(r.get("pictures", [])),
        "## Time to accuracy (Kelly, verified interval defect < 1e-6)\n",
        accuracy_table(r["accuracy"]),
    ]
    if r.get("tracking"):
        parts.append(tracking_suite.markdown(r["tracking"]))
    if r.get("explore"):
        parts.append(explore_suite.markdown(r["explore"]))
    return "\n".join(parts)


def _row(cells: list[Any]) -> str:
    return "| " + " | ".join(str(c) for c in cells) + " |"


def _table(header: list[str], rows: list[list[Any]]) -> str:
    lines = [_row(header), _row(["---"] * len(header)), *(_row(r) for r in rows)]
    return "\n".join(lines) + "\n"


def _spread(value: dict[str, float] | float, scale: float = 1000.0) -> str:
    if isinstance(value, dict):
        m, lo, hi = (scale * value[k] for k in ("median", "low", "high"))
        return f"{m:.3g} ({lo:.3g}-{hi:.3g})"
    return f"{scale * value:.3g}"


def _median(value: dict[str, float] | float) -> float:
    return value["median"] if isinstance(value, dict) else value


def _kelly(r: dict[str, Any], n: int = 100) -> dict[str, Any] | None:
    return next((row for row in r["kelly"] if row["intervals"] == n), None)


def _warm(r: dict[str, Any], case: str) -> dict[str, Any] | None:
    return next((w for w in r["warm_starts"] if w["case"] == case), None)


def headline(r: dict[str, Any]) -> str:
    """Kelly against the hand-written peers, one table per mesh (:mod:`peers.compare`)."""
    from peers.compare import markdown as peers_markdown

    return peers_markdown(r["peers"]) if r.get("peers") else "(not run)\n"


SCALING_CASES = ("kelly", "course", "course_direct", "course_dual")
"""The build-and-solve-against-N suites, as keys of the results."""


def scaling_table(cases: tuple[str, ...], r: dict[str, Any]) -> str:
    """One row per case and N."""
    rows = [row for case in cases for row in r.get(case, [])]
    body = [
        [
            row["case"],
            row["intervals"],
            ", ".join(str(n) for n in [*row.get("coarse_meshes", []), row["intervals"]]),
            row["guess"],
            row["status"],
            _spread(row["build_seconds"]),
            _spread(row["solve_seconds"]),
            row["iterations"],
            f"{100 * row['function_share']:.0f} %",
            f"{100 * row['linear_solver_share']:.0f} %",
            f"{row['peak_rss_mib']:.0f} (+{row['peak_increase_mib']:.0f})",
        ]
        for row in rows
    ]
    header = ["case", "N", "meshes solved", "guess", "status", "build ms", "solve ms", "iter"]
    header += ["f-evals of Ipopt (last mesh)", "linear solver of Ipopt"]
    header += ["peak MiB (+ over imports)"]
    return _table(header, body)


def exponents(r: dict[str, Any]) -> str:
    """Fitted exponents of time and memory in N over N >= 50."""
    lines = []
    for case in SCALING_CASES:
        rows = r.get(case, [])
        fits = {k: fitted_exponent(rows, k) for k in ("build_seconds", "solve_seconds")}
        fits["peak_increase_mib"] = fitted_exponent(rows, "peak_increase_mib")
        text = ", ".join(f"{k}: {v:.2f}" for k, v in fits.items() if not math.isnan(v))
        lines.append(f"- {case}: fitted exponent of N (N >= 50): {text or 'too few meshes'}")
    return "\n".join(lines) + "\n"


def warm_table(items: list[dict[str, Any]]) -> str:
    """Iterations and time per warm start."""
    body = []
    for w in items:
        for name in ("analytic", "linear", "neighbour"):
            f = w[name]
            label = f"neighbour ({f['change']})" if name == "neighbour" else name
            row = [w["case"], w["intervals"], label, f["status"], f["iterations"]]
            body.append([*row, _spread(f["solve_seconds"]), f"{f['objective']:.6g}"])
        mesh = w["mesh_continuation"]
        if "fine" in mesh:
            c, f = mesh["coarse"], mesh["fine"]
            label = f"mesh continuation (N/2 then N; {c['iterations']} + {f['iterations']} iter)"
            row = [w["case"], w["intervals"], label, f["status"], f["iterations"]]
            both = f"{1000 * f['solve_seconds']:.3g} (both)"
            body.append([*row, both, f"{f['objective']:.6g}"])
    header = ["case", "N", "warm start", "status", "iter", "solve ms", "objective"]
    return _table(header, body)


MODE_NAMES = {
    "rebuild": "rebuilding per run",
    "reuse": "solver reuse only",
    "neighbour": "reuse + neighbour warm start",
}
BATCH_MODE_NAMES = {
    "rebuild": "a process per run",
    "reuse": "workers reused per structure",
    "neighbour": "reused + --warm-start neighbour",
    "dask": "on Dask (--scheduler), workers reused",
    "dask-neighbour": "on Dask, reused + --warm-start neighbour",
}


def _mode(row: dict[str, Any]) -> str:
    """A throughput row's mode (older results: only ``reuse``)."""
    return row.get("mode") or ("reuse" if row["reuse"] else "rebuild")


def _speed_up(rows: list[dict[str, Any]], row: dict[str, Any], key: str) -> str:
    """``row``'s gain over rebuilding per run with as many workers: runs/s, or ``key`` sums."""
    same = [x for x in rows if x["workers"] == row["workers"]]
    base = next((x for x in same if _mode(x) == "rebuild"), None)
    if base is None:
        return ""
    wall = row["runs_per_second"] / base["runs_per_second"]
    nlp = base[key] / row[key] if row.get(key) else float("nan")
    return f"{wall:.2f}x / {nlp:.2f}x"


def _sweep_cells(row: dict[str, Any]) -> list[Any]:
    """A throughput row's first cells: case, N, runs, workers."""
    return [row["case"], row["intervals"], row["runs"], row["workers"]]


def throughput_table(rows: list[dict[str, Any]]) -> str:
    """Runs per second by workers and mode, and the gain over rebuilding per run."""
    body = [
        [
            *_sweep_cells(row),
            MODE_NAMES[_mode(row)],
            f"{row['seconds']:.2f}",
            f"{row['runs_per_second']:.1f}",
            f"{row['nlp_seconds']:.2f}",
            f"{row.get('median_iterations', float('nan')):g}",
            f"{row.get('neighbour_starts', 0)}",
            _speed_up(rows, row, "nlp_seconds"),
            f"{row['solved']}/{row['runs']}",
        ]
        for row in rows
    ]
    header = ["case", "N", "runs", "workers", "solver", "wall s", "runs/s"]
    header += ["build + solve s (sum over runs)", "iter (median)", "neighbour starts"]
    header += ["vs rebuild: wall / build + solve", "solved"]
    note = (
        "Each run: guess, solve and the independent verification (CVODES per interval), "
        "in persistent worker processes (multiprocessing, spawn), timed after start-up; one "
        "Ipopt attempt per run. *Neighbour warm start*: the sweep cut in order into chains of "
        "`cartpend_ocp.runs.plan.CHAIN_LENGTH` runs, a chain solved in order by one worker, each "
        "run from the previous solved run's primal-dual point (the first of a chain, or one "
        "whose neighbour start is not verified, from its own warm start). With 2 workers on "
        "this shared 2-core machine the build + solve sums grow with the contention.\n"
    )
    return _table(header, body) + "\n" + note


def batch_table(rows: list[dict[str, Any]]) -> str:
    """``run_batch`` runs per second by workers and mode, and the gain over a process per run."""
    body = [
        [
            *_sweep_cells(row),
            BATCH_MODE_NAMES[_mode(row)],
            row["processes"],
            f"{row['seconds']:.1f}",
            f"{row['runs_per_second']:.2f}",
            _speed_up(rows, row, "nlp_seconds"),
            f"{1000 * row['run_seconds']:.0f}",
            f"{row['nlp_seconds']:.2f}",
            f"{row.get('median_iterations', float('nan')):g}",
            f"{row.get('neighbour_starts', 0)}",
            f"{row['solved']}/{row['runs']}",
        ]
        for row in rows
    ]
    header = ["case", "N", "runs", "workers", "workers and starts", "processes", "wall s"]
    header += ["runs/s", "vs a process per run: wall / build + solve", "run ms (median)"]
    header += ["build + solve s (sum)", "iter (median)", "neighbour starts", "solved"]
    note = (
        "The real `run_batch` of `cartpend-ocp batch` (no plots): every run writes its run "
        "directory (analytic trajectory, solve with the default continuation, verification, "
        "comparison, files); `seconds` includes starting the worker processes. About half of "
        "a run's wall time is its post-processing (analytic comparison, verification), the "
        "rest its build and solve. *On Dask*: the same with `scheduler=` a `LocalCluster` of "
        "single-threaded worker processes on this machine, started before the clock; each "
        "Dask worker produces its runs in worker processes of its own, reused run after run "
        "(`isolate.WorkerPool`), and with `--warm-start neighbour` each chain is one Dask task; "
        "compared with the local process per run.\n"
    )
    return _table(header, body) + "\n" + note


def pictures_table(rows: list[dict[str, Any]]) -> str:
    """Per-run wall time of ``run_batch`` on one reused worker, without and with plots."""
    pairs = {}
    for row in rows:
        pairs.setdefault((row["case"], row["intervals"], row["runs"]), {})[row["plots"]] = row
    body = []
    for (case, n, runs), pair in pairs.items():
        if set(pair) != {False, True}:
            continue
        bare, drawn = (pair[k]["seconds"] / runs for k in (False, True))
        share = 1 - bare / drawn
        body.append([case, n, runs, f"{1000 * bare:.0f}", f"{1000 * drawn:.0f}", f"{share:.0%}"])
    if not body:
        return "Not measured in this run.\n"
    header = ["case", "N", "runs", "run ms, --no-plots", "run ms, with plots/", "plots' share"]
    note = (
        "`cartpend-ocp batch` draws every run's `plots/` unless `--no-plots` is given: three "
        "figures (time series, geometry, phase portrait), drawn by matplotlib in the worker "
        "after the run's files are written. Measured as the wall time per run of `run_batch` "
        "on one worker reused per structure, the same sweep without and with the pictures. "
        "For large sweeps, `--no-plots` and `cartpend-ocp plot RUN_DIR` for the runs worth "
        "looking at afterwards.\n"
    )
    return _table(header, body) + "\n" + note


def accuracy_table(rows: list[dict[str, Any]]) -> str:
    """Per degree, the cheapest mesh reaching the accuracy."""
    body = []
    for row in rows:
        best = row["best"]
        tried = ", ".join(f"N={t['intervals']}: {t['max_defect']:.1e}" for t in row["tried"])
        if best is None:
            body.append([row["degree"], "not reached", "", "", tried])
        else:
            time_ms = f"{1000 * best['solve_seconds']:.3g}"
            body.append([row["degree"], best["intervals"], time_ms, best["iterations"], tried])
    return _table(["degree", "N", "solve ms", "iter", "max defect tried"], body)


def targets(r: dict[str, Any]) -> str:
    """Each target of issue 6, met or not, with the measured numbers."""
    checks = list(_target_checks(r))
    status = {True: "met", False: "NOT met", None: "reference"}
    body = [[name, status[ok], text] for name, ok, text in checks]
    return _table(["target", "", "measured"], body)


def _target_checks(r: dict[str, Any]):
    yield from _peer_checks(r.get("peers"))
    kelly = _warm(r, "kelly")
    if kelly:
        n = kelly["neighbour"]
        ms = 1000 * _median(n["solve_seconds"])
        ok = ms < 20 and n["iterations"] <= 8
        yield (
            "re-solve from a neighbour < 20 ms, <= 8 iterations",
            ok,
            f"{ms:.3g} ms, {n['iterations']} iter",
        )
    yield from _course_checks(r)
    yield from _scaling_checks(r)
    yield from _throughput_checks(r["throughput"])
    if r.get("batch"):
        yield from _throughput_checks(r["batch"], "cartpend-ocp batch: ", MODES_OF_BATCH)
    dask = {(row["workers"], _mode(row)): row for row in r.get("dask", [])}
    base = _local_rebuild(r, 1)
    for mode, what in (("dask", "workers reused"), ("dask-neighbour", "reused + neighbour")):
        if (1, mode) in dask and base:
            gain = dask[1, mode]["runs_per_second"] / base["runs_per_second"]
            name = f"cartpend-ocp batch on Dask: {what} >= 4x faster than a process per run"
            yield name, gain >= 4, f"{gain:.2f}x per run (wall)"
    dask = {w: row for (w, mode), row in dask.items() if mode == "dask"}
    if 1 in dask and 2 in dask:
        parallel = dask[2]["runs_per_second"] / dask[1]["runs_per_second"]
        name = "cartpend-ocp batch on Dask: 2 workers >= 1.7x the throughput of 1"
        yield name, parallel >= 1.7, f"{parallel:.2f}x"
    if r.get("parallel_capacity"):
        capacity = r["parallel_capacity"]["ratio"]
        name = "the machine itself: 2 processes of a pure-Python loop vs 1 (2 workers' ceiling)"
        yield name, None, f"{capacity:.2f}x"


def _peer_checks(peers: dict[str, Any] | None):
    """Kelly build + solve >= 3x faster than the best peer, first call and warm re-solve: the
    best package variant's ratio in NLP time (its whole call's in brackets)."""
    if not peers:
        return
    from peers.compare import PROJECT, leads

    for n in peers["meshes"]:
        ratios = leads(peers, n)
        for column in ("first, imports out", "warm re-solve"):
            variant = max(ratios, key=lambda v: ratios[v][column][1] or 0.0)
            whole, nlp = ratios[variant][column]
            name = f"Kelly N={n} {column}: >= 3x faster than the best hand-written CasADi"
            text = f"{nlp:.2f}x in NLP time ({whole:.2f}x whole call), {PROJECT[variant]}"
            yield name, nlp >= 3, text


def _local_rebuild(r: dict[str, Any], workers: int) -> dict[str, Any] | None:
    """The local batch's row of a process per run with ``workers`` workers."""
    rows = [x for x in r.get("batch", []) if x["workers"] == workers and _mode(x) == "rebuild"]
    return rows[0] if rows else None


def _course_checks(r: dict[str, Any]):
    course = _warm(r, "course")
    if not course:
        return
    a, s = course["analytic"], course["linear"]
    share = a["iterations"] / max(s["iterations"], 1)
    ok = share <= 0.6 or (a["status"] == "solved" and s["status"] != "solved")
    text = f"analytic {a['iterations']} iter ({a['status']}), "
    text += f"straight line {s['iterations']} ({s['status']})"
    yield (
        "course N=100: analytic <= 60 % of straight-line iterations (or converges where it fails)",
        ok,
        text,
    )
    yield "course N=100: build + solve < 1 s", *_course_total(r)


def _course_total(r: dict[str, Any]) -> tuple[bool, str]:
    """The course's build + solve at N=100: its scaling row (by way of its coarse meshes),
    else (the quick plan) the warm-start suite's mesh continuation (N = 50, then 100: the
    same meshes)."""
    row = next((x for x in r["course"] if x["intervals"] == 100), None)
    if row:
        total = _median(row["total_seconds"])
        meshes = ", ".join(str(n) for n in [*row.get("coarse_meshes", []), 100])
        return total < 1.0, f"{total:.2f} s (analytic guess, meshes {meshes})"
    total = _warm(r, "course")["mesh_continuation"]["nlp_seconds"]
    return total < 1.0, f"{total:.2f} s (analytic guess, meshes 50, 100)"


def _scaling_checks(r: dict[str, Any]):
    row = _kelly(r, 200)
    if row:
        share = row["function_share"]
        yield (
            "function evaluations <= 15 % of Ipopt's time at N=200 (Kelly)",
            share <= 0.15,
            f"{100 * share:.0f} %",
        )
    jit = next((j for j in r["jit"] if j.get("intervals") == 200), None)
    if jit:
        share = jit["function_share"]
        yield "the same with ocp.jit", share <= 0.15, f"{100 * share:.0f} %"
    for case in ("kelly", "course", "course_direct", "course_dual"):
        rows = [{**x, "solve_per_iteration": _per_iteration(x)} for x in r.get(case, [])]
        keys = ["build_seconds", "solve_seconds", "solve_per_iteration", "peak_increase_mib"]
        if any(x.get("coarse_meshes") for x in rows):  # iterations on several meshes
            keys.remove("solve_per_iteration")
        for key in keys:
            slope = fitted_exponent(rows, key)
            if not math.isnan(slope):
                name = f"{case} {key} no worse than linear in N, 50-400 (exponent <= 1.1)"
                yield name, slope <= 1.1, f"exponent {slope:.2f}"


def _per_iteration(row: dict[str, Any]) -> float:
    return _median(row["solve_seconds"]) / max(row["iterations"], 1)


MODES_OF_BATCH = {
    "rebuild": "a process per run",
    "reuse": "worker reuse only",
    "neighbour": "worker reuse + --warm-start neighbour",
}


def _throughput_checks(rows: list[dict[str, Any]], prefix: str = "", names=MODE_NAMES):
    def row(workers: int, mode: str) -> dict[str, Any] | None:
        return next((x for x in rows if x["workers"] == workers and _mode(x) == mode), None)

    base, runs = row(1, "rebuild"), rows[0]["runs"]
    for mode in ("reuse", "neighbour"):
        other = row(1, mode)
        if base is None or other is None:
            continue
        gain = other["runs_per_second"] / base["runs_per_second"]
        nlp = base["nlp_seconds"] / other["nlp_seconds"]
        text = f"{gain:.2f}x per run (wall); {nlp:.2f}x in build + solve alone"
        name = f"{prefix}sweep ({runs} runs), {names[mode]}, >= 4x faster than {names['rebuild']}"
        yield name, gain >= 4, text
    one, two = row(1, "reuse"), row(2, "reuse")
    if one and two:
        parallel = two["runs_per_second"] / one["runs_per_second"]
        yield f"{prefix}2 workers >= 1.7x the throughput of 1", parallel >= 1.7, f"{parallel:.2f}x"
