"""The tracking benchmark (``python benchmarks/run.py --suite tracking``): gains, Monte Carlo,
the default course planned with friction tracked on the rig's plant.

Three measurements, each returned as plain data (and drawn as a table by :func:`markdown`):

- ``gains``: :func:`cartpend_ocp.control.design` along the default course's plan (T = 6 s) at
  200 Hz, the first call (which builds the discretisation's functions) and the median of the
  repeats after it;
- ``monte_carlo``: ``runs`` runs of the rig's plant (``configs/plants/aau_rig.yaml``) along that
  plan, closed and open loop (2 x ``runs`` simulations), in one process as one vector and on two
  worker processes, wall and CPU time;
- ``friction`` (unless skipped): the default course planned with the rig's friction
  (``benchmarks/configs/course_friction.yaml``), its Monte Carlo on the rig's plant, closed and
  open loop, then ``--tighten`` rounds to 95 %, and the tightened plan validated on seeds the
  tightening never saw.
"""

from __future__ import annotations

import statistics
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import yaml

from cartpend_ocp.control import (
    design,
    geometry_of,
    monte_carlo,
    plant_spec,
    replan,
    success_of,
    tighten,
    tracking_settings,
)
from cartpend_ocp.scenario.loading import load_scenario, parse_scenario
from cartpend_ocp.solve.api import solve_scenario

ROOT = Path(__file__).resolve().parents[1]
COURSE = ROOT / "configs" / "obstacle_course.yaml"
RIG = ROOT / "configs" / "plants" / "aau_rig.yaml"
FRICTION = Path(__file__).resolve().parent / "configs" / "course_friction.yaml"
VALIDATION_SEEDS = (101, 202)


def on_rig(path: Path):
    """The scenario at ``path`` with the rig's ``plant:`` and ``tracking:`` sections."""
    data = yaml.safe_load(path.read_text())
    data.setdefault("name", path.stem)
    return parse_scenario({**data, **yaml.safe_load(RIG.read_text())})


def tracking(runs: int, seed: int, repeats: int, friction: bool) -> dict[str, Any]:
    """Every measurement of the module docstring."""
    scenario = on_rig(COURSE)
    solution = solve_scenario(load_scenario(COURSE))
    out = {"runs": runs, "seed": seed, "plan": {"final_time": solution.final_time}}
    out["gains"] = gains(scenario, solution, repeats)
    out["monte_carlo"] = monte_carlo_times(scenario, solution, runs, seed, repeats)
    if friction:
        out["friction"] = friction_course(runs, seed)
    return out


def gains(scenario, solution, repeats: int) -> dict[str, Any]:
    """Time of the gains along the plan: the first call and the median of ``repeats`` more."""
    model, settings = scenario.model.to_model(), tracking_settings(scenario.tracking)
    times = []
    for _ in range(repeats + 1):
        begin = time.perf_counter()
        table = design(solution.trajectory, model, scenario.limits.force, settings)
        times.append(time.perf_counter() - begin)
    return {
        "rows": table.rows,
        "rate": settings.rate,
        "first_seconds": times[0],
        "median_seconds": statistics.median(times[1:]),
        "seconds": times[1:],
    }


def monte_carlo_times(scenario, solution, runs: int, seed: int, repeats: int) -> dict[str, Any]:
    """Wall and CPU time of ``runs`` runs closed and open loop, here and on two processes."""
    model = scenario.model.to_model()
    settings = tracking_settings(scenario.tracking)
    table = design(solution.trajectory, model, scenario.limits.force, settings)
    args = (table, model, plant_spec(scenario.plant), geometry_of(scenario))
    options = {"runs": runs, "seed": seed, "success": success_of(scenario.tracking)}
    monte_carlo(*args, **{**options, "runs": 2})  # compile or load the plant's library
    rows, kept = {}, {}
    loops = (("one process", {}), ("one process, closed loop only", {"open_loop": False}))
    for name, extra in loops:
        walls, cpus = [], []
        for _ in range(repeats):
            wall, cpu = time.perf_counter(), time.process_time()
            kept[name] = monte_carlo(*args, **options, **extra)
            walls.append(time.perf_counter() - wall)
            cpus.append(time.process_time() - cpu)
        rows[name] = {"wall": walls, "cpu": cpus, "median_wall": statistics.median(walls)}
    mc = kept["one process"]
    with ProcessPoolExecutor(2, mp_context=get_context("spawn")) as pool:
        monte_carlo(*args, **{**options, "runs": 4}, executor=pool, jobs=2)  # workers started
        walls = []
        for _ in range(repeats):
            wall = time.perf_counter()
            pooled = monte_carlo(*args, **options, executor=pool, jobs=2)
            walls.append(time.perf_counter() - wall)
        rows["2 worker processes"] = {"wall": walls, "median_wall": statistics.median(walls)}
    assert (pooled.closed.final == mc.closed.final).all()  # the same runs
    return {
        "simulations": 2 * runs,
        "rows": table.rows,
        "substeps": _substeps(mc),
        "timings": rows,
        "closed_success": mc.rate("closed"),
        "open_success": mc.rate("open"),
    }


