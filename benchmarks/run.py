"""Speed benchmarks of cartpend_ocp: ``python benchmarks/run.py [--quick] [--out DIR]``.

Measures in one run on one machine: Kelly's swing-up against hand-written CasADi (the peers of
``benchmarks/peers/``, each in fresh processes), build and solve time against N for Kelly's
swing-up and the default obstacle course, the JIT path,
warm starts (analytic, straight line, neighbouring solution, mesh continuation), the
throughput of a one-structure sweep with 1 and 2 workers rebuilding the solver per run, reusing
it, and reusing it with each run warm-started from its neighbour in the sweep,
``cartpend-ocp batch``'s own throughput (run_batch: a process per run, worker processes reused
per structure, and those with ``--warm-start neighbour``; and on a local Dask cluster), what
drawing each run's pictures adds to a batch, the machine's own ceiling for two workers, and
the least solve time reaching a verified interval defect below 1e-6 per collocation degree,
the tracking suite, the re-plan latency per slider step of notebook 7 (``explore``) and, in the
full plan, plans with friction against their frictionless twins (``friction``).
Writes ``results.json`` and ``results.md`` (default: beside this file). ``--suite NAME`` runs
one suite alone (``NAME_suite.py``: tracking, explore, friction, or the identification's
benchmark, ``identify``) into ``NAME.json`` and ``NAME.md``.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

PLANS = {
    "full": {
        "repeats": 5,
        "peers": {"meshes": [100, 400], "repeats": 3, "resolves": 5},
        "kelly_meshes": [25, 50, 100, 200, 400],
        "course_meshes": [25, 50, 100, 200, 400],
        "course_repeats": 1,
        "warm_cases": ["kelly", "course"],
        "sweep_runs": 100,
        "sweep_intervals": 50,
        "batch_runs": 100,
        "picture_runs": [("kelly", 12, 50, "linear"), ("course", 4, 100, "analytic")],
        "degrees": [1, 2, 3, 4, 5],
        "accuracy_meshes": [10, 20, 40, 80, 160, 320, 640],
        "tracking": {"runs": 200, "seed": 12345, "repeats": 3, "friction": True},
        "explore": {"quick": False},
        "friction": {
            "repeats": 3,
            "meshes": [50, 100, 200, 400],
            "smoothings": [0.1, 0.03, 0.01, 0.003, 0.001],
            "uniform": True,
        },
    },
    "quick": {
        "repeats": 3,
        "peers": {"meshes": [50], "repeats": 1, "resolves": 2},
        "kelly_meshes": [25, 50, 100, 200],
        "course_meshes": [25],
        "course_repeats": 1,
        "warm_cases": ["kelly", "course"],
        "sweep_runs": 24,
        "sweep_intervals": 40,
        "batch_runs": 4,
        "picture_runs": [("kelly", 2, 40, "linear")],
        "degrees": [2, 3, 4],
        "accuracy_meshes": [20, 40, 80, 160],
        "tracking": {"runs": 20, "seed": 12345, "repeats": 1, "friction": False},
        "explore": {"quick": True},
        "friction": {
            "repeats": 1,
            "meshes": [100],
            "smoothings": [0.1, 0.01, 0.001],
            "uniform": False,
        },
    },
}


SUITES = {
    "tracking": "tracking",
    "explore": "explore",
    "friction": "friction",
    "identify": "identification",
}
"""The suites ``--suite`` runs alone: name -> the measuring function of ``<name>_suite.py``."""


def main(argv: list[str] | None = None) -> int:
    """Run the benchmarks and write the results."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a smaller plan (about a minute)")
    parser.add_argument("--out", type=Path, default=HERE, help="folder for the results")
    parser.add_argument(
        "--suite",
        choices=tuple(SUITES),
        help="run this suite alone and write <suite>.json and <suite>.md (results.* untouched)",
    )
    args = parser.parse_args(argv)
    mode = "quick" if args.quick else "full"
    if args.suite:
        return run_suite(args.suite, mode, PLANS[mode], args.out)
    results = run_plan(mode, PLANS[mode])
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "results.json").write_text(json.dumps(results, indent=1, default=float) + "\n")
    from report import markdown

    text = markdown(results)
    if results.get("friction"):
        import friction_suite

        text += "\n" + friction_suite.markdown(results["friction"])
    (args.out / "results.md").write_text(text)
    print(f"wrote {args.out / 'results.md'} and results.json in {results['seconds']:.0f} s")
    return 0


