"""Bad input at every entry point: scenario files, the Python API and warm-start CSVs.

Each problem is refused before CasADi sees it, with one line naming the key (or the CSV's
line). Property tests mutate a small valid scenario at random: the loader either accepts it
and then the solver returns a result with a status, or refuses it in one line per problem.
"""

from __future__ import annotations

import copy
import math
import re
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from run_support import course, small, write_yaml

from cartpend_ocp.cli.main import main
from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.scenario.errors import ScenarioError
from cartpend_ocp.scenario.loading import load_scenario, parse_scenario
from cartpend_ocp.solve.api import solve_scenario

STATUSES = {"solved", "infeasible", "max_iter", "failed"}
QUICK = {"max_iter": 60, "time_budget": 2.0, "ipopt": {"max_wall_time": 0.5}}
"""Solver settings that keep one solve, all attempts together, within about 2 s."""


def refused(data: Any) -> list[str]:
    with pytest.raises(ScenarioError) as caught:
        parse_scenario(data)
    return caught.value.problems


def with_key(base: dict, path: str, value: Any) -> dict:
    """A copy of ``base`` with the dotted ``path`` set (list entries by index)."""
    data = copy.deepcopy(base)
    *parents, last = path.split(".")
    node = data
    for part in parents:
        node = node[int(part)] if isinstance(node, list) else node.setdefault(part, {})
    if isinstance(node, list):
        node[int(last)] = value
    else:
        node[last] = value
    return data


# --- scenario values ----------------------------------------------------------------------------
BAD_VALUES = {
    "NaN mass": ("model.cart_mass", math.nan, "model.cart_mass: must be a finite number"),
    "infinite force": ("limits.force", math.inf, "limits.force: must be a finite number"),
    "infinite rail": ("limits.rail", [-math.inf, 0.5], "limits.rail[0]: must be a finite"),
    "NaN goal": ("task.goal.x", math.nan, "task.goal.x: must be a finite number"),
    "zero rod": ("model.rod_length", 0.0, "model.rod_length: must be > 0, got 0.0"),
    "tiny rod": ("model.rod_length", 1e-9, "model.rod_length: must lie in [0.001, 100] m"),
    "huge mass": ("model.cart_mass", 1e300, "model.cart_mass: must be <= 1e+06"),
    "huge N": ("ocp.intervals", 4000, "ocp: intervals x degree = 4000 x 3 = 12000"),
    "N past its bound": ("ocp.intervals", 10**9, "ocp.intervals: must be <= 5000"),
    "no smoothing": ("model.friction", {"smoothing": 0.0}, "model.friction.smoothing: must be >"),
    "NaN Ipopt option": ("solver.ipopt", {"tol": math.nan}, "solver.ipopt: tol: must be a finite"),
    "list Ipopt option": ("solver.ipopt", {"tol": [1]}, "solver.ipopt: tol: expected text or"),
    "bad wall time": (
        "solver.ipopt",
        {"max_wall_time": "soon"},
        "solver.ipopt: max_wall_time: must be a number of seconds > 0",
    ),
    "zero-length duration": ("task.duration", 0.0, "task.duration.min: must be > 0"),
    "unknown Ipopt option": (
        "solver.ipopt",
        {"mu_strategi": "adaptive"},
        "solver.ipopt: mu_strategi: no such Ipopt option",
    ),
    "Ipopt setting out of its list": (
        "solver.ipopt",
        {"mu_strategy": "fast"},
        "solver.ipopt: mu_strategy: Ipopt refuses the value 'fast'",
    ),
    "Ipopt number out of range": (
        "solver.ipopt",
        {"acceptable_tol": -1.0},
        "solver.ipopt: acceptable_tol: Ipopt refuses the value -1.0",
    ),
    "Ipopt option of the wrong type": (
        "solver.ipopt",
        {"print_level": "loud"},
        "solver.ipopt: print_level: Ipopt expects another type of value",
    ),
}
BAD_ITEMS = {
    "no shape": ({"name": "nothing"}, "needs exactly one shape: 'box' or 'circle'"),
    "two shapes": (
        {"box": {"x": [0.0, 0.1], "y": [0.0, 0.1]}, "circle": {"center": [0, 0], "radius": 1}},
        "has both 'box' and 'circle' (one shape per item)",
    ),
    "flat box": ({"box": {"x": [0.1, 0.1], "y": [-1, -0.5]}}, "box.x: min 0.1 must be below"),
    "inverted box": ({"box": {"x": [0, 0.1], "y": [-0.5, -1]}}, "box.y: min -0.5 must be below"),
    "point circle": ({"circle": {"center": [0, 0.2], "radius": 0.0}}, "circle.radius: must be >"),
    "negative circle": ({"circle": {"center": [0, 0.2], "radius": -1}}, "circle.radius: must be"),
    "NaN centre": ({"circle": {"center": [math.nan, 0.2], "radius": 1}}, "circle.center[0]: must"),
    "not a mapping": ("box", "expected a mapping of keys, got 'box'"),
}


