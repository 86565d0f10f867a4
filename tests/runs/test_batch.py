"""Batches: runs in reused workers, failures kept to their run, resume, Dask."""

from __future__ import annotations

import contextlib
import csv
import json
import logging
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import pytest
from run_support import (
    batch_process,
    misbehaving_solve,
    raising_solve,
    real_solve,
    small,
    sweep_file,
    write_yaml,
)

from cartpend_ocp.runs.batch import run_batch
from cartpend_ocp.runs.plan import Plan, neighbour_chains, structure_key
from cartpend_ocp.runs.rundir import read_summary
from cartpend_ocp.scenario.loading import parse_scenario
from cartpend_ocp.scenario.sweep import collect_runs, load_runs

TIMING = {"seconds", "solve_seconds"}


def rows(path: Path) -> list[dict[str, str]]:
    with path.open() as f:
        return list(csv.DictReader(f))


def complete_runs(out: Path) -> dict[str, int]:
    """Run directories under ``out`` with the inode of their summary.json."""
    found = {}
    for path in out.iterdir():
        if path.is_dir() and not path.name.startswith(".") and (path / "summary.json").exists():
            found[path.name] = (path / "summary.json").stat().st_ino
    return found


def hidden(out: Path) -> list[str]:
    return [p.name for p in out.iterdir() if p.name.startswith(".")]


@pytest.fixture(scope="module")
def sweep(tmp_path_factory) -> Path:
    return sweep_file(tmp_path_factory.mktemp("sweep"))


@pytest.fixture(scope="module")
def local_batch(sweep: Path, tmp_path_factory):
    out = tmp_path_factory.mktemp("local")
    result = run_batch(collect_runs([sweep]), out, 2, solve_fn=real_solve, plots=False)
    return out, result


def test_the_table_is_written_whatever_ends_the_batch(local_batch, sweep, tmp_path, monkeypatch):
    import cartpend_ocp.runs.batch as batch

    out = tmp_path / "out"
    shutil.copytree(local_batch[0], out)
    (out / "summary.csv").unlink()

    def broken(*args, **kwargs):
        raise RuntimeError("a failure while the runs were solved")

    monkeypatch.setattr(batch, "_execute", broken)
    with pytest.raises(RuntimeError):
        run_batch(collect_runs([sweep]), out, 1, plots=False)
    assert len(rows(out / "summary.csv")) == 6 and hidden(out) == []


def test_every_run_is_written_and_summarised(local_batch):
    out, result = local_batch
    assert result.total == 6 and result.all_solved and not result.interrupted
    assert len(complete_runs(out)) == 6 and hidden(out) == []
    table = rows(out / "summary.csv")
    assert [r["name"] for r in table] == [
        run.name for run in load_runs(result.outcomes[0].run.source)
    ]
    for row in table:
        summary = read_summary(out / row["name"])
        assert row["status"] == summary["status"] == "solved"
        assert float(row["final_time"]) == summary["final_time"]
        assert float(row["objective"]) == summary["objective"]
        assert int(row["iterations"]) == summary["iterations"]
        assert float(row["model.pendulum_mass"]) == summary["run"]["sweep"]["model.pendulum_mass"]
        assert (out / row["name"] / "trajectory.csv").exists()
        assert (out / row["name"] / "config.yaml").exists()
    pids = {o.summary["run"]["pid"] for o in result.outcomes}
    assert len(pids) == 2  # one structure, shared by both workers


def test_a_complete_batch_is_skipped_and_a_changed_run_redone(local_batch, sweep):
    out, first = local_batch
    before = complete_runs(out)
    again = run_batch(collect_runs([sweep]), out, 2, solve_fn=raising_solve, plots=False)
    assert all(o.skipped for o in again.outcomes) and complete_runs(out) == before