def _substeps(mc) -> int | None:
    from cartpend_ocp.control.plant import PlantParameters, stiffest, substeps_needed

    spec = mc.spec
    nominal = PlantParameters.of(load_scenario(COURSE).model.to_model())
    plant = stiffest(nominal, dict(spec.parameters), spec.smoothing)
    return spec.substeps or substeps_needed(plant, 0.005)


def friction_course(runs: int, seed: int) -> dict[str, Any]:
    """The default course planned with friction, tracked on the rig: as planned, tightened to
    95 % round by round, and the tightened plan on other seeds."""
    scenario = on_rig(FRICTION)
    begin = time.perf_counter()
    solution = solve_scenario(scenario)
    solve_seconds = time.perf_counter() - begin
    out = {
        "plan": {
            "status": solution.status,
            "seconds": solve_seconds,
            "objective": solution.objective,
            "intervals": len(solution.fractions),
            "max_defect": solution.verification.max_defect if solution.verification else None,
        }
    }
    if not solution.solved:
        return out
    physical, seen = geometry_of(scenario), []

    def evaluate(planned, plan, seed=seed):
        model = planned.model.to_model()
        settings = tracking_settings(planned.tracking)
        table = design(plan.trajectory, model, planned.limits.force, settings)
        spec, success = plant_spec(planned.plant), success_of(planned.tracking)
        seen.append(
            monte_carlo(table, model, spec, physical, runs=runs, seed=seed, success=success)
        )
        return seen[-1]

    begin = time.perf_counter()
    result = tighten(scenario, solution, evaluate, target=0.95, rounds=3, plan=replan)
    out["tighten_seconds"] = time.perf_counter() - begin
    out["rounds"] = [r.as_dict() for r in result.rounds]
    out["as_planned"] = _loops(seen[0])
    out["tightened"] = _loops(result.monte_carlo)
    out["validation"] = {
        str(other): _loops(evaluate(result.scenario, result.solution, seed=other))
        for other in VALIDATION_SEEDS
    }
    return out


def _loops(mc) -> dict[str, Any]:
    summary = mc.summary()
    return {
        loop: {
            "success_rate": summary[loop]["success_rate"],
            "failures": summary[loop]["failures"],
            "least_clearance": summary[loop]["least_clearance"]["p0"],
            "rail_margin": summary[loop]["rail_margin"]["p0"],
            "final_x_error_p100": summary[loop]["final_error"]["x"]["p100"],
        }
        for loop in ("closed_loop", "open_loop")
    }


# --- the report ------------------------------------------------------------------------------
def markdown(r: dict[str, Any]) -> str:
    """The tracking section of the benchmark report: targets, then the measurements."""
    rows = [[name, {True: "met", False: "NOT met"}[ok], text] for name, ok, text in targets(r)]
    parts = ["## Tracking (`cartpend-ocp track`)\n", _table(["target", "", "measured"], rows)]
    timings = r["monte_carlo"]["timings"]
    body = [
        [name, f"{row['median_wall']:.1f}", _cpu(row), len(row["wall"])]
        for name, row in timings.items()
    ]
    head = f"{r['runs']} runs ({r['monte_carlo']['substeps']} RK4 substeps per 5 ms period)"
    parts += [
        f"\n{head}: wall and CPU time [s], medians (CPU of this process only)\n",
        _table(["", "wall", "CPU", "repeats"], body),
    ]
    friction = r.get("friction")
    if friction and "rounds" in friction:
        parts += [
            "\nThe default course planned with friction, on the rig's plant\n",
            _friction_table(friction),
        ]
    return "\n".join(parts) + "\n"