@pytest.mark.parametrize("case", sorted(BAD_VALUES))
def test_bad_values_are_refused_naming_the_key(case):
    key, value, expected = BAD_VALUES[case]
    lines = refused(with_key(small(), key, value))
    assert lines[0].startswith(expected), lines


@pytest.mark.parametrize("case", sorted(BAD_ITEMS))
def test_bad_obstacle_items_are_refused_naming_the_item(case):
    item, expected = BAD_ITEMS[case]
    data = course()
    data["obstacles"]["items"].insert(1, item)
    lines = refused(data)
    assert any(line.startswith("obstacles.items[1]") and expected in line for line in lines)


def test_the_python_api_refuses_what_the_file_loader_refuses():
    scenario = parse_scenario(small())
    bad_limits = scenario.limits.model_copy(update={"force": math.nan})
    bad = scenario.model_copy(update={"limits": bad_limits})  # model_copy does not validate
    with pytest.raises(ScenarioError, match=r"^limits.force: must be a finite number"):
        solve_scenario(bad)
    with pytest.raises(ScenarioError, match=r"^model.rod_length: must be > 0"):
        solve_scenario(with_key(small(), "model.rod_length", -0.3))
    with pytest.raises(TypeError, match="expected a Scenario or a mapping"):
        solve_scenario("configs/small.yaml")
    assert solve_scenario(small()).status == "solved"  # a valid mapping is parsed


# --- trajectories and warm-start CSVs -----------------------------------------------------------
def test_trajectory_names_its_first_bad_entry():
    t, states, force = np.linspace(0, 1, 4), np.zeros((4, 4)), np.zeros(4)
    bad_states = states.copy()
    bad_states[1, 3] = np.inf
    cases = {
        "t[2] is nan, not finite": (np.array([0, 1, np.nan, 3.0]), states, force),
        "states[1, 3] is inf, not finite": (t, bad_states, force),
        "force[3] is -inf, not finite": (t, states, np.array([0, 0, 0, -np.inf])),
        "t[2] = 0.5 follows t[1] = 0.5": (np.array([0, 0.5, 0.5, 1]), states, force),
        "do not match": (t, np.zeros((4, 3)), force),
    }
    for expected, (times, values, forces) in cases.items():
        with pytest.raises(ValueError, match=re.escape(expected)):
            Trajectory(times, values, forces)


HEADER = "t,x,theta,dx,dtheta,F"
GOOD_ROWS = ["0,-0.2,3.14,0,0,1", "0.5,0,3.14,0,0,1", "1,0.2,3.14,0,0,1"]
BAD_CSVS = {
    "bad header": (["t,x,theta,F"] + GOOD_ROWS, "line 1: header must be"),
    "NaN": ([HEADER, GOOD_ROWS[0], "0.5,nan,3.14,0,0,1", GOOD_ROWS[2]], "line 3: NaN or inf"),
    "infinite": ([HEADER, GOOD_ROWS[0], GOOD_ROWS[1], "1,0,inf,0,0,0"], "line 4: NaN or inf"),
    "time goes back": ([HEADER, GOOD_ROWS[1], GOOD_ROWS[0], GOOD_ROWS[2]], "line 3: times must"),
    "repeated time": ([HEADER, GOOD_ROWS[0], GOOD_ROWS[0]], "line 3: times must increase"),
    "five columns": ([HEADER, GOOD_ROWS[0], "0.5,0,3.14,0,0"], "line 3: expected 6 values, got 5"),
    "text": ([HEADER, GOOD_ROWS[0], "0.5,zero,3.14,0,0,1"], "line 3: not a number in"),
    "one row": ([HEADER, GOOD_ROWS[0]], "needs at least 2 rows of data, got 1"),
}


@pytest.mark.parametrize("case", sorted(BAD_CSVS))
def test_a_bad_warm_start_csv_is_refused_at_load_with_its_line(case, tmp_path: Path, capsys):
    lines, expected = BAD_CSVS[case]
    (tmp_path / "guess.csv").write_text("\n".join(lines) + "\n")
    path = write_yaml(tmp_path / "s.yaml", small(ocp={"intervals": 12, "warm_start": "guess.csv"}))
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    (line,) = caught.value.problems
    assert line.startswith(f"ocp.warm_start: {tmp_path / 'guess.csv'}: ") and expected in line
    assert main(["solve", str(path), "--out", str(tmp_path / "runs")]) == 2
    (err,) = capsys.readouterr().err.splitlines()
    assert expected in err and not (tmp_path / "runs").exists()


def test_a_good_warm_start_csv_is_accepted(tmp_path: Path):
    (tmp_path / "guess.csv").write_text("\n".join([HEADER, *GOOD_ROWS]) + "\n")
    path = write_yaml(tmp_path / "s.yaml", small(ocp={"intervals": 12, "warm_start": "guess.csv"}))
    assert solve_scenario(load_scenario(path)).status == "solved"


