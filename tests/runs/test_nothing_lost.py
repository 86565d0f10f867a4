"""Nothing lost, nothing half-written: refusals, a full disk, a killed worker, Ctrl-C.

Every test runs the real command line (``python -m cartpend_ocp`` in a process, or ``main``
in this one) on tiny scenarios, and checks what is left on disk afterwards.
"""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from run_support import batch_process, full_disk_solve, small, sweep_file, write_yaml

from cartpend_ocp.cli.main import main
from cartpend_ocp.runs.batch import run_batch
from cartpend_ocp.runs.workers import PID_FILE
from cartpend_ocp.scenario.sweep import collect_runs

TINY = {"intervals": 12, "warm_start": "linear"}


def cli(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    """``python -m cartpend_ocp ARGS`` as a user runs it."""
    command = [sys.executable, "-m", "cartpend_ocp", *args]
    return subprocess.run(command, capture_output=True, text=True, timeout=timeout)


def runs_in(out: Path) -> dict[str, int]:
    """Complete run directories under ``out``, with the inode of their summary.json."""
    return {
        p.name: (p / "summary.json").stat().st_ino
        for p in out.iterdir()
        if p.is_dir() and not p.name.startswith(".") and (p / "summary.json").exists()
    }


def hidden(out: Path) -> list[str]:
    return [p.name for p in out.iterdir() if p.name.startswith(".")]


def status(run: Path) -> str:
    return json.loads((run / "summary.json").read_text())["status"]


# --- a second solve into the same place ---------------------------------------------------------
def test_a_second_solve_is_refused_unless_overwrite(tmp_path: Path, capsys):
    path = write_yaml(tmp_path / "s.yaml", small(ocp=TINY))
    out, run = tmp_path / "runs", tmp_path / "runs" / "small"
    assert main(["solve", str(path), "--out", str(out), "--no-plots"]) == 0
    files = {p.name: p.read_bytes() for p in run.iterdir()}
    capsys.readouterr()
    assert main(["solve", str(path), "--out", str(out), "--no-plots"]) == 2
    captured = capsys.readouterr()
    assert captured.err.splitlines() == [
        f"cartpend-ocp: error: {run}: a run directory exists already "
        "(use --overwrite to replace it)"
    ]
    assert captured.out == "" and {p.name: p.read_bytes() for p in run.iterdir()} == files
    before = runs_in(out)
    assert main(["solve", str(path), "--out", str(out), "--no-plots", "--overwrite"]) == 0
    assert runs_in(out).keys() == before.keys() and runs_in(out) != before  # a new run
    assert {p.name for p in run.iterdir()} == set(files) and hidden(out) == []


# --- a full disk ----------------------------------------------------------------------------------
def test_a_full_disk_in_solve_leaves_nothing_and_says_so(tmp_path: Path, capsys, monkeypatch):
    """The disk fills up after the solve: the run's files are half-written when it strikes."""
    from cartpend_ocp.solve.api import solve_scenario

    def solve_then_fill_the_disk(scenario):
        solution = solve_scenario(scenario)
        monkeypatch.setattr(Path, "write_text", _no_space)
        return solution

    monkeypatch.setattr("cartpend_ocp.solve.api.solve_scenario", solve_then_fill_the_disk)
    path = write_yaml(tmp_path / "s.yaml", small(ocp=TINY))
    out = tmp_path / "runs"
    assert main(["solve", str(path), "--out", str(out), "--no-plots"]) == 1
    (line,) = capsys.readouterr().err.splitlines()
    assert line == f"cartpend-ocp: error: cannot write {out / 'small'}: No space left on device"
    assert list(out.iterdir()) == []  # no run, no staging directory


def _no_space(self: Path, data: str, *args, **kwargs) -> int:
    with open(self, "w") as f:
        f.write(data[: len(data) // 2])
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(self))


def test_a_full_disk_in_a_worker_fails_that_run_only(tmp_path: Path):
    path = sweep_file(tmp_path, "disk", {"model.pendulum_mass": [0.1, 0.2, 0.3]})
    out = tmp_path / "out"
    runs = collect_runs([path])
    result = run_batch(runs, out, 2, solve_fn=full_disk_solve, plots=False)
    by_mass = {o.run.swept["model.pendulum_mass"]: o for o in result.outcomes}
    assert [by_mass[m].status for m in (0.1, 0.2, 0.3)] == ["solved", "failed", "solved"]
    full = by_mass[0.2]
    assert full.summary["run"]["error"]["kind"] == "crash"
    assert "No space left on device" in full.summary["run"]["error"]["message"]
    assert {p.name for p in full.path.iterdir()} == {"config.yaml", "summary.json", "solve.log"}
    assert status(full.path) == "failed" and hidden(out) == []
    assert len(runs_in(out)) == 3


# --- a worker killed from outside ---------------------------------------------------------------
def _worker_pids(out: Path) -> dict[str, int]:
    """Run name -> pid of its running worker, from the pid files in the staging directories."""
    found = {}
    for pid_file in out.glob(f".*.tmp-*/{PID_FILE}"):
        name = pid_file.parent.name[1:].split(".tmp-")[0]
        try:
            found[name] = int(pid_file.read_text())
        except (OSError, ValueError):
            continue
    return found


def _wait_for_worker(out: Path, limit: float = 60.0) -> tuple[str, int]:
    began = time.monotonic()
    while time.monotonic() - began < limit:
        if out.exists() and (pids := _worker_pids(out)):
            return min(pids.items())
        time.sleep(0.05)
    raise AssertionError("no worker started")


def test_a_worker_killed_from_outside_fails_its_run_and_a_retry_completes_it(tmp_path: Path):
    path = sweep_file(tmp_path, "kill", {"task.goal.x": [0.1, 0.2, 0.3]})
    out = tmp_path / "out"
    batch = batch_process([path], out, "--workers", "2", "--no-plots", "--no-progress")
    victim, pid = _wait_for_worker(out)
    assert "worker_main" in Path(f"/proc/{pid}/cmdline").read_text()
    os.kill(pid, signal.SIGKILL)
    stdout, stderr = batch.communicate(timeout=60)
    assert batch.returncode == 1, stderr
    statuses = {name: status(out / name) for name in runs_in(out)}
    assert len(statuses) == 3 and statuses.pop(victim) == "failed"
    assert set(statuses.values()) == {"solved"}
    summary = json.loads((out / victim / "summary.json").read_text())
    assert summary["run"]["error"]["message"] == "the worker process was killed by signal SIGKILL"
    before = runs_in(out)
    again = cli("batch", str(path), "--out", str(out), "--retry-failed", "--no-plots")
    assert again.returncode == 0, again.stderr
    after = runs_in(out)
    assert status(out / victim) == "solved" and after[victim] != before[victim]
    assert {k: v for k, v in after.items() if k != victim} == {
        k: v for k, v in before.items() if k != victim
    }
    assert hidden(out) == []