def run_suite(name: str, mode: str, plan: dict[str, Any], out: Path) -> int:
    """One suite alone: ``<name>.json`` and ``<name>.md`` in ``out`` (``<name>_suite.py``)."""
    import importlib

    suite = importlib.import_module(f"{name}_suite")
    begin = time.perf_counter()
    measured = getattr(suite, SUITES[name])(**plan.get(name, {"mode": mode}))
    result = {"mode": mode, "machine": _machine(), name: measured}
    result["seconds"] = time.perf_counter() - begin
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{name}.json").write_text(json.dumps(result, indent=1, default=float) + "\n")
    load = ", ".join(f"{x:.2f}" for x in result["machine"]["load_average"])
    head = (
        f"# cartpend_ocp {name} benchmark ({mode} mode, {result['seconds']:.0f} s, load {load})\n\n"
    )
    (out / f"{name}.md").write_text(head + suite.markdown(result[name]))
    print(f"wrote {out / name}.md and {name}.json in {result['seconds']:.0f} s")
    return 0


def run_plan(mode: str, plan: dict[str, Any]) -> dict[str, Any]:
    """Every suite of the plan; the results as plain data."""
    import explore_suite
    import suites
    import tracking_suite

    begin = time.perf_counter()
    out: dict[str, Any] = {"mode": mode, "plan": plan, "machine": _machine()}
    steps = {
        "peers": lambda: suites.peers(plan["peers"]),
        "kelly": lambda: suites.scaling("kelly", plan["kelly_meshes"], plan["repeats"], "linear"),
        "course": lambda: suites.scaling(
            "course", plan["course_meshes"], plan["course_repeats"], "analytic"
        ),
        "course_direct": lambda: suites.scaling(
            "course-direct", plan["course_meshes"], plan["course_repeats"], "analytic"
        ),
        "course_dual": lambda: suites.scaling(
            "course-dual", plan["course_meshes"], plan["course_repeats"], "analytic"
        ),
        "jit": lambda: suites.jit([100, 200], plan["repeats"]),
        "warm_starts": lambda: [
            suites.warm_starts(case, 100, plan["repeats"]) for case in plan["warm_cases"]
        ],
        "throughput": lambda: [
            suites.throughput("kelly", plan["sweep_runs"], plan["sweep_intervals"], w, mode)
            for mode in suites.MODES
            for w in (1, 2)
        ],
        "batch": lambda: [
            suites.batch_throughput("kelly", plan["batch_runs"], plan["sweep_intervals"], w, mode)
            for mode in suites.MODES
            for w in (1, 2)
        ],
        "dask": lambda: suites.dask_throughput(plan["batch_runs"], plan["sweep_intervals"]),
        "pictures": lambda: suites.pictures(plan["picture_runs"]),
        "parallel_capacity": suites.parallel_capacity,
        "accuracy": lambda: suites.accuracy(plan["degrees"], plan["accuracy_meshes"]),
        "tracking": lambda: tracking_suite.tracking(**plan["tracking"]),
        "explore": lambda: explore_suite.explore(**plan["explore"]),
    }
    if mode == "full":  # the quick plan runs friction only with --suite
        import friction_suite

        steps["friction"] = lambda: friction_suite.friction(**plan["friction"])
    for name, step in steps.items():
        started = time.perf_counter()
        out[name] = step()
        print(f"{name}: {time.perf_counter() - started:.1f} s", flush=True)
    out["seconds"] = time.perf_counter() - begin
    return out


def _machine() -> dict[str, Any]:
    import os

    import casadi

    return {
        "python": platform.python_version(),
        "casadi": casadi.__version__,
        "cpus": os.cpu_count(),
        "load_average": list(os.getloadavg()),
        "platform": platform.platform(),
    }


if __name__ == "__main__":
    sys.exit(main())