def test_failures_stay_in_their_run_and_are_recorded(tmp_path: Path):
    path = sweep_file(tmp_path, "bad", {"model.pendulum_mass": [0.1, 0.2, 0.3, 0.4, 0.5]})
    out = tmp_path / "out"
    result = run_batch(
        collect_runs([path]), out, 2, solve_fn=misbehaving_solve, timeout=6.0, plots=False
    )
    by_mass = {o.run.swept["model.pendulum_mass"]: o for o in result.outcomes}
    errors = {m: o.summary["run"]["error"] for m, o in by_mass.items()}
    assert errors[0.1] == {
        "kind": "exception",
        "message": "RuntimeError: injected failure for m = 0.1",
    }
    assert errors[0.2]["kind"] == "crash" and "exited with code 3" in errors[0.2]["message"]
    assert errors[0.3]["kind"] == "crash" and "SIGKILL" in errors[0.3]["message"]
    assert errors[0.4] == {"kind": "timeout", "message": "timed out after 6 s and was killed"}
    assert errors[0.5] is None and by_mass[0.5].status == "solved"
    assert [o.status for o in result.outcomes].count("failed") == 4
    assert "injected failure" in (by_mass[0.1].path / "solve.log").read_text()
    for outcome in result.outcomes:
        assert read_summary(outcome.path)["status"] == outcome.status
        assert (outcome.path / "config.yaml").exists()
    assert {r["name"]: r["status"] for r in rows(out / "summary.csv")} == {
        o.run.name: o.status for o in result.outcomes
    }
    assert hidden(out) == []


def chatty_solve(scenario):
    """The real solver, after saying which run it is on stdout and on stderr."""
    print(f"stdout of {scenario.name}", flush=True)
    os.write(2, f"stderr of {scenario.name}\n".encode())
    return real_solve(scenario)


def test_a_worker_goes_on_after_a_raise_and_is_replaced_after_a_crash(tmp_path: Path):
    masses = [0.1, 0.15, 0.2, 0.25]  # raises, solved, the worker exits, solved
    path = sweep_file(tmp_path, "order", {"model.pendulum_mass": masses})
    runs = collect_runs([path])
    result = run_batch(runs, tmp_path / "out", 1, solve_fn=misbehaving_solve, plots=False)
    by_mass = {o.run.swept["model.pendulum_mass"]: o for o in result.outcomes}
    assert [by_mass[m].status for m in masses] == ["failed", "solved", "failed", "solved"]
    pid = {m: by_mass[m].summary["run"]["pid"] for m in masses}
    assert pid[0.1] == pid[0.15] != pid[0.25]  # went on after the raise, fresh after the crash
    assert "exited with code 3" in by_mass[0.2].summary["run"]["error"]["message"]
    assert "injected failure" not in (by_mass[0.15].path / "solve.log").read_text()


def test_a_freed_worker_starts_its_next_run_before_the_supervisor_waits(
    tmp_path: Path, monkeypatch
):
    from cartpend_ocp.runs import batch

    started, waits = [], []
    begin, wait = batch._Slot.begin, batch._await_reply
    monkeypatch.setattr(batch._Slot, "begin", lambda self, *a: (started.append(1), begin(self, *a)))
    monkeypatch.setattr(
        batch, "_await_reply", lambda jobs: (waits.append((len(started), len(jobs))), wait(jobs))
    )
    path = sweep_file(tmp_path, "busy", {"model.pendulum_mass": [0.1, 0.15, 0.2, 0.25, 0.3]})
    result = run_batch(collect_runs([path]), tmp_path / "out", 2, solve_fn=real_solve, plots=False)
    assert result.all_solved and len(started) == 5
    # while runs are left to start, the supervisor waits only with both workers busy
    assert waits and all(jobs == 2 for begun, jobs in waits if begun < 5)


def test_each_run_keeps_its_own_output_and_ipopt_log(tmp_path: Path):
    path = sweep_file(tmp_path, "chat", {"model.pendulum_mass": [0.1, 0.2, 0.3]})
    result = run_batch(
        collect_runs([path]), tmp_path / "out", 1, solve_fn=chatty_solve, plots=False
    )
    assert result.all_solved and len({o.summary["run"]["pid"] for o in result.outcomes}) == 1
    for outcome in result.outcomes:
        log = (outcome.path / "solve.log").read_text()
        assert log.count("stdout of ") == log.count("stderr of ") == 1
        assert f"stdout of {outcome.run.name}" in log and f"stderr of {outcome.run.name}" in log
        assert log.count("EXIT:") == len(outcome.summary["attempts"]) >= 1  # its Ipopt output
    assert hidden(tmp_path / "out") == []


