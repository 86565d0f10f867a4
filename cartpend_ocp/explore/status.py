"""What the explorer says about its state, in words: the status lines under the sliders.

:func:`status_lines` gives, in order: the latest step (verified, with the objective and the
verification's figures; or why not), the plan on show when it was made for other numbers
(which knobs differ), the analytic trajectory beside it, and the closed-loop funnel.
"""

from __future__ import annotations

import math

import numpy as np

from cartpend_ocp.explore.funnel import Funnel
from cartpend_ocp.explore.knobs import knobs_of
from cartpend_ocp.explore.state import REFUSED, ExploreState, Step
from cartpend_ocp.scenario.schema import Scenario
from cartpend_ocp.seed.method import Analytic, describe
from cartpend_ocp.solve.result import Solution

SHOWN_REASONS = 3
"""Most diagnosis lines a status names."""
SHORT = 120
"""Characters of the analytic method's reason shown before it is cut."""


def status_lines(state: ExploreState) -> list[str]:
    """The lines of the module docstring (the plan line, then the others that apply)."""
    lines = [step_line(state.last)]
    if state.plan is None:
        lines.append("no verified plan yet")
    elif state.stale:
        lines.append("on screen: the last verified plan, " + plan_figures(state.plan) + "; "
                     + differences(state.planned, state.scenario))  # fmt: skip
    if state.analytic is not None:
        lines.append(analytic_line(state.analytic))
    if state.funnel is not None:
        lines.append(funnel_line(state.funnel))
    return lines


def step_line(step: Step) -> str:
    """One line on a step: what was done, how it ended, the figures or the reasons."""
    what = "planned" if not step.changes else "re-planned " + _changes(step)
    if step.status == REFUSED:
        return f"{_changes(step)} refused: " + "; ".join(step.diagnosis)
    solution = step.solution
    how = f"in {step.seconds:.2f} s, {solution.iterations} iterations from {solution.warm_start}"
    built = f", {step.builds} solver(s) built" if step.builds else ", no solver built"
    if step.verified:
        return f"{what} {how}{built}: verified, {plan_figures(solution)}"
    reasons = "; ".join(step.diagnosis[:SHOWN_REASONS])
    spent = f" (its {step.budget:g} s spent)" if step.out_of_time else ""
    return f"{what} {how}{built}: {step.status}{spent}, not verified: {reasons}"


def plan_figures(solution: Solution) -> str:
    """Objective, final time and the verification's figures of a plan."""
    text = f"objective {solution.objective:.4g}, T = {solution.final_time:.3g} s"
    check = solution.verification
    if check is None:
        return text
    text += f", defect {check.max_defect:.1e}"
    if math.isfinite(check.min_clearance):
        text += f", least clearance {_mm(check.min_clearance)} mm"
    return text + f", rail margin {_mm(check.rail_margin)} mm, peak |F| {check.max_abs_force:.3g} N"


def differences(planned: Scenario, scenario: Scenario) -> str:
    """Which knobs of ``scenario`` differ from those the plan was made for."""
    made = {knob.key: knob.value for knob in knobs_of(planned)}
    changed = [
        f"{knob.key} {made[knob.key]:.4g} (now {knob.value:.4g})"
        for knob in knobs_of(scenario)
        if knob.key in made and not math.isclose(made[knob.key], knob.value, abs_tol=1e-12)
    ]
    return "made for " + ", ".join(changed) if changed else "made for the same numbers"


def analytic_line(analytic: Analytic) -> str:
    """One line on the analytic trajectory: its method, status and figures, or why none."""
    facts = describe(analytic)
    head = f"analytic ({facts['method']}): {facts['status']}"
    if analytic.trajectory is None:
        return f"{head}, none: {shortened(facts['reason'])}"
    trajectory = analytic.trajectory
    peak = float(np.max(np.abs(trajectory.force)))
    text = f"{head}, T = {trajectory.duration:.3g} s, peak |F| {peak:.3g} N"
    return text + (f" ({shortened(facts['reason'])})" if facts["reason"] else "")


def shortened(text: str, most: int = SHORT) -> str:
    """``text`` cut at a word before ``most`` characters when longer."""
    if len(text) <= most:
        return text
    return text[:most].rsplit(" ", 1)[0].rstrip(",;:") + " ..."


def funnel_line(funnel: Funnel) -> str:
    """One line on the closed-loop funnel: its success rate and least clearance."""
    if funnel.mc is None:
        return f"closed loop: {funnel.reason}"
    closed = funnel.mc.closed
    text = f"closed loop on the plant: {100 * funnel.rate:.0f} % of {funnel.runs} runs succeed"
    if closed.clearance.size and math.isfinite(float(closed.clearance.min())):
        text += f", least clearance {_mm(float(closed.clearance.min()))} mm"
    return text + f" ({funnel.seconds:.1f} s)"


def _mm(metres: float) -> str:
    """``metres`` in millimetres to 0.1 mm (no ``-0.0``)."""
    return f"{round(1000 * metres, 1) + 0.0:.1f}"


def _changes(step: Step) -> str:
    return ", ".join(f"{key} = {value:.4g}" for key, value in step.changes.items())
