"""``solver.starts``: how close 4 starts come to the best of 20, and what they cost in time.

``python benchmarks/starts.py [--quick] [--out DIR] [--reference FILE]`` takes the shipped courses
(every config with obstacles) and random courses of its own (seeded: a post under the rail,
often a ball above it, sometimes a second post), and for each

* the *reference*: the first 20 starts of :func:`~cartpend_ocp.solve.starts.plan_starts`, each
  solved alone (on a pool of two worker processes, each start with a time budget of its own of
  at most :data:`REFERENCE_SECONDS`), their best verified objective;
* *one start*: ``cartpend-ocp solve``'s solve with the default ``starts: 1``, in a fresh process;
* *four starts*: the same with ``starts: 4`` and its pool of worker processes (started inside
  the timed call, as the CLI does), in a fresh process;

and writes ``starts.json`` and ``starts.md`` (default: beside this file). Wall times are the
solve call's (no pictures, no files), medians of ``repeats`` pairs of fresh processes (one
start, then several, alternately; one process at a time).

``--reference FILE`` takes the reference of each course from an earlier ``starts.json`` (the
courses are the same: the random ones are drawn from a fixed seed), start by start by name, and
solves only the starts it lacks: the reference search is most of the full plan's 80 minutes,
and it depends on which starts there are, not on their order.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
CONFIGS = HERE.parent / "configs"
REFERENCE_STARTS = 20
REFERENCE_SECONDS = 60.0
"""Most wall time [s] of one start of the reference search (a start taking longer fails)."""
PLANS = {
    "full": {"courses": 20, "starts": 4, "random_intervals": 60, "shipped": True, "repeats": 2},
    "quick": {"courses": 2, "starts": 2, "random_intervals": 30, "shipped": False, "repeats": 1},
}


def shipped() -> dict[str, dict]:
    """Every shipped config with obstacles, as mappings."""
    from cartpend_ocp.scenario.loading import load_scenario

    out = {}
    for path in sorted(CONFIGS.glob("*.yaml")) + sorted((CONFIGS / "hard").glob("*.yaml")):
        scenario = load_scenario(path)
        if scenario.obstacles.items:
            out[scenario.name] = scenario.to_dict()
    return out


def random_courses(count: int, intervals: int, seed: int = 19) -> dict[str, dict]:
    """``count`` random courses of the default course's kind that validate, by seed."""
    from cartpend_ocp.scenario.errors import ScenarioError
    from cartpend_ocp.scenario.loading import load_scenario, parse_scenario

    base = load_scenario(CONFIGS / "obstacle_course.yaml").to_dict()
    rng, out = np.random.default_rng(seed), {}
    while len(out) < count:
        body = json.loads(json.dumps(base))
        body["name"] = f"random-{len(out) + 1:02d}"
        body["obstacles"]["items"] = _obstacles(rng)
        body["ocp"].update(intervals=intervals, degree=3, coarse_meshes=[])
        try:
            out[body["name"]] = parse_scenario(body).to_dict()
        except ScenarioError:  # the start or the goal too close to an obstacle: draw again
            continue
    return out


def _obstacles(rng: np.random.Generator) -> list[dict]:
    def post(centre: float) -> dict:
        half, top = rng.uniform(0.03, 0.06), rng.uniform(-0.2, -0.08)
        return {"box": {"x": [centre - half, centre + half], "y": [-1.0, top]}}

    items = [post(rng.uniform(-0.15, 0.15))]
    if rng.random() < 0.7:
        centre = [rng.uniform(-0.25, 0.25), rng.uniform(0.12, 0.25)]
        items.append({"circle": {"center": centre, "radius": rng.uniform(0.03, 0.06)}})
    if rng.random() < 0.3:
        items.append(post(rng.uniform(-0.2, 0.2)))
    return items


