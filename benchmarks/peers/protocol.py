"""One tool's first call and re-solves in this (fresh) process; prints one JSON line.

``python protocol.py TOOL INTERVALS [--preload] [--resolves R] [--variant V]``. TOOL is a module
of this folder with a ``Peer`` class (``opti_mx``, ``opti_expanded``, ``sx_nlpsol``, ``sx_map``,
``project``). Timed the same way for every tool:

* ``imports``: importing the tool's module (CasADi, and the package for ``project``) and, for
  ``--preload``, loading the Ipopt plugin with a one-variable solve; with ``--preload`` the
  first call's timer starts after both (excluded), else before both (included);
* ``first``: build and first solve, from the straight line, the pole mass nominal;
* ``cold``: ``R`` re-solves of the built solver, each with the pole mass changed and from the
  straight line;
* ``warm``: ``R`` re-solves, each with the pole mass changed, from the previous solution's
  primal-dual point with Ipopt's warm-start options (their solver built and used once, untimed,
  before).
"""

from __future__ import annotations

import time

BEGIN = time.perf_counter()

import argparse  # noqa: E402
import importlib  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("tool")
    parser.add_argument("intervals", type=int)
    parser.add_argument("--preload", action="store_true")
    parser.add_argument("--resolves", type=int, default=5)
    parser.add_argument("--variant", default="default")
    args = parser.parse_args()
    module = importlib.import_module(args.tool)
    from kelly import POLE_MASS

    if args.preload:
        preload()
    imported = time.perf_counter()
    start = imported if args.preload else BEGIN
    options = {"variant": args.variant} if args.tool == "project" else {}
    cpu = time.process_time()
    built = time.perf_counter()
    peer = module.Peer(args.intervals, **options)
    build = time.perf_counter() - built
    solved = time.perf_counter()
    result, iterations, objective, success = peer.solve(POLE_MASS)
    done = time.perf_counter()
    out = {
        "tool": args.tool,
        "variant": args.variant,
        "intervals": args.intervals,
        "preload": args.preload,
        "imports": imported - BEGIN,
        "first": done - start,
        "first_cpu": time.process_time() - cpu,
        "build": build,
        "first_solve": done - solved,
        "iterations": iterations,
        "objective": objective,
        "success": success,
        "project": dict(getattr(peer, "seconds", {})),
    }
    out["cold"] = resolves(peer, args.resolves, POLE_MASS, warm=False, first=result)
    out["warm"] = resolves(peer, args.resolves, POLE_MASS, warm=True, first=result)
    print(json.dumps(out))


def preload() -> None:
    """Load the Ipopt plugin (and with it Ipopt and MUMPS) by a one-variable solve."""
    import casadi as ca

    x = ca.SX.sym("x")
    solver = ca.nlpsol("preload", "ipopt", {"x": x, "f": (x - 1) ** 2},
                       {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes"}})  # fmt: skip
    solver(x0=0)


def resolves(peer, count: int, mass: float, *, warm: bool, first) -> dict:
    """``count`` timed re-solves, the pole mass 1 %, 2 %... heavier each."""
    previous = first
    if warm:
        peer.use(True)
        previous, *_ = peer.solve(mass * 1.005, _point(previous))  # builds the warm solver
    times, cpu, iterations, objectives, ours = [], [], [], [], []
    for i in range(count):
        begin, clock = time.perf_counter(), time.process_time()
        result, its, objective, success = peer.solve(
            mass * (1 + 0.01 * (i + 1)), _point(previous) if warm else None
        )
        times.append(time.perf_counter() - begin)
        cpu.append(time.process_time() - clock)
        iterations.append(its), objectives.append(objective)
        ours.append(dict(getattr(peer, "seconds", {})))
        if warm:
            previous = result
    return {
        "median": statistics.median(times),
        "low": min(times),
        "high": max(times),
        "cpu_median": statistics.median(cpu),
        "iterations": iterations,
        "objectives": objectives,
        "project": ours,
    }


def _point(result):
    """What a peer's ``solve(previous=)`` takes: the result itself, or the package's iterate."""
    return getattr(result, "iterate", result)


if __name__ == "__main__":
    main()
