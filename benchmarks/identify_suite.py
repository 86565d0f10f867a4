"""The identification benchmark (``python benchmarks/run.py --suite identify [--quick]``).

Four measurements against the identification's targets, each returned as plain data (and drawn
as tables by :func:`markdown`):

- ``design``: ``cartpend-ocp excite``'s design for 20 s on the default course's prior (its
  frictions 0, so typical ones filled in), with the compiled information gradient; the
  predicted standard deviations over those of the plain multisine of the same power (target
  for the cart's Coulomb friction: at most 0.5), on the prior and on the hidden plant;
- ``accuracy``: logs of 20 s at 200 Hz of the synthetic rig (a near-sign Coulomb friction,
  smoothing 1e-4; encoders of 4096 counts per turn and 0.02 mm; noise drawn in 0.1-0.2 mm and
  0.5-1 mrad) under the design and under the multisine, identified with the defaults: the
  largest error per parameter against its target, how often ``ci95`` and ``ci95_total`` hold
  the truth, and the wall and CPU seconds per log (target: at most 15 s on 2 cores), once with
  CasADi's virtual machine (the default) and once compiled;
- ``calibration``: logs of 2 s whose plant is the estimator's model (smoothing 0.01, gaussian
  noise): how often each 95 % interval holds the truth (target 90-99 %);
- ``compile``: the first compile of the fit's interval derivatives in an empty cache, and
  loading them from the index after.
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from cartpend_ocp.identify.api import IdentifySettings, identify
from cartpend_ocp.identify.discrete import PARAMETERS, SEED_ESTIMATED, parameter_vector
from cartpend_ocp.identify.estimate import ProblemCache
from cartpend_ocp.identify.excite import ExcitationSettings, design_excitation
from cartpend_ocp.identify.information import predict
from cartpend_ocp.identify.rig import (
    ACCURACY_TARGETS,
    IDEAL_SENSORS,
    Rig,
    Sensors,
    hidden_model,
    random_plant,
    run_rig,
    sample_times,
)
from cartpend_ocp.scenario.loading import load_scenario

ROOT = Path(__file__).resolve().parents[1]
COURSE = ROOT / "configs" / "obstacle_course.yaml"
PLANS = {
    "full": {"logs": 10, "jit_logs": 5, "calibration_logs": 200, "design_iterations": 200},
    "quick": {"logs": 2, "jit_logs": 1, "calibration_logs": 20, "design_iterations": 40},
}


def identification(mode: str) -> dict[str, Any]:
    """Every measurement of the module docstring, at the plan of ``mode``."""
    plan = PLANS[mode]
    scenario = load_scenario(COURSE)
    excitation = design(scenario, plan["design_iterations"])
    profiles = {"design": excitation.force, "multisine": excitation.reference_force}
    start = excitation.start
    rows = [
        accuracy(scenario, excitation.t, profiles[name], start, name, logs, jit)
        for jit, logs in ((False, plan["logs"]), (True, plan["jit_logs"]))
        for name in profiles
    ]
    return {
        "design": _design_figures(scenario, excitation),
        "accuracy": rows,
        "calibration": calibration(scenario, plan["calibration_logs"]),
        "compile": compile_times(),
        "load_average": list(os.getloadavg()),
    }


def design(scenario, iterations: int):
    """The 20 s design on the scenario's prior, compiled (:func:`design_excitation`)."""
    settings = ExcitationSettings(duration=20.0, max_iter=iterations, jit=True)
    limits = scenario.limits
    return design_excitation(scenario.model.to_model(), tuple(limits.rail), limits.force, settings)


def _design_figures(scenario, excitation) -> dict[str, Any]:
    plant = hidden_model(scenario.model.to_model(), 0.01)
    names = excitation.design.names
    on_plant = [
        predict(plant, excitation.t, force, excitation.start, names)
        for force in (excitation.force, excitation.reference_force)
    ]
    ratio_on_plant = on_plant[0].std / on_plant[1].std
    return {
        **{k: v for k, v in excitation.to_json().items() if k != "start"},
        "std_ratio_on_plant": dict(zip(names, ratio_on_plant.tolist(), strict=True)),
    }