# --- property tests -----------------------------------------------------------------------------
BASE = small(ocp={"intervals": 10, "warm_start": "linear"}, solver=QUICK)
QUICK_SOLVER = parse_scenario(BASE).solver
SOLVED_STATUSES: list[str] = []
LEAVES = [
    "model.cart_mass",
    "model.pendulum_mass",
    "model.rod_length",
    "model.gravity",
    "limits.force",
    "task.start.x",
    "task.goal.x",
    "task.goal.theta",
    "task.duration",
    "ocp.intervals",
    "ocp.degree",
    "obstacles.clearance",
]
numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(-2.0, 2.0),
    st.integers(-(10**12), 10**12),
    st.sampled_from([0, -1, 1e-12, 1e300, 1e6, 5000, "1.0", None, True, [], {}]),
)
shapes = st.one_of(
    st.fixed_dictionaries(
        {
            "box": st.fixed_dictionaries(
                {"x": st.lists(numbers, max_size=3), "y": st.just([-1, -0.5])}
            )
        }
    ),
    st.fixed_dictionaries(
        {"circle": st.fixed_dictionaries({"center": st.just([0.0, 0.3]), "radius": numbers})}
    ),
    st.dictionaries(st.sampled_from(["box", "circle", "name", "shape"]), numbers, max_size=2),
)


mild = st.one_of(st.floats(0.05, 1.5), st.integers(2, 14), numbers)
"""Mostly plausible values, so that many mutants are accepted and solved."""


@st.composite
def mutated(draw, values: st.SearchStrategy = numbers, most: int = 3) -> dict:
    """:data:`BASE` with a few keys dropped, renamed, retyped or set to ``values``."""
    data = copy.deepcopy(BASE)
    for _ in range(draw(st.integers(1, most))):
        key = draw(st.sampled_from(LEAVES))
        *parents, last = key.split(".")
        node = data
        for part in parents:
            node = node.setdefault(part, {}) if isinstance(node, dict) else {}
        if not isinstance(node, dict):
            continue
        action = draw(st.sampled_from(["drop", "rename", "set", "set", "set"]))
        if action == "drop":
            node.pop(last, None)
        elif action == "rename":
            node[last + "_"] = node.pop(last, 1.0)
        else:
            node[last] = draw(values)
    if draw(st.booleans()):
        data["obstacles"] = {"items": draw(st.lists(shapes, max_size=2))}
    return data


garbage = st.one_of(
    st.text(max_size=60),
    st.sampled_from(["model: [1, 2", "{a: 1, a: 2}", "- 1\n- 2", "", "\t\x00", "key: &a *a"]),
)


def loaded(text: str, folder: Path) -> tuple[Any, list[str] | None]:
    """The scenario from ``text`` (or None), and the problems (or None when accepted)."""
    path = folder / "s.yaml"
    path.write_text(text)
    try:
        return load_scenario(path), None
    except ScenarioError as err:
        return None, err.problems


def assert_one_line_each(problems: list[str]) -> None:
    assert problems, "refused without a reason"
    for line in problems:
        assert line.strip() and "\n" not in line and "Traceback" not in line, line


@settings(
    max_examples=150,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(data=mutated(), junk=garbage, as_junk=st.booleans())
def test_loading_accepts_or_refuses_in_one_line_each(data, junk, as_junk, tmp_path: Path):
    text = junk if as_junk else yaml.safe_dump(data, allow_unicode=True)
    scenario, problems = loaded(text, tmp_path)
    if problems is not None:
        assert_one_line_each(problems)
    else:
        assert scenario.ocp.intervals * scenario.ocp.degree <= 10_000


@settings(
    max_examples=15,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(data=mutated(mild, most=1))
def test_an_accepted_scenario_solves_to_a_status(data, tmp_path: Path):
    scenario, problems = loaded(yaml.safe_dump(data), tmp_path)
    if problems is not None:
        assert_one_line_each(problems)
        return
    small_enough = scenario.ocp.model_copy(update={"intervals": min(scenario.ocp.intervals, 12)})
    scenario = scenario.model_copy(update={"ocp": small_enough, "solver": QUICK_SOLVER})
    began = time.perf_counter()
    solution = solve_scenario(scenario)
    SOLVED_STATUSES.append(solution.status)
    assert solution.status in STATUSES and time.perf_counter() - began < 10.0


def test_the_solving_property_did_solve_some():
    """Guards the property above against refusing every example it draws."""
    assert len(SOLVED_STATUSES) >= 3, SOLVED_STATUSES


def test_the_command_line_never_shows_a_traceback_nor_hangs(tmp_path: Path):
    """A handful of mutants through a real ``cartpend-ocp solve`` with a time limit."""
    examples = [with_key(BASE, k, v) for k, v in [("model.gravity", math.nan), ("ocp.degree", 0)]]
    examples += [with_key(BASE, "limits.force", 1e300), BASE]
    for number, data in enumerate(examples):
        path = write_yaml(tmp_path / f"s{number}.yaml", data)
        command = [sys.executable, "-m", "cartpend_ocp", "solve", str(path), "--no-plots"]
        result = subprocess.run(
            [*command, "--out", str(tmp_path / f"runs{number}")],
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert result.returncode in (0, 1, 2) and "Traceback" not in result.stderr
        if result.returncode == 2:
            assert_one_line_each(result.stderr.splitlines())
            assert not (tmp_path / f"runs{number}").exists()
