"""The same scenario gives the same trajectory, and every summary.json tells the truth.

Two tiny scenarios (a transfer, and the obstacle course) are solved by ``cartpend-ocp solve``
in two separate processes and by ``cartpend-ocp batch`` with one and with two workers; every
``trajectory.csv`` must agree to 1e-9. So must sweeps of both solved by a batch whose worker
processes reuse their built solvers run after run (one worker, two) and by one with a fresh
process per run; and the transfer's sweep solved in neighbour chains (each run from the last
solved run of its chain) must agree to 1e-9 between one and two workers. Each batch run's
summary is then checked against its ``trajectory.csv`` by an independent re-simulation: each
interval integrated from its node under the CSV's piecewise-constant force
(:func:`cartpend_ocp.physics.simulation.integrate_interval`), the rail, the force and the
rod's distance to the obstacles checked on the simulated path.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from run_support import course, small, write_yaml

from cartpend_ocp.check.verification import DEFAULT_TOLERANCES as TOL
from cartpend_ocp.physics.obstacles import rod_distance
from cartpend_ocp.physics.simulation import integrate_interval
from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.runs.batch import run_batch
from cartpend_ocp.scenario.loading import load_scenario
from cartpend_ocp.scenario.sweep import collect_runs

SUBSTEPS = 8
"""Simulated points per interval for the dense checks."""


def cli(*args: str) -> subprocess.CompletedProcess:
    command = [sys.executable, "-m", "cartpend_ocp", *args]
    return subprocess.run(command, capture_output=True, text=True, timeout=120)


def scenario_files(folder: Path) -> list[Path]:
    folder.mkdir()
    transfer = small(name="transfer", ocp={"intervals": 12, "warm_start": "linear"})
    obstacle = course()
    obstacle.update(name="course", ocp={"intervals": 16, "degree": 3})
    return [
        write_yaml(folder / "transfer.yaml", transfer),
        write_yaml(folder / "course.yaml", obstacle),
    ]


@pytest.fixture(scope="module")
def solved(tmp_path_factory) -> dict[str, Path]:
    """Run directories by how they were made: ``solve-1``, ``solve-2``, ``batch-1``, ``batch-2``."""
    root = tmp_path_factory.mktemp("determinism")
    files = scenario_files(root / "scenarios")
    outs = {}
    for k in (1, 2):
        outs[f"solve-{k}"] = root / f"solve-{k}"
        for file in files:
            result = cli("solve", str(file), "--out", str(outs[f"solve-{k}"]), "--no-plots")
            assert result.returncode == 0, result.stdout + result.stderr
        outs[f"batch-{k}"] = root / f"batch-{k}"
        command = ["batch", str(root / "scenarios"), "--out", str(outs[f"batch-{k}"])]
        result = cli(*command, "--workers", str(k), "--no-plots", "--no-progress")
        assert result.returncode == 0, result.stdout + result.stderr
    return outs


@pytest.mark.parametrize("name", ["transfer", "course"])
def test_same_trajectory_run_to_run_and_for_any_workers(solved, name):
    reference = np.loadtxt(solved["solve-1"] / name / "trajectory.csv", delimiter=",", skiprows=1)
    for how in ("solve-2", "batch-1", "batch-2"):
        other = np.loadtxt(solved[how] / name / "trajectory.csv", delimiter=",", skiprows=1)
        assert other.shape == reference.shape
        np.testing.assert_allclose(other, reference, rtol=0, atol=1e-9, err_msg=how)


@pytest.fixture(scope="module")
def reused(tmp_path_factory) -> dict[str, Path]:
    """Sweeps of both scenarios by batches: ``one``/``two`` workers reusing their solvers,
    ``fresh`` (a new process per run), and ``chain-1``/``chain-2`` (the transfer's sweep alone,
    in neighbour chains of two runs, one and two workers)."""
    root = tmp_path_factory.mktemp("reuse")
    transfer, obstacle = scenario_files(root / "scenarios")
    sweeps = {
        transfer: {"model.pendulum_mass": [0.1, 0.2, 0.3]},
        obstacle: {"model.pendulum_mass": [0.2, 0.21]},
    }
    for file, sweep in sweeps.items():
        data = yaml.safe_load(file.read_text())
        write_yaml(file, {**data, "sweep": sweep})
    runs = collect_runs([root / "scenarios"])
    outs = {}
    plain = {"warm_start": "own"}
    chained = {"warm_start": "neighbour", "chain_length": 2}
    for how, workers, reuse, start in (
        ("one", 1, True, plain),
        ("two", 2, True, plain),
        ("fresh", 2, False, plain),
        ("chain-1", 1, True, chained),
        ("chain-2", 2, True, chained),
    ):
        outs[how] = root / how
        todo = [r for r in runs if start is plain or r.name.startswith("transfer")]
        result = run_batch(todo, outs[how], workers, plots=False, reuse_workers=reuse, **start)
        assert result.all_solved, [(o.run.name, o.status) for o in result.outcomes]
    return outs


def test_a_reused_solver_gives_the_same_trajectory_as_a_fresh_one(reused):
    runs = sorted(p.name for p in reused["fresh"].iterdir() if (p / "summary.json").exists())
    assert len(runs) == 5
    pids = {
        json.loads((reused["one"] / r / "summary.json").read_text())["run"]["pid"] for r in runs
    }
    assert len(pids) == 1  # one worker process solved them all, in two groups
    for name in runs:
        fresh = np.loadtxt(reused["fresh"] / name / "trajectory.csv", delimiter=",", skiprows=1)
        for how in ("one", "two"):
            other = np.loadtxt(reused[how] / name / "trajectory.csv", delimiter=",", skiprows=1)
            assert other.shape == fresh.shape
            np.testing.assert_allclose(other, fresh, rtol=0, atol=1e-9, err_msg=f"{how} {name}")
    later = [json.loads((reused["one"] / r / "summary.json").read_text()) for r in runs]
    assert sum(s["build_seconds"] == 0.0 for s in later) >= 2  # built solvers were reused


def test_neighbour_chains_give_the_same_trajectories_for_any_workers(reused):
    runs = sorted(p.name for p in reused["chain-1"].iterdir() if (p / "summary.json").exists())
    assert len(runs) == 3
    starts = []
    for name in runs:
        one = np.loadtxt(reused["chain-1"] / name / "trajectory.csv", delimiter=",", skiprows=1)
        two = np.loadtxt(reused["chain-2"] / name / "trajectory.csv", delimiter=",", skiprows=1)
        assert one.shape == two.shape
        np.testing.assert_allclose(two, one, rtol=0, atol=1e-9, err_msg=name)
        fresh = np.loadtxt(reused["fresh"] / name / "trajectory.csv", delimiter=",", skiprows=1)
        np.testing.assert_allclose(one, fresh, rtol=0, atol=1e-4, err_msg=name)  # same optimum
        summaries = [json.loads((reused[h] / name / "summary.json").read_text()) for h in
                     ("chain-1", "chain-2")]  # fmt: skip
        assert summaries[0]["warm_start"] == summaries[1]["warm_start"]
        assert summaries[0]["iterations"] == summaries[1]["iterations"]
        starts.append(summaries[0]["warm_start"])
    assert starts == ["linear", "neighbour", "linear"]  # chains [0.1, 0.2], [0.3]


def resimulated(scenario, trajectory: Trajectory) -> tuple[np.ndarray, np.ndarray]:
    """Interval defects (N,) and the simulated states (N * SUBSTEPS + 1, 4) between nodes."""
    model = scenario.model.to_model()
    defects, dense = [], []
    for k in range(trajectory.t.size - 1):
        state, force = trajectory.states[k], float(trajectory.force[k])
        step = (trajectory.t[k + 1] - trajectory.t[k]) / SUBSTEPS
        for _ in range(SUBSTEPS):
            dense.append(state)
            state = integrate_interval(model, state, force, step)
        defects.append(np.max(np.abs(state - trajectory.states[k + 1])))
    dense.append(trajectory.states[-1])
    return np.array(defects), np.array(dense)


def independent_check(run: Path) -> dict[str, float | bool]:
    scenario = load_scenario(run / "config.yaml")
    trajectory = Trajectory.read_csv(run / "trajectory.csv")
    defects, dense = resimulated(scenario, trajectory)
    low, high = scenario.limits.rail
    length = scenario.model.rod_length
    distances = [rod_distance(o, length, dense) for o in scenario.obstacles.shapes()]
    figures = {
        "max_defect": float(defects.max()),
        "rail_margin": float(np.min(np.minimum(dense[:, 0] - low, high - dense[:, 0]))),
        "max_abs_force": float(np.abs(trajectory.force).max()),
        "min_clearance": float(np.min(distances)) if distances else np.inf,
    }
    figures["holds"] = (
        figures["max_defect"] <= TOL.defect
        and figures["rail_margin"] >= -TOL.rail
        and figures["max_abs_force"] <= scenario.limits.force + TOL.force
        and figures["min_clearance"] >= scenario.obstacles.clearance - 2 * TOL.clearance
    )
    return figures


def test_every_summary_agrees_with_an_independent_resimulation(solved):
    runs = sorted(p for p in solved["batch-2"].iterdir() if (p / "summary.json").exists())
    assert [p.name for p in runs] == ["course", "transfer"]
    for run in runs:
        summary = json.loads((run / "summary.json").read_text())
        mine = independent_check(run)
        assert summary["status"] != "solved" or mine["holds"], (run.name, mine)
        assert summary["verification"]["max_defect"] == pytest.approx(mine["max_defect"], abs=1e-6)
        assert summary["max_abs_force"] == pytest.approx(mine["max_abs_force"], abs=1e-9)
        if summary["min_clearance"] is not None:  # null without obstacles
            assert summary["min_clearance"] == pytest.approx(mine["min_clearance"], abs=1e-3)