def test_runs_are_grouped_by_structure_and_a_large_group_shared(tmp_path: Path):
    coarse = sweep_file(tmp_path, "coarse", {"model.pendulum_mass": [0.1, 0.2, 0.3]})
    fine = write_yaml(
        tmp_path / "fine.yaml",
        small(name="fine", ocp={"intervals": 24}, sweep={"model.pendulum_mass": [0.1, 0.2]}),
    )
    first, second = load_runs(coarse), load_runs(fine)
    assert len({structure_key(r.scenario) for r in first}) == 1
    assert structure_key(first[0].scenario) != structure_key(second[0].scenario)
    interleaved = [first[0], second[0], first[1], second[1], first[2]]
    plan, order, key = Plan(interleaved), [], None
    while plan:
        key, chain = plan.take(key, Counter())
        order.extend(chain.runs)
    assert order == [first[0], first[1], first[2], second[0], second[1]]
    plan = Plan(first)  # two workers, one group: both take from it
    busy = Counter()
    for _ in range(2):
        key, _chain = plan.take(None, busy)
        busy[key] += 1
    assert busy == Counter({structure_key(first[0].scenario): 2})
    plan = Plan(interleaved)  # two groups: a second worker starts on the other one
    key, _chain = plan.take(None, Counter())
    other, _chain = plan.take(None, Counter([key]))
    assert other != key


def test_neighbour_chains_are_fixed_by_the_sweep_order_alone(tmp_path: Path):
    coarse = sweep_file(tmp_path, "coarse", {"model.pendulum_mass": [0.1, 0.2, 0.3, 0.4, 0.5]})
    fine = write_yaml(
        tmp_path / "fine.yaml",
        small(name="fine", ocp={"intervals": 24}, sweep={"model.pendulum_mass": [0.1, 0.2]}),
    )
    a, b = load_runs(coarse), load_runs(fine)
    interleaved = [a[0], b[0], a[1], a[2], b[1], a[3], a[4]]
    chains = neighbour_chains(interleaved, 2)
    assert chains == [[a[0], a[1]], [a[2], a[3]], [a[4]], [b[0], b[1]]]
    assert neighbour_chains(interleaved, 1) == [[r] for r in a + b]
    plan = Plan([a[1], a[3], a[4], b[0]], chains)  # a resumed batch: the rest of each chain
    taken = []
    while plan:
        _key, chain = plan.take(None, Counter())
        taken.append((chain.name, chain.members, list(chain.runs)))
    assert taken == [
        (a[0].name, [a[0].name, a[1].name], [a[1]]),
        (a[2].name, [a[2].name, a[3].name], [a[3]]),
        (a[4].name, [a[4].name], [a[4]]),
        (b[0].name, [b[0].name, b[1].name], [b[0]]),
    ]


@pytest.mark.parametrize(
    "options",
    [
        {"warm_start": "nearest"},
        {"warm_start": "neighbour", "chain_length": 0},
        {"warm_start": "neighbour", "solve_fn": real_solve},
        {"warm_start": "neighbour", "reuse_workers": False},
    ],
)
def test_a_neighbour_chain_that_cannot_be_is_refused_before_anything(options, tmp_path: Path):
    with pytest.raises(ValueError, match="warm_start|chain_length"):
        run_batch([parse_scenario(small())], tmp_path / "out", **options)
    assert not (tmp_path / "out").exists()


def test_a_chain_warm_starts_from_its_last_solved_run_and_a_resumed_run_alone_is_cold(
    tmp_path: Path,
):
    sweep = sweep_file(tmp_path, "chain", {"model.pendulum_mass": [0.1, 0.11, 0.12, 0.13, 0.14]})
    runs, out = load_runs(sweep), tmp_path / "out"
    result = run_batch(runs, out, 2, plots=False, warm_start="neighbour", chain_length=3)
    assert result.all_solved
    summaries = [read_summary(out / r.name) for r in runs]
    assert [s["warm_start"] for s in summaries] == [
        "linear", "neighbour", "neighbour", "linear", "neighbour"
    ]  # fmt: skip
    chain = [s["run"]["chain"] for s in summaries]
    assert [c["id"] for c in chain] == [runs[0].name] * 3 + [runs[3].name] * 2
    assert [c["position"] for c in chain] == [0, 1, 2, 0, 1]
    assert [c["neighbour"] for c in chain] == [None, runs[0].name, runs[1].name, None, runs[3].name]
    assert [a["name"] for a in summaries[1]["attempts"]] == ["neighbour"]
    assert summaries[1]["iterations"] < summaries[0]["iterations"]
    assert len({s["run"]["pid"] for s in summaries[:3]}) == 1  # one worker solved the chain
    again = load_runs(sweep)  # the middle of the first chain redone alone: no neighbour
    shutil.rmtree(out / runs[1].name)
    resumed = run_batch(again, out, 2, plots=False, warm_start="neighbour", chain_length=3)
    assert [o.run.name for o in resumed.outcomes if not o.skipped] == [runs[1].name]
    redone = read_summary(out / runs[1].name)
    assert redone["status"] == "solved" and redone["warm_start"] == "linear"
    assert redone["run"]["chain"] == {"id": runs[0].name, "position": 1, "neighbour": None}
    assert redone["objective"] == pytest.approx(summaries[1]["objective"], rel=1e-6)


