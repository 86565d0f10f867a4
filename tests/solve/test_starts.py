"""Several starts (``solver.starts``): which are planned, which is kept, what is recorded."""

from __future__ import annotations

import json
import math
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from cartpend_ocp.scenario.loading import load_scenario
from cartpend_ocp.solve import starts
from cartpend_ocp.solve.api import solve_scenario
from cartpend_ocp.solve.context import Budget, SolveContext
from cartpend_ocp.solve.guess import make_guess, mirrored_guess
from cartpend_ocp.solve.result import Solution
from cartpend_ocp.solve.starts import SharedDeadline, best_start, plan_starts, start_pool
from cartpend_ocp.solve.summary import summarise

CONFIGS = Path(__file__).resolve().parents[2] / "configs"


def _load(name, **changes):
    return load_scenario(CONFIGS / name).with_changes(**changes)


def test_plan_begins_with_the_request_then_the_shorter_starts_and_differs():
    """On the course the requested warm start comes first, then the named ones made for 0.7
    of the nominal duration, then the continuation's own fallbacks (the other named warm
    starts, the homotopy); every planned start differs; ``count`` caps the plan."""
    course = _load("obstacle_course.yaml")
    plan = plan_starts(course, 64)
    names = [s.name for s in plan]
    early = ["linear x0.7", "analytic x0.7", "pumping x0.7"]
    assert names[:7] == ["analytic", *early, "pumping", "linear", "homotopy"]
    assert len(set(names)) == len(names) >= 20
    assert "pumping mirrored x0.7" in names and "linear mirrored" not in names
    assert [s.name for s in plan_starts(course, 4, "pumping")] == ["pumping", *early]
    assert [s.name for s in plan_starts(course, 3)] == ["analytic", *early[:2]]
    duration = {s.name: starts._duration(course, s) for s in plan}
    bounds = course.task.duration
    assert duration["linear x0.7"] == pytest.approx(
        max(0.7 * (bounds.min + bounds.max) / 2, bounds.min)
    )
    assert duration["linear x0.7"] < duration["linear"]


def test_plan_leaves_out_starts_that_cannot_differ():
    """Kelly has a fixed duration (no time-scaled starts), a goal angle other than the
    start's (no mirrored ones) and no obstacles (no homotopy): three starts at most."""
    kelly = _load("kelly_swingup.yaml")
    assert [s.name for s in plan_starts(kelly, 20)] == ["linear", "analytic", "pumping"]


def test_mirrored_guess_swings_the_other_way():
    """theta - theta0 changes sign, the cart's path is kept, mirroring twice gives the guess."""
    course = _load("obstacle_course.yaml")
    guess = make_guess(course, "pumping")
    once = mirrored_guess(course, guess)
    theta0 = course.task.start.theta
    assert np.allclose(once.states[:, 1] - theta0, -(guess.states[:, 1] - theta0))
    assert np.array_equal(once.states[:, [0, 2]], guess.states[:, [0, 2]])
    assert np.allclose(mirrored_guess(course, once).states, guess.states)


def _solution(status, objective):
    return Solution(status, "", objective=objective)


def test_best_start_is_the_least_verified_objective():
    """Unverified solutions never win, however low; equal objectives keep the earlier start;
    none verified gives None."""
    solutions = [
        _solution("failed", 1.0),
        _solution("solved", 5.0),
        None,
        _solution("solved", 3.0),
        _solution("solved", 3.0 * (1 + 1e-12)),
        _solution("max_iter", 0.5),
    ]
    assert best_start(solutions) == 3
    assert best_start(solutions[:3]) == 1
    assert best_start([_solution("failed", 1.0), None]) is None


def test_a_shared_deadline_stops_the_budget(tmp_path):
    """Unset, the deadline never passes; set in the past it does, and a budget that asks it
    counts as used up."""
    with SharedDeadline.created() as deadline:
        assert not deadline.passed()
        budget = Budget(100.0, 10.0, stop=deadline.passed)
        assert not budget.exhausted
        deadline.set(time.time() - 1.0)
        assert deadline.passed() and budget.exhausted
        path = Path(deadline.path)
    assert not path.exists()


@pytest.fixture(scope="module")
def transfer():
    """The shipped transfer without obstacles, three starts (a few tenths of a second each)."""
    return _load("no_obstacles.yaml", solver={"starts": 3})


