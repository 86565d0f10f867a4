"""``ocp.friction``: defaults that need no key, values refused in one line naming the key."""

from __future__ import annotations

import pytest
from run_support import small

from cartpend_ocp.scenario.errors import ScenarioError
from cartpend_ocp.scenario.loading import parse_scenario


def refused(friction: object) -> list[str]:
    data = small()
    data["ocp"]["friction"] = friction
    with pytest.raises(ScenarioError) as caught:
        parse_scenario(data)
    return caught.value.problems


def test_defaults_need_no_key_and_survive_the_resolved_file():
    scenario = parse_scenario(small())
    assert scenario.ocp.friction.mesh == "reversals"
    assert scenario.ocp.friction.smoothing_path == (0.1, 0.03)
    assert scenario.ocp.friction.rounds == 4
    again = parse_scenario(scenario.to_dict())
    assert again.ocp.friction == scenario.ocp.friction
    assert scenario.to_dict()["ocp"]["friction"]["smoothing_path"] == [0.1, 0.03]


def test_given_values_are_kept():
    data = small()
    data["ocp"]["friction"] = {"mesh": "uniform", "smoothing_path": [0.3], "rounds": 2}
    friction = parse_scenario(data).ocp.friction
    assert (friction.mesh, friction.smoothing_path, friction.rounds) == ("uniform", (0.3,), 2)
    data["ocp"]["friction"] = {"smoothing_path": []}
    assert parse_scenario(data).ocp.friction.smoothing_path == ()


@pytest.mark.parametrize(
    ("friction", "key", "words"),
    [
        ({"mesh": "adaptive"}, "ocp.friction.mesh", "reversals"),
        ({"smoothing_path": [0.1, -0.03]}, "ocp.friction.smoothing_path", "[0.0001, 10]"),
        ({"smoothing_path": 0.1}, "ocp.friction.smoothing_path", "a list"),
        ({"smoothing_path": ["big"]}, "ocp.friction.smoothing_path", "a list"),
        ({"rounds": 0}, "ocp.friction.rounds", "1"),
        ({"rounds": 2.5}, "ocp.friction.rounds", ""),
        ({"round": 2}, "ocp.friction.round", "unknown key"),
    ],
)
def test_bad_values_are_refused_naming_the_key(friction, key, words):
    problems = refused(friction)
    assert len(problems) == 1, problems
    assert problems[0].startswith(f"{key}:") and words in problems[0], problems[0]
