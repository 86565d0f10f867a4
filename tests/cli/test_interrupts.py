"""Ctrl-C and SIGTERM stop a solve (exit 130, nothing committed); stdout stays the results'.

Regression tests of issue 18: each failed before the fix. The processes reset SIGINT to
Python's default handler, as :func:`run_support.batch_process` does: a shell gives background
jobs an ignored SIGINT, which Python would keep.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from run_support import small, write_yaml

CONFIGS = Path(__file__).resolve().parents[2] / "configs"
HARD = CONFIGS / "hard" / "infeasible_wall.yaml"
"""A course no attempt solves: without an interrupt its fallbacks take half a minute here."""

PRELUDE = "import signal; signal.signal(signal.SIGINT, signal.default_int_handler)\n"


def process(script: str, *args: str) -> subprocess.Popen:
    command = [sys.executable, "-c", PRELUDE + script, *args]
    return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def cli_process(*args: str) -> subprocess.Popen:
    script = "import sys\nfrom cartpend_ocp.cli.main import main\nsys.exit(main(sys.argv[1:]))\n"
    return process(script, *args)


def wait_for_staging(out: Path, proc: subprocess.Popen, timeout: float = 60) -> None:
    """Until the run's staging directory exists (its solve is under way)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if out.is_dir() and any(p.name.startswith(".") for p in out.iterdir()):
            return
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.02)
    raise AssertionError("the solve never started")


# --- 3: Ctrl-C and SIGTERM ------------------------------------------------------------------------
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_stops_solve_with_130_and_commits_nothing(signum, tmp_path):
    out = tmp_path / "runs"
    proc = cli_process("solve", str(HARD), "--out", str(out), "--no-plots")
    wait_for_staging(out, proc)
    time.sleep(1.5)  # in Ipopt, or in the verification between two of its solves
    began = time.monotonic()
    proc.send_signal(signum)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, (stdout, stderr)
    assert time.monotonic() - began < 10  # the fallbacks after it were not run
    assert "Traceback" not in stderr and "cartpend-ocp: interrupted" in stderr
    assert stdout == ""
    assert list(out.iterdir()) == []  # no run, no staging directory


def test_the_flag_stops_an_ipopt_call_from_the_solve_context(tmp_path):
    """An interrupt that a C library swallowed is still seen: the solve raises at once."""
    from cartpend_ocp.nlp.interrupts import Interrupt
    from cartpend_ocp.scenario.loading import parse_scenario
    from cartpend_ocp.solve.api import solve_scenario

    interrupt = Interrupt()
    interrupt.requested = True
    scenario = parse_scenario(small())
    with pytest.raises(KeyboardInterrupt):
        solve_scenario(scenario, interrupt=interrupt)


def test_a_caller_stops_a_running_solve_from_another_thread():
    """No signal at all: the Ipopt iteration callback sees the flag and stops the solve."""
    import threading

    from cartpend_ocp.nlp.interrupts import Interrupt
    from cartpend_ocp.scenario.loading import load_scenario
    from cartpend_ocp.solve.api import solve_scenario

    interrupt = Interrupt()
    scenario = load_scenario(HARD)  # half a minute of fallbacks if nothing stops it
    timer = threading.Timer(1.0, lambda: setattr(interrupt, "requested", True))
    timer.start()
    began = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        solve_scenario(scenario, interrupt=interrupt)
    timer.join()
    assert time.monotonic() - began < 6


def test_ctrl_c_during_start_up_is_a_quiet_130():
    """A KeyboardInterrupt while the heavy modules (CasADi) are still being imported."""
    script = (
        "import runpy, sys\n"
        "class Interrupting:\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name == 'casadi':\n"
        "            raise KeyboardInterrupt\n"
        "sys.meta_path.insert(0, Interrupting())\n"
        "sys.argv = ['cartpend-ocp', 'analytic', sys.argv[1]]\n"
        "runpy.run_module('cartpend_ocp', run_name='__main__')\n"
    )
    proc = process(script, str(CONFIGS / "obstacle_course.yaml"))
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert stderr.splitlines() == ["cartpend-ocp: interrupted"] and stdout == ""


def test_the_entry_point_module_imports_nothing_heavy():
    """The console script imports ``cartpend_ocp.cli.main`` before ``main`` can catch Ctrl-C."""
    script = (
        "import sys\n"
        "from cartpend_ocp.cli.main import main\n"
        "heavy = [m for m in ('casadi', 'numpy', 'pydantic', 'matplotlib') if m in sys.modules]\n"
        "print(heavy)\n"
    )
    proc = process(script)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 0, stderr
    assert stdout.strip() == "[]"


# --- 4: Ipopt's output never on stdout ------------------------------------------------------------
@pytest.mark.parametrize("options", [{"print_level": 5}, {"print_level": 5, "sb": "no"}])
def test_json_stays_json_when_ipopt_prints(options, tmp_path):
    path = write_yaml(tmp_path / "s.yaml", small(ocp={"intervals": 12}, solver={"ipopt": options}))
    out = tmp_path / "runs"
    command = [sys.executable, "-m", "cartpend_ocp", "solve", str(path), "--out", str(out)]
    result = subprocess.run(
        [*command, "--json", "--no-plots"], capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0, result.stderr
    body = json.loads(result.stdout)
    assert body["status"] == "solved"
    log = (out / "small" / "solve.log").read_text()
    assert "iter    objective" in log  # Ipopt's iterations, at the level asked for


def test_nothing_but_the_results_reaches_stdout_during_a_solve(tmp_path):
    """Whatever a C library prints on file descriptor 1 during a ``--json`` solve goes to
    stderr."""
    path = write_yaml(tmp_path / "s.yaml", small(ocp={"intervals": 12}))
    script = (
        "import os, sys\n"
        "import cartpend_ocp.solve.api as api\n"
        "real = api.solve_scenario\n"
        "def noisy(*a, **k):\n"
        "    os.write(1, b'NOISE FROM C\\n')\n"
        "    return real(*a, **k)\n"
        "api.solve_scenario = noisy\n"
        "from cartpend_ocp.cli.main import main\n"
        "sys.exit(main(sys.argv[1:]))\n"
    )
    proc = process(script, "solve", str(path), "--out", str(tmp_path / "o"), "--json", "--no-plots")
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 0, stderr
    json.loads(stdout)
    assert "NOISE FROM C" in stderr
    assert os.path.isdir(tmp_path / "o" / "small")
