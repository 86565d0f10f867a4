"""The ``tracking:`` and ``plant:`` scenario sections and the room's settings made from them."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from cartpend_ocp.control.plant import Variation
from cartpend_ocp.control.settings import plant_spec, success_of, tracking_settings
from cartpend_ocp.scenario.errors import ScenarioError
from cartpend_ocp.scenario.loading import load_scenario, parse_scenario

CONFIGS = Path(__file__).resolve().parents[2] / "configs"
RIG = CONFIGS / "plants" / "aau_rig.yaml"


@pytest.fixture(scope="module")
def course_data():
    return yaml.safe_load((CONFIGS / "obstacle_course.yaml").read_text())


def test_the_shipped_rig_parses_into_the_rooms_settings(course_data):
    scenario = parse_scenario({**course_data, **yaml.safe_load(RIG.read_text())})
    settings = tracking_settings(scenario.tracking)
    assert settings.rates == "difference" and settings.delay == 1 and settings.period == 0.005
    spec = plant_spec(scenario.plant)
    assert spec.parameters["cart_mass"] == Variation(relative=0.1)
    assert spec.parameters["friction.cart_coulomb"] == Variation(relative=0.3, nominal=0.45)
    assert spec.sensor.noise == (2e-4, 1.5e-3) and spec.sensor.delay == 1
    assert success_of(scenario.tracking).x == 0.01


def test_defaults_are_the_model_itself_read_exactly():
    scenario = load_scenario(CONFIGS / "obstacle_course.yaml")
    settings = tracking_settings(scenario.tracking)
    assert settings.state_weights == (200.0, 50.0, 5.0, 1.0) and settings.rate == 200.0
    spec = plant_spec(scenario.plant)
    assert spec.parameters == {} and spec.sensor.noise == (0.0, 0.0) and spec.sensor.delay == 0
    again = parse_scenario(yaml.safe_load(scenario.to_yaml()))  # config.yaml keeps them
    assert again.tracking == scenario.tracking and again.plant == scenario.plant


@pytest.mark.parametrize(
    ("sections", "line"),
    [
        ({"tracking": {"rat": 200}}, "tracking.rat: unknown key (did you mean rate?)"),
        ({"tracking": {"weights": {"state": [1, 2, 3]}}}, "tracking.weights.state"),
        ({"tracking": {"rate": 0}}, "tracking.rate"),
        ({"plant": {"parameters": {"cart_mas": {"relative": 0.1}}}}, "unknown parameter"),
        (
            {"plant": {"parameters": {"cart_mass": {"relative": 0.1, "absolute": 0.1}}}},
            "relative or absolute, not both",
        ),
        ({"plant": {"sensor": {"velocity": "kalman"}}}, "plant.sensor.velocity"),
        (
            {"plant": {"parameters": {"rod_length": {"relative": 0.4, "distribution": "normal"}}}},
            "can make it zero or negative",
        ),  # fmt: skip
        (
            {"plant": {"parameters": {"cart_mass": {"absolute": -1.5, "distribution": "fixed"}}}},
            "plant.parameters.cart_mass: an absolute error of -1.5",
        ),  # fmt: skip
    ],
)
def test_bad_keys_are_refused_with_their_path(course_data, sections, line):
    with pytest.raises(ScenarioError) as error:
        parse_scenario({**course_data, **sections})
    assert any(line in problem for problem in error.value.problems), error.value.problems