def accuracy(scenario, t, force, start, profile: str, logs: int, jit: bool) -> dict[str, Any]:
    """``logs`` identifications of 20 s logs of the near-sign rig under ``force``."""
    plant = hidden_model(scenario.model.to_model(), 1e-4)
    truth = dict(zip(PARAMETERS, parameter_vector(plant), strict=True))
    settings, cache = IdentifySettings(jit=jit), ProblemCache()
    errors, z, inside, inside_total, wall, cpu, statuses = [], [], [], [], [], [], []
    for seed in range(logs):
        rng = np.random.default_rng(500 + seed)
        sensors = Sensors(
            x_noise=rng.uniform(0.1e-3, 0.2e-3), theta_noise=rng.uniform(0.5e-3, 1e-3)
        )
        log = run_rig(Rig(plant, sensors), t, force, start, seed=seed).log
        began, began_cpu = time.perf_counter(), time.process_time()
        result = identify(log, scenario, settings, cache)
        wall.append(time.perf_counter() - began)
        cpu.append(time.process_time() - began_cpu)
        statuses.append(result.status)
        errors.append([e.value / truth[e.name] - 1 for e in result.estimates])
        z.append([abs(e.value - truth[e.name]) / e.std for e in result.estimates])
        inside.append([e.ci95[0] <= truth[e.name] <= e.ci95[1] for e in result.estimates])
        total = [e.to_dict()["ci95_total"] for e in result.estimates]
        inside_total.append(
            [lo <= truth[e.name] <= hi for e, (lo, hi) in zip(result.estimates, total, strict=True)]
        )
    worst = np.max(np.abs(errors), axis=0)
    return {
        "profile": profile,
        "jit": jit,
        "logs": logs,
        "identified": statuses.count("identified"),
        "max_error": dict(zip(SEED_ESTIMATED, worst.tolist(), strict=True)),
        "targets_met": bool(np.all(worst <= np.array(list(ACCURACY_TARGETS.values())))),
        "median_abs_z": dict(zip(SEED_ESTIMATED, np.median(z, axis=0).tolist(), strict=True)),
        "ci95_coverage": float(np.mean(inside)),
        "ci95_total_coverage": float(np.mean(inside_total)),
        "wall_seconds": _spread(wall),
        "cpu_seconds": _spread(cpu),
        "first_wall_seconds": wall[0],
    }


def calibration(scenario, logs: int, duration: float = 2.0) -> dict[str, Any]:
    """Coverage of the 95 % intervals when the plant is the estimator's model (the test's)."""
    nominal, smoothing = scenario.model.to_model(), 0.01
    settings = IdentifySettings(
        smoothing=smoothing, validate_fraction=0.0, allow_off_rail=True, smoothing_check=False
    )
    t, cache, inside = sample_times(duration), ProblemCache(), []
    began = time.perf_counter()
    for i in range(logs):
        rng = np.random.default_rng(1000 + i)
        plant = random_plant(nominal, rng, smoothing)
        force = _random_multisine(t, rng)
        log = run_rig(Rig(plant, IDEAL_SENSORS), t, force, [0.0, np.pi, 0.0, 0.0], seed=i).log
        result = identify(log, scenario, settings, cache)
        truth = parameter_vector(plant)
        inside.append(
            [e.ci95[0] <= truth[PARAMETERS.index(e.name)] <= e.ci95[1] for e in result.estimates]
        )
    coverage = np.mean(inside, axis=0)
    return {
        "logs": logs,
        "duration": duration,
        "coverage": dict(zip(SEED_ESTIMATED, coverage.tolist(), strict=True)),
        "pooled": float(np.mean(inside)),
        "seconds": time.perf_counter() - began,
    }