@pytest.fixture(scope="module")
def patient():
    """No cut after the first start (:data:`starts.PATIENCE` infinite): results that do not
    depend on timing."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(starts, "PATIENCE", math.inf)
        yield


@pytest.fixture(scope="module")
def transfer_starts(transfer, patient):
    return solve_scenario(transfer)


def test_starts_keep_the_best_verified_and_record_every_start(transfer, transfer_starts):
    """Every planned start is recorded (name, status, objective, iterations, seconds); the
    result is the verified start of least objective, and each record's objective is what
    that start alone reaches."""
    solution = transfer_starts
    records = solution.starts
    assert [r.name for r in records] == [s.name for s in plan_starts(transfer, 3)]
    assert all(r.seconds > 0 and r.iterations > 0 for r in records)
    verified = [r for r in records if r.status == "solved"]
    assert solution.solved and verified
    assert solution.objective == min(r.objective for r in verified)
    second = plan_starts(transfer, 3)[1]
    alone, _ = starts.solve_start(transfer, second, SolveContext.start(transfer))
    assert alone.objective == pytest.approx(records[1].objective, rel=1e-9)
    body = json.loads(json.dumps(summarise(transfer, solution, None)))
    assert [s["name"] for s in body["starts"]] == [r.name for r in records]
    assert set(body["starts"][0]) >= {"name", "status", "objective", "iterations", "seconds"}


def test_worker_processes_give_the_same_starts(transfer, transfer_starts, patient):
    """The starts solved on a pool of worker processes reach the same objectives as one
    after another here."""
    with start_pool(transfer) as pool:
        assert isinstance(pool, ProcessPoolExecutor)
        pooled = solve_scenario(transfer, executor=pool)
    assert [r.name for r in pooled.starts] == [r.name for r in transfer_starts.starts]
    for ours, theirs in zip(pooled.starts, transfer_starts.starts, strict=True):
        assert ours.status == theirs.status
        assert ours.objective == pytest.approx(theirs.objective, rel=1e-9)
    assert pooled.objective == pytest.approx(transfer_starts.objective, rel=1e-9)


def test_the_other_starts_end_at_the_patience_deadline(transfer, monkeypatch):
    """Once the first start is verified, the others must end by PATIENCE times its wall time:
    with PATIENCE 1 none may begin, each is recorded as not run, and the first is kept."""
    monkeypatch.setattr(starts, "PATIENCE", 1.0)
    solution = solve_scenario(transfer)
    first, *others = solution.starts
    assert first.status == "solved" and solution.objective == first.objective
    assert others and all(r.status == "failed" and r.seconds == 0 for r in others)
    assert all(r.message.startswith("not run") for r in others)


def test_one_start_is_the_continuation():
    """``starts: 1`` (the default) runs the continuation: no start records, no pool."""
    transfer = _load("no_obstacles.yaml")
    assert transfer.solver.starts == 1 and start_pool(transfer) is None
    solution = solve_scenario(transfer)
    assert solution.solved and solution.starts == ()
    assert [a.name for a in solution.attempts] == ["linear"]


def test_cli_solve_records_every_start(tmp_path):
    """``cartpend-ocp solve`` with ``starts: 2`` (its own pool of worker processes) writes one
    record per start into summary.json and keeps the verified one of least objective."""
    import subprocess
    import sys

    import yaml

    scenario = _load("no_obstacles.yaml", solver={"starts": 2}, ocp={"intervals": 30})
    path = tmp_path / "transfer.yaml"
    path.write_text(yaml.safe_dump(scenario.to_dict()))
    command = [sys.executable, "-m", "cartpend_ocp", "solve", str(path), "--out", str(tmp_path),
               "--no-plots"]  # fmt: skip
    done = subprocess.run(command, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    summary = json.loads((tmp_path / scenario.name / "summary.json").read_text())
    records = summary["starts"]
    assert [r["name"] for r in records] == ["linear", "linear x0.7"]
    solved = [r["objective"] for r in records if r["status"] == "solved"]
    assert summary["objective"] in solved  # the least, or an earlier one equal to it
    assert summary["objective"] == pytest.approx(min(solved), rel=1e-9)


def test_a_start_stopped_by_the_starts_deadline_says_so():
    """Ipopt stopped by the budget's ``stop`` (the starts' deadline) is not said to be out of
    the time budget, and one stopped by the budget's own deadline is."""
    from cartpend_ocp.solve.single import _status

    stats = {"return_status": "User_Requested_Stop"}
    by_starts = _status(stats, None, stopped=True)
    by_budget = _status(stats, None, stopped=False)
    assert by_starts == ("failed", "Ipopt was stopped: the starts' deadline passed")
    assert by_budget[0] == "failed" and "time budget" in by_budget[1]
