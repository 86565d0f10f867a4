"""The scenario schema: defaults, physical checks, and one line per problem naming its key."""

from __future__ import annotations

import copy
import math
import warnings
from pathlib import Path

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from run_support import SMALL, course, small, write_yaml

from cartpend_ocp.scenario.errors import ScenarioError
from cartpend_ocp.scenario.loading import load_scenario, parse_scenario
from cartpend_ocp.scenario.schema import Scenario

CONFIGS = Path(__file__).resolve().parents[2] / "configs"
COURSE = course()


def problems_of(data: dict) -> list[str]:
    with pytest.raises(ScenarioError) as caught:
        parse_scenario(data)
    return caught.value.problems


def changed(path: str, value, base: dict = COURSE) -> dict:
    """A copy of ``base`` with the dotted key ``path`` set (``...`` deletes it)."""
    data = copy.deepcopy(base)
    *parents, last = path.split(".")
    node = data
    for part in parents:
        node = node[int(part)] if isinstance(node, list) else node[part]
    if value is ...:
        del node[last]
    else:
        node[last] = value
    return data


@pytest.mark.parametrize("file", sorted(CONFIGS.glob("*.yaml")), ids=lambda p: p.name)
def test_shipped_scenarios_load(file: Path):
    assert isinstance(load_scenario(file), Scenario)


def test_defaults_are_filled_in():
    scenario = parse_scenario(SMALL)
    assert scenario.model.gravity == 9.81
    assert scenario.model.friction.cart_coulomb == 0.0
    assert scenario.obstacles.items == ()
    assert scenario.ocp.degree == 3
    assert scenario.solver.tol == 1e-8


def test_resolved_yaml_round_trips():
    scenario = parse_scenario(COURSE)
    again = parse_scenario(yaml.safe_load(scenario.to_yaml()))
    assert again == scenario
    assert again.to_dict() == scenario.to_dict()


def test_with_changes_replaces_only_the_named_settings():
    scenario = load_scenario(CONFIGS / "obstacle_course.yaml")
    changed = scenario.with_changes(ocp={"intervals": 20}, solver={"max_iter": 7})
    assert (changed.ocp.intervals, changed.solver.max_iter) == (20, 7)
    assert changed.ocp.degree == scenario.ocp.degree
    assert changed.solver.tol == scenario.solver.tol
    assert changed.model == scenario.model and changed.obstacles == scenario.obstacles
    assert (scenario.ocp.intervals, scenario.solver.max_iter) == (100, 3000)  # left as it was


def test_coarse_meshes_are_auto_or_a_list():
    assert parse_scenario(SMALL).ocp.coarse_meshes == "auto"
    assert parse_scenario(changed("ocp.coarse_meshes", [5, 10])).ocp.coarse_meshes == (5, 10)
    assert parse_scenario(changed("ocp.coarse_meshes", [])).ocp.coarse_meshes == ()


@pytest.mark.parametrize("meshes", ["auto", [5, 10], []])
def test_coarse_meshes_round_trip_without_warnings(meshes):
    scenario = parse_scenario(changed("ocp.coarse_meshes", meshes))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # pydantic warns when it cannot serialise a value
        text = scenario.to_yaml()
    assert yaml.safe_load(text)["ocp"]["coarse_meshes"] == meshes
    assert parse_scenario(yaml.safe_load(text)) == scenario


def test_a_number_fixes_the_duration():
    duration = parse_scenario(changed("task.duration", 2.5)).task.duration
    assert (duration.min, duration.max, duration.fixed) == (2.5, 2.5, True)


@pytest.mark.parametrize(
    ("key", "value", "expected"),
    [
        ("model.rod_lenght", 0.3, "model.rod_lenght: unknown key (did you mean rod_length?)"),
        ("limits.forse", 1.0, "limits.forse: unknown key (did you mean force?)"),
        ("model.cart_mass", "heavy", "model.cart_mass: expected a number, got 'heavy'"),
        ("limits.force", True, "limits.force: expected a number, got true"),
        ("ocp.intervals", 2.5, "ocp.intervals: expected a whole number, got 2.5"),
        ("ocp.intervals", 100000, "ocp.intervals: must be <= 5000, got 100000"),
        ("ocp.degree", 0, "ocp.degree: must be >= 1, got 0"),
        ("ocp.collocation", "euler", "ocp.collocation: must be 'radau' or 'legendre'"),
        ("model.pendulum_mass", -0.2, "model.pendulum_mass: must be > 0, got -0.2"),
        ("model.rod_length", 0, "model.rod_length: must be > 0, got 0"),
        ("limits.force", -30, "limits.force: must be > 0, got -30"),
        ("obstacles.clearance", -0.01, "obstacles.clearance: must be >= 0, got -0.01"),
        ("model.gravity", float("nan"), "model.gravity: must be a finite number"),
        ("limits.rail", [0.5, -0.5], "limits.rail: min 0.5 must be below max -0.5"),
        ("limits.rail", [0.5], "limits.rail: expected a list of 2 numbers, got 1 entries"),
        ("task.goal.x", 0.9, "task.goal.x: 0.9 lies outside the rail [-0.5, 0.5]"),
        ("task.start.x", -0.7, "task.start.x: -0.7 lies outside the rail [-0.5, 0.5]"),
        ("task.start.x", 0.0, "task.start: the rod passes through post under the rail"),
        ("task.goal.x", 0.06, "task.goal: the rod is 10.0 mm from post under the rail"),
        ("model", None, "model: expected a mapping of keys, got null"),
        ("model.cart_mass", ..., "model.cart_mass: required key is missing"),
        ("limits", ..., "limits: required key is missing"),
        ("name", "a/b", "name: must be usable as a directory name"),
        ("sweep", {}, "sweep: unknown key"),
        ("ocp.coarse_meshes", "often", "ocp.coarse_meshes: expected 'auto' or a list"),
        ("ocp.coarse_meshes", [25.5], "ocp.coarse_meshes: expected 'auto' or a list"),
        ("ocp.coarse_meshes", [50, 25], "ocp.coarse_meshes: [50, 25] must increase"),
        ("ocp.coarse_meshes", [60, 100], "ocp.coarse_meshes: [60, 100] must all be below"),
    ],
)
def test_each_problem_is_one_line_naming_its_key(key, value, expected):
    problems = problems_of(changed(key, value))
    assert len(problems) == 1, problems
    assert problems[0].startswith(expected), problems
    assert "\n" not in problems[0]