# --- the measurements ---------------------------------------------------------------------------
def reference(
    body: dict, count: int = REFERENCE_STARTS, known: dict[str, dict] | None = None
) -> list[dict[str, Any]]:
    """Each of the first ``count`` planned starts solved alone, on two worker processes.

    A start in ``known`` (its record by name, from an earlier run) is taken from there.
    """
    from cartpend_ocp.scenario.loading import parse_scenario
    from cartpend_ocp.solve.starts import plan_starts

    known = known or {}
    plan = plan_starts(parse_scenario(body), count)
    missing = [start for start in plan if start.name not in known]
    with ProcessPoolExecutor(2) as pool:
        solved = dict(zip(missing, pool.map(_alone, [(body, s) for s in missing]), strict=True))
    return [known[start.name] if start.name in known else solved[start] for start in plan]


def _alone(item) -> dict[str, Any]:
    from cartpend_ocp.scenario.loading import parse_scenario
    from cartpend_ocp.solve.context import SolveContext
    from cartpend_ocp.solve.starts import solve_start

    body, start = item
    scenario = parse_scenario(body)
    budget = min(scenario.solver.time_budget, REFERENCE_SECONDS)
    scenario = scenario.with_changes(solver={"time_budget": budget})
    began = time.perf_counter()
    solution, attempts = solve_start(scenario, start, SolveContext.start(scenario))
    return {
        "name": start.name,
        "status": solution.status if solution else "failed",
        "objective": solution.objective if solution else float("nan"),
        "seconds": time.perf_counter() - began,
    }


def timed(body: dict, starts: int) -> dict[str, Any]:
    """``starts`` starts of ``body`` solved as ``cartpend-ocp solve`` does, in a fresh process."""
    command = [sys.executable, __file__, "--one", json.dumps({"body": body, "starts": starts})]
    done = subprocess.run(command, capture_output=True, text=True, timeout=3600)
    if done.returncode != 0:
        raise RuntimeError(done.stderr[-2000:])
    return json.loads(done.stdout.strip().splitlines()[-1])


def _one(item: dict) -> None:
    """In the fresh process: the pool (if any) started and the solve, timed together."""
    from cartpend_ocp.scenario.loading import parse_scenario
    from cartpend_ocp.solve.api import solve_scenario
    from cartpend_ocp.solve.starts import start_pool

    scenario = parse_scenario(item["body"]).with_changes(solver={"starts": item["starts"]})
    began = time.perf_counter()
    pool = start_pool(scenario)
    solution = solve_scenario(scenario, executor=pool)
    wall = time.perf_counter() - began
    if pool is not None:
        pool.shutdown()
    records = [
        {"name": a.name, "status": a.status, "objective": a.objective, "seconds": a.seconds}
        for a in solution.starts
    ]
    body = {"status": solution.status, "objective": solution.objective, "wall": wall}
    print(json.dumps({**body, "warm_start": solution.warm_start, "starts": records}))


def measure(plan: dict[str, Any], earlier: dict[str, Any] | None = None) -> dict[str, Any]:
    """Every course: the reference search, one start and ``plan['starts']`` starts.

    ``earlier``: a previous run's results, whose reference starts are taken by name.
    """
    courses = shipped() if plan["shipped"] else {}
    courses.update(random_courses(plan["courses"], plan["random_intervals"]))
    same_courses = earlier is not None and all(
        earlier["plan"].get(key) == plan[key] for key in ("courses", "random_intervals", "shipped")
    )
    known = {
        row["course"]: (row.get("fingerprint"), {s["name"]: s for s in row["reference"]})
        for row in (earlier["rows"] if same_courses else [])
    }
    rows = []
    for name, body in courses.items():
        began = time.perf_counter()
        row = {"course": name, "shipped": not name.startswith("random-")}
        row["fingerprint"] = fingerprint(body)
        stored, starts = known.get(name, (None, {}))
        reusable = starts if stored in (None, row["fingerprint"]) else {}  # None: an older file
        row["reference"] = reference(body, known=reusable)
        row["reference_reused"] = sum(s["name"] in reusable for s in row["reference"])
        runs = [(timed(body, 1), timed(body, plan["starts"])) for _ in range(plan["repeats"])]
        row["one"], row["several"] = (_median_run([r[i] for r in runs]) for i in (0, 1))
        rows.append(_judged(row))
        print(f"{name}: {time.perf_counter() - began:.0f} s", flush=True)
    return {"plan": plan, "load_average": list(os.getloadavg()), "rows": rows}