def _wait_for_runs(out: Path, count: int, limit: float = 60.0) -> None:
    began = time.monotonic()
    while not (out.exists() and len(complete_runs(out)) >= count):
        assert time.monotonic() - began < limit, "the batch did not get going"
        time.sleep(0.1)


def test_a_killed_batch_resumes_with_the_missing_runs_only(sweep: Path, tmp_path: Path):
    out = tmp_path / "out"
    batch = batch_process([sweep], out, "--workers", "2", "--no-plots", "--no-progress")
    _wait_for_runs(out, 2)
    batch.kill()
    batch.communicate()
    time.sleep(1.0)  # the orphaned workers notice and exit
    done = complete_runs(out)
    assert 2 <= len(done) < 6
    resumed = subprocess.run(
        [
            sys.executable,
            "-m",
            "cartpend_ocp",
            "batch",
            str(sweep),
            "--out",
            str(out),
            "--workers",
            "2",
            "--no-plots",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert resumed.returncode == 0, resumed.stderr
    assert f"{len(done)} runs already complete" in resumed.stderr
    after = complete_runs(out)
    assert len(after) == 6 and {k: after[k] for k in done} == done
    assert hidden(out) == [] and len(rows(out / "summary.csv")) == 6
    assert f"batch: 6 of 6 runs: 6 solved ({len(done)} already complete)" in resumed.stdout


def test_ctrl_c_stops_cleanly_keeps_finished_runs_and_a_restart_completes(
    sweep: Path, tmp_path: Path
):
    out = tmp_path / "out"
    batch = batch_process([sweep], out, "--workers", "2", "--no-plots", solve="slower_solve")
    _wait_for_runs(out, 1)
    batch.send_signal(signal.SIGINT)
    stdout, stderr = batch.communicate(timeout=30)
    assert batch.returncode == 130, stderr
    assert "Traceback" not in stderr
    done = complete_runs(out)
    assert 1 <= len(done) < 6 and hidden(out) == []
    assert sorted(r["name"] for r in rows(out / "summary.csv")) == sorted(done)
    assert "interrupted: finished runs are kept" in stdout
    restart = batch_process([sweep], out, "--workers", "2", "--no-plots", "--no-progress")
    stdout, stderr = restart.communicate(timeout=120)
    assert restart.returncode == 0, stderr
    after = complete_runs(out)
    assert len(after) == 6 and {k: after[k] for k in done} == done and hidden(out) == []


# --- Dask ----------------------------------------------------------------------------------------
@contextlib.contextmanager
def local_cluster(workers: int, dashboard: str | None = None):
    """A Dask cluster of ``workers`` worker processes of one thread each, on this machine."""
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=dashboard,
        silence_logs=logging.ERROR,
    ) as local:
        yield local


@pytest.fixture(scope="module")
def cluster():
    with local_cluster(2) as local:
        yield local


@pytest.fixture(scope="module")
def one_worker_cluster():
    with local_cluster(1, ":0") as local:  # the other cluster holds the default port
        yield local


def test_a_dask_cluster_gives_the_same_summary(cluster, local_batch, sweep: Path, tmp_path: Path):
    out, _ = local_batch
    result = run_batch(
        collect_runs([sweep]),
        tmp_path,
        solve_fn=real_solve,
        plots=False,
        scheduler=cluster.scheduler_address,
    )
    assert result.all_solved and len(complete_runs(tmp_path)) == 6 and hidden(tmp_path) == []
    here, there = rows(out / "summary.csv"), rows(tmp_path / "summary.csv")
    assert [r["name"] for r in here] == [r["name"] for r in there]
    for mine, theirs in zip(here, there, strict=True):
        for key in set(mine) - TIMING:
            try:
                assert math.isclose(float(mine[key]), float(theirs[key]), rel_tol=1e-9), key
            except ValueError:
                assert mine[key] == theirs[key], key


def test_a_failure_on_dask_is_recorded_and_the_batch_goes_on(cluster, tmp_path: Path):
    runs = load_runs(write_yaml(tmp_path / "one.yaml", small(name="fails")))
    result = run_batch(
        runs,
        tmp_path / "out",
        solve_fn=raising_solve,
        plots=False,
        scheduler=cluster.scheduler_address,
    )
    (outcome,) = result.outcomes
    assert outcome.status == "failed"
    assert outcome.summary["run"]["error"]["message"] == "ValueError: injected failure in fails"
    assert json.loads((outcome.path / "summary.json").read_text())["status"] == "failed"


def on_one_dask_worker(cluster, folder: Path, masses: list[float], solve_fn, **kwargs):
    """Outcomes by pendulum mass of a sweep over ``masses`` on ``cluster``'s one worker."""
    path = sweep_file(folder, "masses", {"model.pendulum_mass": masses})
    result = run_batch(
        collect_runs([path]),
        folder / "out",
        solve_fn=solve_fn,
        plots=False,
        scheduler=cluster.scheduler_address,
        **kwargs,
    )
    return {o.run.swept["model.pendulum_mass"]: o for o in result.outcomes}


@pytest.mark.parametrize("reuse", [True, False])
def test_a_dask_worker_reuses_its_worker_process_unless_told_not_to(
    one_worker_cluster, reuse: bool, tmp_path: Path
):
    masses = [0.1, 0.15, 0.2]
    by_mass = on_one_dask_worker(
        one_worker_cluster, tmp_path, masses, real_solve, reuse_workers=reuse
    )
    assert all(o.status == "solved" for o in by_mass.values())
    pids = {o.summary["run"]["pid"] for o in by_mass.values()}
    assert len(pids) == (1 if reuse else 3)


def test_a_dask_worker_goes_on_after_a_raise_and_is_replaced_after_a_crash(
    one_worker_cluster, tmp_path: Path
):
    masses = [0.1, 0.15, 0.2, 0.25]  # raises, solved, the worker exits, solved
    by_mass = on_one_dask_worker(one_worker_cluster, tmp_path, masses, misbehaving_solve)
    assert [by_mass[m].status for m in masses] == ["failed", "solved", "failed", "solved"]
    pid = {m: by_mass[m].summary["run"]["pid"] for m in masses}
    assert pid[0.1] == pid[0.15] != pid[0.25]  # went on after the raise, fresh after the crash
    assert "exited with code 3" in by_mass[0.2].summary["run"]["error"]["message"]


def test_neighbour_chains_on_dask_match_the_local_ones(cluster, tmp_path: Path):
    masses = [0.1, 0.11, 0.12, 0.13, 0.14]
    runs = load_runs(sweep_file(tmp_path, "chain", {"model.pendulum_mass": masses}))
    options = {"plots": False, "warm_start": "neighbour", "chain_length": 3}
    here = run_batch(runs, tmp_path / "here", 2, **options)
    there = run_batch(runs, tmp_path / "there", scheduler=cluster.scheduler_address, **options)
    assert here.all_solved and there.all_solved
    local = [read_summary(tmp_path / "here" / r.name) for r in runs]
    remote = [read_summary(tmp_path / "there" / r.name) for r in runs]
    assert [s["warm_start"] for s in remote] == [
        "linear", "neighbour", "neighbour", "linear", "neighbour"
    ]  # fmt: skip
    assert [s["run"]["chain"] for s in remote] == [s["run"]["chain"] for s in local]
    assert len({s["run"]["pid"] for s in remote[:3]}) == 1  # one worker process per chain
    for mine, theirs in zip(local, remote, strict=True):
        assert theirs["iterations"] == mine["iterations"]
        assert theirs["objective"] == pytest.approx(mine["objective"], rel=1e-9)


def test_a_worker_pool_lends_live_workers_and_retires_spent_or_dead_ones():
    from cartpend_ocp.runs.workers import WorkerPool

    pool = WorkerPool(recycle=2)
    first = pool.take(None)
    pool.give(first)
    assert pool.take(None) is first  # an idle live worker is lent again
    first.runs = 2  # as if it had produced two runs: spent
    pool.give(first)
    assert not first.alive
    second = pool.take(None)
    assert second is not first and second.alive
    pool.give(second)
    second.kill()  # dies while idle in the pool
    third = pool.take(None)
    assert third is not second and third.alive
    pool.give(third)
    pool.close()
    assert not third.alive
