"""Sweeps expand as grids into deterministic, filesystem-safe runs; bad sweeps name the key."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st
from run_support import SMALL, small, sweep_file, write_yaml

from cartpend_ocp.scenario.errors import ScenarioError
from cartpend_ocp.scenario.names import safe_name
from cartpend_ocp.scenario.sweep import collect_runs, load_runs

CONFIGS = Path(__file__).resolve().parents[2] / "configs"


def test_a_grid_in_key_order_with_deterministic_names(tmp_path: Path):
    runs = load_runs(sweep_file(tmp_path))
    assert [r.name for r in runs] == [
        f"sweep__pendulum_mass={m}__x={x}" for m in ("0.1", "0.2", "0.3") for x in ("0.1", "0.2")
    ]
    first = runs[1]
    assert first.swept == {"model.pendulum_mass": 0.1, "task.goal.x": 0.2}
    assert first.scenario.model.pendulum_mass == 0.1
    assert first.scenario.task.goal.x == 0.2
    assert first.scenario.name == first.name
    assert first.scenario.task.start.x == SMALL["task"]["start"]["x"]


def test_a_file_without_sweep_is_one_run(tmp_path: Path):
    (run,) = load_runs(write_yaml(tmp_path / "one.yaml", small(name="one run")))
    assert (run.name, run.swept, run.scenario.name) == ("one_run", {}, "one run")


def test_clashing_labels_use_the_whole_key_and_list_entries_can_be_swept(tmp_path: Path):
    data = small(
        obstacles={"items": [{"circle": {"center": [0.0, 0.2], "radius": 0.05}}]},
        sweep={
            "task.start.x": [-0.3],
            "task.goal.x": [0.3],
            "obstacles.items[0].circle.radius": [0.04],
        },
    )
    (run,) = load_runs(write_yaml(tmp_path / "c.yaml", data))
    assert run.name == "small__task.start.x=-0.3__task.goal.x=0.3__radius=0.04"
    assert run.scenario.obstacles.items[0].circle.radius == 0.04


def test_the_shipped_sweep_expands():
    runs = load_runs(CONFIGS / "sweeps" / "pendulum_mass.yaml")
    assert len(runs) == 6
    assert len({r.name for r in runs}) == 6


@pytest.mark.parametrize(
    ("sweep", "expected"),
    [
        (
            {"model.pendulum_mas": [0.1]},
            ["sweep.model.pendulum_mas: unknown key (did you mean pendulum_mass?)"],
        ),
        (
            {"model.pendulum_mass": 0.1},
            ["sweep.model.pendulum_mass: expected a non-empty list of values, got 0.1"],
        ),
        (
            {"model.pendulum_mass": []},
            ["sweep.model.pendulum_mass: expected a non-empty list of values, got []"],
        ),
        ([1, 2], ["sweep: expected a mapping of keys to lists, got [1, 2]"]),
        ({"name": ["a", "b"]}, ["sweep.name: the name cannot be swept"]),
        ({"model..x": [1]}, ["sweep: 'model..x' is not a key path like model.pendulum_mass"]),
        (
            {"obstacles.items[3].circle.radius": [0.1]},
            ["sweep.obstacles.items[3]: no such list entry (there are 0)"],
        ),
        (
            {"model.pendulum_mass": [0.1, -0.2, "x"]},
            [
                "sweep (model.pendulum_mass=-0.2): model.pendulum_mass: must be > 0, got -0.2",
                "sweep (model.pendulum_mass=x): model.pendulum_mass: expected a number, got 'x'",
            ],
        ),
    ],
)
def test_bad_sweeps_name_the_key(tmp_path: Path, sweep, expected):
    path = write_yaml(tmp_path / "bad.yaml", small(sweep=sweep))
    with pytest.raises(ScenarioError) as caught:
        collect_runs([path])
    assert caught.value.problems == [f"{path}: {line}" for line in expected]


def test_a_problem_common_to_every_point_is_reported_once(tmp_path: Path):
    data = small(sweep={"model.pendulum_mass": [0.1, 0.2]})
    data["limits"] = {"rail": [0.5, -0.5], "force": 1.0}
    path = write_yaml(tmp_path / "common.yaml", data)
    with pytest.raises(ScenarioError) as caught:
        collect_runs([path])
    assert caught.value.problems == [f"{path}: limits.rail: min 0.5 must be below max -0.5"]


def test_collect_runs_from_folders_and_files(tmp_path: Path):
    sweep_file(tmp_path, "a", {"model.pendulum_mass": [0.1, 0.2]})
    write_yaml(tmp_path / "b.yml", small(name="b"))
    (tmp_path / "notes.txt").write_text("not a scenario")
    other = write_yaml(tmp_path.parent / f"{tmp_path.name}-c.yaml", small(name="c"))
    runs = collect_runs([tmp_path, other])
    assert [r.name for r in runs] == ["a__pendulum_mass=0.1", "a__pendulum_mass=0.2", "b", "c"]


def test_problems_of_every_file_at_once_and_duplicate_names(tmp_path: Path):
    write_yaml(tmp_path / "one.yaml", small(name="same"))
    write_yaml(tmp_path / "two.yaml", small(name="same"))
    bad = write_yaml(tmp_path / "three.yaml", small(model={"cart_mass": -1}))
    with pytest.raises(ScenarioError) as caught:
        collect_runs([tmp_path, tmp_path / "missing.yaml"])
    problems = caught.value.problems
    assert f"{bad}: model.cart_mass: must be > 0, got -1" in problems
    assert f"{tmp_path / 'missing.yaml'}: no such file" in problems
    assert any("two runs named 'same'" in line for line in problems)


def test_an_empty_folder_is_bad_input(tmp_path: Path):
    with pytest.raises(ScenarioError, match="no scenario files"):
        collect_runs([tmp_path])


@given(st.text(max_size=300))
def test_safe_names_are_safe_and_deterministic(text: str):
    name = safe_name(text)
    assert re.fullmatch(r"[A-Za-z0-9_=+,\-][A-Za-z0-9._=+,\-]*", name)
    assert len(name) <= 160
    assert safe_name(text) == name
