"""The knobs: each reads back what it was set to, moves or resizes only its own number, and
never changes the NLP's structure; bad numbers are refused with the key."""

from __future__ import annotations

import math

import pytest

from cartpend_ocp.explore.knobs import changed, keys_of, knobs_of, value_of
from cartpend_ocp.nlp.transcription import Structure
from cartpend_ocp.scenario.errors import ScenarioError


def test_the_course_has_every_knob_the_issue_names(default_scenario):
    keys = keys_of(default_scenario)
    for key in (
        "model.cart_mass", "model.pendulum_mass", "model.rod_length",
        "model.friction.cart_viscous", "model.friction.cart_coulomb",
        "model.friction.pendulum_viscous", "model.friction.pendulum_coulomb",
        "limits.force", "limits.rail.left", "limits.rail.right", "obstacles.clearance",
        "obstacles.1.x", "obstacles.1.y", "obstacles.1.width", "obstacles.1.height",
        "obstacles.2.x", "obstacles.2.y", "obstacles.2.radius",
    ):  # fmt: skip
        assert key in keys, key
    assert len(keys) == len(set(keys))


def test_a_box_is_moved_and_resized_about_its_centre(default_scenario):
    # the post: x [-0.08, 0.02], y [-1.0, -0.1]: centre (-0.03, -0.55), 0.1 wide, 0.9 high
    assert value_of(default_scenario, "obstacles.1.x") == pytest.approx(-0.03)
    assert value_of(default_scenario, "obstacles.1.height") == pytest.approx(0.9)
    moved = changed(default_scenario, {"obstacles.1.x": 0.0, "obstacles.1.width": 0.06})
    box = moved.obstacles.items[0].box
    assert box.x == pytest.approx((-0.03, 0.03))
    assert box.y == pytest.approx((-1.0, -0.1))
    raised = changed(default_scenario, {"obstacles.1.y": -0.6, "obstacles.1.height": 0.8})
    assert raised.obstacles.items[0].box.y == pytest.approx((-1.0, -0.2))


def test_a_circle_and_the_rail(default_scenario):
    moved = changed(
        default_scenario,
        {"obstacles.2.y": 0.15, "obstacles.2.radius": 0.04, "limits.rail.left": -0.45},
    )
    assert moved.obstacles.items[1].circle.center == pytest.approx((0.25, 0.15))
    assert moved.obstacles.items[1].circle.radius == pytest.approx(0.04)
    assert moved.limits.rail == pytest.approx((-0.45, 0.5))
    assert moved.obstacles.items[0] == default_scenario.obstacles.items[0]  # the post stays


FRICTION = {
    "model.friction.cart_viscous": 0.5,
    "model.friction.cart_coulomb": 0.2,
    "model.friction.pendulum_viscous": 0.001,
    "model.friction.pendulum_coulomb": 0.001,
}


@pytest.mark.parametrize("end", ["low", "high"])
def test_every_knob_reads_back_and_keeps_the_structure(default_scenario, end):
    base = changed(default_scenario, FRICTION)  # every friction on: one at 0 keeps the terms
    for knob in knobs_of(base):
        value = knob.low if end == "low" else knob.high
        if knob.key.endswith(("mass", "length", "radius", "width", "height", "force")):
            value = max(value, 0.5 * knob.value)  # positive
        if knob.key.startswith("obstacles.") and knob.key != "obstacles.clearance":
            value = knob.value + 0.2 * (value - knob.value)  # not onto the start or the goal
        try:
            new = changed(base, {knob.key: value})
        except ScenarioError as err:  # the only refusals: the rod meets an obstacle at rest
            assert all(line.startswith("task.") for line in err.problems), (knob.key, err)
            continue
        assert value_of(new, knob.key) == pytest.approx(value, abs=1e-12), knob.key
        assert Structure.of(new) == Structure.of(base), knob.key
        for other in keys_of(base):
            if other != knob.key:
                assert value_of(new, other) == pytest.approx(value_of(base, other)), other


def test_friction_from_nothing_is_the_one_knob_that_switches_the_nlp(default_scenario):
    """Without friction the NLP drops its terms (a structure of its own, built once)."""
    rubbed = changed(default_scenario, {"model.friction.cart_coulomb": 0.1})
    assert Structure.of(rubbed) != Structure.of(default_scenario)
    assert Structure.of(changed(rubbed, {"model.friction.cart_coulomb": 0.0})) == Structure.of(
        default_scenario
    )


def test_bad_numbers_are_refused_with_the_key(default_scenario):
    with pytest.raises(ScenarioError) as err:
        changed(default_scenario, {"model.rod_lenght": 0.3, "limits.force": math.nan})
    assert err.value.problems == [
        "model.rod_lenght: not a knob of this scenario",
        "limits.force: nan is not a number",
    ]
    with pytest.raises(ScenarioError) as err:
        changed(default_scenario, {"model.pendulum_mass": 0.0})
    assert any(line.startswith("model.pendulum_mass") for line in err.value.problems)
    with pytest.raises(ScenarioError) as err:  # the post over the hanging rod at the goal
        changed(default_scenario, {"obstacles.1.x": 0.35})
    assert any(line.startswith("task.goal") for line in err.value.problems)
    with pytest.raises(ScenarioError) as err:  # the start off the rail
        changed(default_scenario, {"limits.rail.left": -0.3})
    assert any("task.start.x" in line for line in err.value.problems)


def test_value_of_names_the_knobs_of_an_unknown_key(default_scenario):
    with pytest.raises(KeyError, match="obstacles.3.x: not a knob"):
        value_of(default_scenario, "obstacles.3.x")