def fingerprint(body: dict) -> str:
    """A short hash of a course's scenario mapping (which reference results belong to it)."""
    import hashlib

    return hashlib.sha256(json.dumps(body, sort_keys=True).encode()).hexdigest()[:16]


def _median_run(runs: list[dict]) -> dict:
    """The first run's result with the median wall time of all (they solve alike)."""
    return {**runs[0], "wall": float(np.median([r["wall"] for r in runs])),
            "walls": [r["wall"] for r in runs]}  # fmt: skip


def _judged(row: dict[str, Any]) -> dict[str, Any]:
    solved = [r["objective"] for r in row["reference"] if r["status"] == "solved"]
    best = min(solved) if solved else float("nan")
    row["best"] = best
    for key in ("one", "several"):
        run = row[key]
        ok = run["status"] == "solved"
        run["gap"] = (run["objective"] - best) / best if ok and solved else float("nan")
    row["wall_ratio"] = row["several"]["wall"] / row["one"]["wall"]
    return row


def markdown(results: dict[str, Any]) -> str:
    """One row per course; the two targets counted."""
    k = results["plan"]["starts"]
    header = ["course", f"best of {REFERENCE_STARTS}", "1 start", "gap", f"{k} starts", "gap",
              "wall 1 s", f"wall {k} s", "ratio"]  # fmt: skip
    lines = ["| " + " | ".join(header) + " |", "|" + " --- |" * len(header)]
    for r in results["rows"]:
        one, several = r["one"], r["several"]
        cells = [r["course"], f"{r['best']:.4g}", _objective(one), _gap(one), _objective(several),
                 _gap(several), f"{one['wall']:.2f}", f"{several['wall']:.2f}",
                 f"{r['wall_ratio']:.2f}"]  # fmt: skip
        lines.append("| " + " | ".join(cells) + " |")
    rows = [r for r in results["rows"] if np.isfinite(r["best"])]
    close = sum(r["several"]["gap"] <= 0.03 for r in rows)
    fast = sum(r["wall_ratio"] <= 2.0 for r in results["rows"])
    ratios = [r["wall_ratio"] for r in results["rows"]]
    lines += [
        "",
        f"- {k} starts within 3 % of the best of {REFERENCE_STARTS}: {close} of {len(rows)} "
        f"courses with a verified optimum (1 start: {sum(r['one']['gap'] <= 0.03 for r in rows)}).",
        f"- wall time at most 2x one start's: {fast} of {len(ratios)} (median ratio "
        f"{np.median(ratios):.2f}, largest {max(ratios):.2f}).",
        f"- load average at the end: {', '.join(f'{x:.2f}' for x in results['load_average'])}.",
    ]
    reused = sum(r.get("reference_reused", 0) for r in results["rows"])
    if reused:
        total = sum(len(r["reference"]) for r in results["rows"])
        lines.append(f"- reference starts taken from an earlier run: {reused} of {total}.")
    return "\n".join(lines) + "\n"


def _objective(run: dict) -> str:
    return f"{run['objective']:.4g}" if run["status"] == "solved" else run["status"]


def _gap(run: dict) -> str:
    gap = run["gap"]
    return f"{100 * gap:+.1f} %" if np.isfinite(gap) else "-"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--out", type=Path, default=HERE)
    parser.add_argument("--reference", type=Path, help="an earlier starts.json to reuse")
    parser.add_argument("--one", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.one:
        _one(json.loads(args.one))
        return 0
    earlier = json.loads(args.reference.read_text()) if args.reference else None
    results = measure(PLANS["quick" if args.quick else "full"], earlier)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "starts.json").write_text(json.dumps(results, indent=1) + "\n")
    (args.out / "starts.md").write_text(markdown(results))
    print(markdown(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
