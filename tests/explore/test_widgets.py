"""The panel driven through its callbacks on the default course, as a person would move the
sliders: a heavier pendulum, the post moved into the plan's path and out again, the ball put
on the rail (no plan can pass it), back, a tighter rail, a refused number. Every re-plan is
verified or explained, a failure leaves the last good plan on screen, and no change of
numbers builds a solver twice."""

from __future__ import annotations

import pytest

from cartpend_ocp.check.verification import verify
from cartpend_ocp.explore import REFUSED, ExploreSettings, rebuilt, start, with_settings
from cartpend_ocp.explore.widgets import ExplorePanel, tab_of

widgets = pytest.importorskip("ipywidgets")

BUDGET = 6.0
"""Seconds a re-plan may take here (a loaded 2-core machine)."""
FAILING = 2.0
"""Seconds given to the re-plan that cannot be verified."""


@pytest.fixture(scope="module")
def panel(default_scenario):
    return ExplorePanel(start(default_scenario, ExploreSettings(time_budget=BUDGET)))


def move(panel, **values):
    """Set sliders as a person would (each release is one re-plan); the last step."""
    for key, value in values.items():
        panel.sliders[key.replace("__", ".")].value = value
    return panel.state.last


def test_the_panel_shows_the_first_plan(panel):
    assert panel.state.last.verified
    assert set(panel.sliders) >= {"model.pendulum_mass", "obstacles.2.radius", "limits.force"}
    assert {tab_of(key) for key in panel.sliders} == {"model", "friction", "limits", "obstacles"}
    assert all(image.value[:4] == b"\x89PNG" for name, image in panel.images.items()
               if name != "funnel")  # fmt: skip
    assert panel.images["funnel"].layout.display == "none"  # switched off
    assert "verified, objective" in panel.status.value


def test_a_sequence_of_slider_moves(panel):
    first = panel.state
    pictures = {name: image.value for name, image in panel.images.items()}

    heavier = move(panel, model__pendulum_mass=0.25)
    assert heavier.verified and heavier.solution.warm_start == "neighbour"
    assert verify(panel.state.scenario, panel.state.plan.trajectory).passed
    assert panel.images["geometry"].value != pictures["geometry"]  # redrawn in place
    assert heavier.builds == 1  # the warm-start solver, once; never again below
    heavy = panel.state

    # the post 3 cm to the right: into the plan's path (the plan now cuts its clearance)
    step = move(panel, obstacles__1__x=0.0)
    moved_post = panel.state.scenario
    cut = verify(moved_post, heavy.plan.trajectory).min_clearance
    assert cut < moved_post.obstacles.clearance - 1e-3
    assert step.explained
    assert step.verified  # the neighbour start finds the way round it
    assert verify(moved_post, panel.state.plan.trajectory).passed

    step = move(panel, obstacles__1__x=-0.03)  # and out again
    assert step.explained
    assert step.verified
    assert panel.state.scenario.obstacles.items[0].box.x == pytest.approx((-0.08, 0.02))

    # the ball on the rail: the pivot itself would pass through it; no plan can
    good = panel.state
    funnel_picture = panel.images["funnel"].value
    panel.state = with_settings(panel.state, time_budget=FAILING)  # it will not be verified
    step = move(panel, obstacles__2__y=0.0)
    panel.state = with_settings(panel.state, time_budget=BUDGET)
    assert step.seconds < FAILING + 2.0
    assert not step.verified and step.explained
    assert any(line.startswith("obstacle 2 'ball above the rail'") for line in step.diagnosis)
    assert panel.state.plan is good.plan and panel.state.stale  # the last good plan stays
    assert "on screen: the last verified plan" in panel.status.value
    assert "made for obstacles.2.y 0.2 (now 0)" in panel.status.value
    assert panel.images["funnel"].value is funnel_picture  # nothing new to draw there

    step = move(panel, obstacles__2__y=0.2)  # back: from the last good plan
    assert step.verified and step.solution.warm_start == "neighbour"

    # a tighter rail: both ends at once, one re-plan
    step = panel.apply({"limits.rail.left": -0.44, "limits.rail.right": 0.44})
    assert step.changes == {"limits.rail.left": -0.44, "limits.rail.right": 0.44}
    assert panel.sliders["limits.rail.right"].value == pytest.approx(0.44)
    assert step.explained
    if step.verified:  # on the rail as it is now, re-simulated independently
        assert panel.state.planned.limits.rail == pytest.approx((-0.44, 0.44))
        assert verify(panel.state.scenario, panel.state.plan.trajectory).passed

    # a refused number (beyond the slider's range): the post over the goal; nothing is
    # solved and the slider stays where the scenario is
    before = panel.state
    step = panel.apply({"obstacles.1.x": 0.35})
    assert step.status == REFUSED and step.solution is None and step.builds == 0
    assert any(line.startswith("task.goal") for line in step.diagnosis)
    assert panel.sliders["obstacles.1.x"].value == pytest.approx(-0.03)
    assert panel.state.scenario is before.scenario and panel.state.plan is before.plan

    cache = panel.state.cache
    assert rebuilt(cache) == 0 and max(cache.builds.values()) == 1
    replans = panel.state.steps[len(first.steps) :]
    assert len(replans) == 7
    assert all(s.explained for s in replans)
    from_neighbour = [s for s in replans[1:] if s.verified and s.solution.warm_start == "neighbour"]
    assert len(from_neighbour) >= 3 and all(s.builds == 0 for s in from_neighbour)


def test_the_funnel_switch(panel):
    panel.funnel_runs = 4
    panel.funnel.value = True
    assert panel.state.funnel is not None and panel.state.funnel.mc.closed.final.shape == (4, 4)
    assert panel.images["funnel"].layout.display is None
    assert panel.images["funnel"].value[:4] == b"\x89PNG"
    assert "closed loop on the plant" in panel.status.value
    panel.funnel.value = False
    assert panel.state.funnel is None and panel.images["funnel"].layout.display == "none"
    assert all(panel.images[name].layout.display is None for name in ("geometry", "series"))
