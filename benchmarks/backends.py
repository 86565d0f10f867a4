"""Ipopt against fatrop (``solver.backend``), each with and without ``ocp.jit``.

``python benchmarks/backends.py [--quick] [--out DIR]`` builds and solves Kelly's swing-up (the
straight line) and the default obstacle course (the analytic start, by way of its coarse
meshes as the package solves it) at each N, every backend and JIT setting in a fresh process,
the settings interleaved round by round, and writes ``backends.json`` and ``backends.md``
(default: beside this file). With JIT one untimed process first compiles the libraries (and,
for fatrop, saves the built solver) into a cache folder of this run: *build* is then loading
them, the package's "compile once, load after".
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from cases import scenario  # noqa: E402
from measure import build_and_solve, in_fresh_process  # noqa: E402
from suites import fitted_exponent  # noqa: E402

SETTINGS = [("ipopt", False), ("fatrop", False), ("ipopt", True), ("fatrop", True)]
"""``(solver.backend, ocp.jit)`` pairs compared."""
PLANS = {
    "full": {"kelly": [50, 100, 200, 400], "course": [50, 100, 200, 400], "repeats": 2},
    "quick": {"kelly": [50, 100], "course": [50], "repeats": 1},
}
GUESS = {"kelly": "linear", "course": "analytic"}


def point(case: str, intervals: int, backend: str, jit: bool) -> dict[str, Any]:
    """One build and solve of ``case`` on ``intervals`` with the backend and JIT setting."""
    problem = scenario(case, intervals=intervals, jit=jit)
    problem = problem.with_changes(solver={"backend": backend})
    return build_and_solve(problem, GUESS[case])


def measure(plan: dict[str, Any]) -> dict[str, Any]:
    """Every case, N and setting: medians over ``repeats`` fresh processes."""
    raw: dict[tuple, list[dict]] = {}
    with tempfile.TemporaryDirectory() as cache:
        os.environ["CARTPEND_OCP_CACHE"] = cache  # inherited by the fresh processes
        cells = [(c, n) for c in ("kelly", "course") for n in plan[c]]
        for case, n in cells:  # compile once, untimed
            for backend, jit in SETTINGS:
                if jit:
                    in_fresh_process(point, case, n, backend, jit)
        for _ in range(plan["repeats"]):
            for case, n in cells:
                for backend, jit in SETTINGS:
                    row = in_fresh_process(point, case, n, backend, jit)
                    raw.setdefault((case, n, backend, jit), []).append(row)
    rows = [_row(key, runs) for key, runs in raw.items()]
    return {"plan": plan, "rows": rows}


def _row(key: tuple, runs: list[dict]) -> dict[str, Any]:
    case, n, backend, jit = key
    last = runs[-1]
    out = {"case": case, "intervals": n, "backend": backend, "jit": jit}
    out.update({k: last[k] for k in ("status", "iterations", "objective", "coarse_meshes")})
    for k in ("build_seconds", "solve_seconds"):
        out[k] = statistics.median(r[k] for r in runs)
        out[k + "_all"] = [r[k] for r in runs]
    out["total_seconds"] = out["build_seconds"] + out["solve_seconds"]
    out["objectives"] = [r["objective"] for r in runs]
    return out


def markdown(results: dict[str, Any]) -> str:
    """One table per case, the fitted exponents of N, and the speed-ups over plain Ipopt."""
    parts = [
        "Build and solve per case and N, each setting in a fresh process (medians of "
        f"{results['plan']['repeats']}); *build* with JIT is loading the compiled library (and "
        "for fatrop the saved solver). Kelly from the straight line; the course from the "
        "analytic start by way of its coarse meshes (N/2, N/4... down to 50).\n"
    ]
    for case in ("kelly", "course"):
        rows = [r for r in results["rows"] if r["case"] == case]
        parts.append(f"### {case}\n")
        header = ["N", "backend", "jit", "status", "build ms", "solve ms", "total ms", "iter",
                  "objective", "vs ipopt"]  # fmt: skip
        lines = ["| " + " | ".join(header) + " |", "|" + " --- |" * len(header)]
        for r in rows:
            plain = next(x for x in rows if x["intervals"] == r["intervals"]
                         and x["backend"] == "ipopt" and not x["jit"])  # fmt: skip
            gain = plain["total_seconds"] / r["total_seconds"]
            cells = [r["intervals"], r["backend"], "yes" if r["jit"] else "no", r["status"],
                     f"{1e3 * r['build_seconds']:.4g}", f"{1e3 * r['solve_seconds']:.4g}",
                     f"{1e3 * r['total_seconds']:.4g}", r["iterations"], f"{r['objective']:.6f}",
                     f"{gain:.2f}x"]  # fmt: skip
            lines.append("| " + " | ".join(str(c) for c in cells) + " |")
        parts.append("\n".join(lines) + "\n")
        for backend, jit in SETTINGS:
            mine = [r for r in rows if r["backend"] == backend and r["jit"] == jit]
            fits = {k: fitted_exponent(mine, k) for k in ("solve_seconds", "total_seconds")}
            text = ", ".join(f"{k} {v:.2f}" for k, v in fits.items())
            parts.append(f"- {backend}{' + jit' if jit else ''}: exponent of N (N >= 50): {text}")
        parts.append("")
    return "\n".join(parts)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--out", type=Path, default=HERE)
    args = parser.parse_args(argv)
    results = measure(PLANS["quick" if args.quick else "full"])
    results["load_average"] = list(os.getloadavg())
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "backends.json").write_text(json.dumps(results, indent=1) + "\n")
    (args.out / "backends.md").write_text(markdown(results))
    print(markdown(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