def test_every_problem_is_reported_at_once():
    data = changed("model.cart_mass", -1.0)
    data = changed("model.rod_lenght", 0.3, data)
    data = changed("task.goal.x", 0.9, data)
    data = changed("obstacles.items.1.circle.radius", "big", data)
    problems = problems_of(data)
    keys = [line.split(":")[0] for line in problems]
    assert keys == [
        "model.cart_mass",
        "model.rod_lenght",
        "obstacles.items[1].circle.radius",
        "task.goal.x",
    ]


def test_an_obstacle_needs_exactly_one_shape():
    data = changed("obstacles.items", [{"name": "nothing"}])
    assert problems_of(data) == ["obstacles.items[0]: needs exactly one shape: 'box' or 'circle'"]


# --- files ---------------------------------------------------------------------------------------
def test_the_name_defaults_to_the_file_stem(tmp_path: Path):
    data = small()
    del data["name"]
    assert load_scenario(write_yaml(tmp_path / "my-run.yaml", data)).name == "my-run"


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("model: [1, 2\n", "line 2: expected ',' or ']'"),
        ("model:\n  cart_mass: 1\n  cart_mass: 2\n", "line 3: duplicate key 'cart_mass'"),
        ("- 1\n- 2\n", "must be a mapping of keys"),
        ("", "is empty"),
    ],
)
def test_bad_yaml_is_one_line_naming_the_file(tmp_path: Path, text: str, expected: str):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    assert caught.value.problems == [f"{path}: " + caught.value.problems[0].split(": ", 1)[1]]
    assert expected in caught.value.problems[0]


def test_missing_and_unreadable_files(tmp_path: Path):
    for path, expected in [
        (tmp_path / "nope.yaml", "no such file"),
        (tmp_path, "is a directory"),
        (write_bytes(tmp_path / "binary.yaml", b"\xff\xfe\x00"), "cannot be read"),
    ]:
        with pytest.raises(ScenarioError) as caught:
            load_scenario(path)
        assert caught.value.problems == [f"{path}: {caught.value.problems[0].split(': ', 1)[1]}"]
        assert expected in caught.value.problems[0]


def write_bytes(path: Path, data: bytes) -> Path:
    path.write_bytes(data)
    return path


def test_a_sweep_file_is_refused_as_a_single_scenario(tmp_path: Path):
    path = write_yaml(tmp_path / "s.yaml", small(sweep={"model.pendulum_mass": [0.1, 0.2]}))
    with pytest.raises(ScenarioError, match="cartpend-ocp batch"):
        load_scenario(path)


def test_a_warm_start_path_is_relative_to_the_file(tmp_path: Path):
    (tmp_path / "guess.csv").write_text("t,x,theta,dx,dtheta,F\n0,0,0,0,0,0\n1,0,0,0,0,0\n")
    path = write_yaml(tmp_path / "w.yaml", small(ocp={"warm_start": "guess.csv"}))
    assert load_scenario(path).ocp.warm_start == str((tmp_path / "guess.csv").resolve())
    path = write_yaml(tmp_path / "x.yaml", small(ocp={"warm_start": "missing.csv"}))
    with pytest.raises(ScenarioError, match=r"ocp.warm_start: .*missing.csv: no such file"):
        load_scenario(path)


@settings(max_examples=30, deadline=None)
@given(
    masses=st.tuples(*[st.floats(1e-3, 1e3, allow_nan=False)] * 2, st.floats(1e-3, 100.0)),
    rail=st.floats(0.25, 10.0),
)
def test_any_physical_scenario_round_trips(masses, rail):
    data = small(
        model={"cart_mass": masses[0], "pendulum_mass": masses[1], "rod_length": masses[2]},
        limits={"rail": [-rail, rail], "force": 10.0},
    )
    scenario = parse_scenario(data)
    assert parse_scenario(yaml.safe_load(scenario.to_yaml())) == scenario
    assert math.isclose(scenario.model.to_model().pendulum_mass, masses[1])