def _random_multisine(t: np.ndarray, rng: np.random.Generator, rms: float = 2.5) -> np.ndarray:
    freqs = np.arange(1, 30) * 0.2
    phases = rng.uniform(0, 2 * np.pi, freqs.size)
    force = np.sin(2 * np.pi * freqs[None, :] * t[:, None] + phases[None, :]).sum(axis=1)
    return force * rms / np.std(force)


COMPILE = """
import time
from cartpend_ocp.identify.derivatives import local_functions
from cartpend_ocp.identify.discrete import SEED_ESTIMATED
began = time.perf_counter()
local_functions(SEED_ESTIMATED, 4, True)
print(time.perf_counter() - began)
"""


def compile_times() -> dict[str, float]:
    """The first compile of the fit's interval functions in an empty cache, then a load."""
    with tempfile.TemporaryDirectory() as folder:
        env = {**os.environ, "CARTPEND_OCP_CACHE": folder}
        seconds = [
            float(
                subprocess.run(
                    [sys.executable, "-c", COMPILE],
                    env=env,
                    capture_output=True,
                    text=True,
                    check=True,
                ).stdout.split()[-1]
            )
            for _ in range(2)
        ]
    return {"first": seconds[0], "loaded": seconds[1]}


def _spread(values: list[float]) -> dict[str, float]:
    return {"median": statistics.median(values), "max": max(values), "min": min(values)}


def markdown(result: dict[str, Any]) -> str:
    """The suite's tables."""
    design = result["design"]
    lines = [
        "## Excitation design (20 s, on the course's prior)",
        "",
        f"{design['solver_status']} after {design['iterations']} iterations, "
        f"{design['seconds']:.0f} s, {design['rms_force']:.2f} N rms; "
        f"rail margins {', '.join(f'{1000 * m:.0f}' for m in design['rail_margins'])} mm.",
        "",
        "| parameter | std ratio design / multisine (prior) | on the hidden plant |",
        "| --- | --- | --- |",
    ]
    for name, ratio in design["std_ratio"].items():
        lines.append(f"| {name} | {ratio:.3f} | {design['std_ratio_on_plant'][name]:.3f} |")
    lines += [
        "",
        "## Accuracy and time on 20 s logs of the near-sign rig",
        "",
        "| profile | compiled | logs | identified | largest error (M, b_cv, b_cc, b_pv, b_pc) "
        "| targets | median error / std | ci95 / ci95_total cover | wall s median (max) "
        "| CPU s median (max) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for row in result["accuracy"]:
        errors = ", ".join(f"{100 * e:.2f} %" for e in row["max_error"].values())
        lines.append(
            f"| {row['profile']} | {'yes' if row['jit'] else 'no'} | {row['logs']} "
            f"| {row['identified']} | {errors} | {'met' if row['targets_met'] else 'NOT met'} "
            f"| {', '.join(f'{v:.0f}' for v in row['median_abs_z'].values())} "
            f"| {100 * row['ci95_coverage']:.0f} % / {100 * row['ci95_total_coverage']:.0f} % "
            f"| {row['wall_seconds']['median']:.1f} ({row['wall_seconds']['max']:.1f}) "
            f"| {row['cpu_seconds']['median']:.1f} ({row['cpu_seconds']['max']:.1f}) |"
        )
    calibration = result["calibration"]
    shown = ", ".join(f"{100 * c:.0f} %" for c in calibration["coverage"].values())
    compile_ = result["compile"]
    lines += [
        "",
        "## Calibration (plant = the estimator's model)",
        "",
        f"{calibration['logs']} logs of {calibration['duration']:g} s: each 95 % interval held "
        f"the truth in {shown} of the logs (M, b_cv, b_cc, b_pv, b_pc), "
        f"{100 * calibration['pooled']:.1f} % pooled; {calibration['seconds']:.0f} s.",
        "",
        "## Compiling",
        "",
        f"The fit's interval functions: first compile {compile_['first']:.0f} s, loaded from "
        f"the index after in {compile_['loaded']:.2f} s.",
        "",
    ]
    return "\n".join(lines)