def targets(r: dict[str, Any]):
    """Each target of the tracking issue: (name, met, measured)."""
    g = r["gains"]
    text = (
        f"{g['median_seconds']:.2f} s median ({g['rows']} rows; first {g['first_seconds']:.2f} s)"
    )
    yield "gains of a 6 s plan at 200 Hz <= 1 s", g["median_seconds"] <= 1.0, text
    timings = r["monte_carlo"]["timings"]
    best = min(row["median_wall"] for row in timings.values())
    here, pool = timings["one process"]["median_wall"], timings["2 worker processes"]["median_wall"]
    text = f"{here:.1f} s closed + open in one process; {pool:.1f} s on 2 workers"
    yield f"{r['runs']} Monte Carlo runs <= 60 s on 2 cores", best <= 60, text
    friction = r.get("friction")
    if friction and "tightened" in friction:
        planned = friction["as_planned"]["closed_loop"]["success_rate"]
        tight = friction["tightened"]["closed_loop"]["success_rate"]
        others = [v["closed_loop"]["success_rate"] for v in friction["validation"].values()]
        open_loop = friction["as_planned"]["open_loop"]["success_rate"]
        text = (
            f"as planned {100 * planned:.1f} %, after {len(friction['rounds']) - 1} tightening "
            f"round(s) {100 * tight:.1f} %, on other seeds "
            + ", ".join(f"{100 * o:.1f} %" for o in others)
            + f"; open loop {100 * open_loop:.1f} %"
        )
        name = "friction course on the rig's plant: closed loop >= 95 % of the runs"
        yield name, min(tight, *others) >= 0.95, text


def _friction_table(f: dict[str, Any]) -> str:
    plan = f["plan"]
    lines = [
        f"Plan: {plan['status']} in {plan['seconds']:.0f} s, objective {plan['objective']:.3f}, "
        f"{plan['intervals']} intervals after refinement, defect {plan['max_defect']:.2g}; "
        f"tightening {f['tighten_seconds']:.0f} s.\n"
    ]
    rows = []
    for number, r in enumerate(f["rounds"]):
        rows.append([
            number, f"[{r['rail'][0]:.4f}, {r['rail'][1]:.4f}]", f"{1000 * r['clearance']:.1f}",
            f"{r['objective']:.3f}", f"{100 * r['success_rate']:.1f}",
            f"{1000 * r['rail_quantile'][0]:.2f} / {1000 * r['rail_quantile'][1]:.2f}",
            f"{r['plan_seconds']:.1f}",
        ])  # fmt: skip
    header = ["round", "rail [m]", "clearance [mm]", "objective", "closed loop [%]",
              "5 % rail margins [mm]", "re-plan [s]"]  # fmt: skip
    lines.append(_table(header, rows))
    sets = [("as planned", f["as_planned"]), ("tightened", f["tightened"])]
    sets += [(f"tightened, seed {seed}", v) for seed, v in f["validation"].items()]
    body = []
    for name, loops in sets:
        for loop in ("closed_loop", "open_loop"):
            x = loops[loop]
            body.append([
                name, loop.replace("_", " "), f"{100 * x['success_rate']:.1f}",
                _mm(x["least_clearance"]), _mm(x["rail_margin"]), _mm(x["final_x_error_p100"]),
                ", ".join(f"{k} {v}" for k, v in x["failures"].items() if v),
            ])  # fmt: skip
    header = ["plan", "loop", "success [%]", "least clearance [mm]", "least rail margin [mm]",
              "largest final x error [mm]", "failures"]  # fmt: skip
    lines += ["", _table(header, body)]
    return "\n".join(lines)


def _mm(value: float | None) -> str:
    return "-" if value is None else f"{1000 * value:.2f}"


def _cpu(row: dict[str, Any]) -> str:
    return f"{statistics.median(row['cpu']):.1f}" if "cpu" in row else "-"


def _table(header: list[str], rows: list[list[Any]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + " --- |" * len(header)]
    return "\n".join(lines + ["| " + " | ".join(str(c) for c in row) + " |" for row in rows])
