"""What the command line prints for people: a solve's one-screen summary, a batch's progress.

Scripts use ``--json`` instead. Paths are printed absolute, on lines of their own, so they can
be copied; progress goes to stderr, results to stdout.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

ROWS = (
    ("duration T [s]", "final_time", "duration", 1.0, "{:.3f}"),
    ("objective", "objective", "objective", 1.0, "{:.4g}"),
    ("peak |F| [N]", "max_abs_force", "max_abs_force", 1.0, "{:.3f}"),
    ("least clearance [mm]", "min_clearance", "min_clearance", 1000.0, "{:.1f}"),
    ("rail margin [mm]", "rail_margin", "rail_margin", 1000.0, "{:.3f}"),
)
"""(label, key in summary.json, key in its ``analytic`` block, scale, format)."""


def format_run(summary: dict[str, Any], path: Path) -> str:
    """A solve on one screen: status, then optimal against analytic, then where it is."""
    analytic = summary.get("analytic") or {}
    lines = [f"{summary.get('name')}: {summary.get('status')}  ({summary.get('message', '')})", ""]
    lines.append(f"  {'':22}{'optimal':>12}{'analytic':>12}")
    for label, key, analytic_key, scale, pattern in ROWS:
        mine = _number(summary.get(key), scale, pattern)
        theirs = _number(analytic.get(analytic_key), scale, pattern)
        lines.append(f"  {label:22}{mine:>12}{theirs:>12}")
    if analytic.get("method"):
        verdict = f"{analytic['method']} method, {analytic.get('status')}"
        reason = f": {analytic['reason']}" if analytic.get("reason") else ""
        lines += ["", f"  analytic: {verdict}{reason}"]
    lines += ["", "  " + _solve_line(summary)]
    if summary.get("status") != "solved":
        lines += _explanation(summary)
    error = (summary.get("run") or {}).get("error")
    if error:
        lines.append(f"  error ({error.get('kind')}): {error.get('message')}")
    pictures = (summary.get("plots") or {}).get("error")
    if pictures:
        lines.append(f"  pictures NOT drawn: {pictures}")
    lines += ["", "run directory:", f"  {path}"]
    return "\n".join(lines)


def _explanation(summary: dict[str, Any], most: int = 6) -> list[str]:
    """What stayed violated (ranked, worst first) and which attempts were made."""
    lines = []
    diagnosis = summary.get("diagnosis") or []
    if diagnosis:
        lines += ["", "  what stays violated (worst first):"]
        lines += [f"    - {item}" for item in diagnosis[:most]]
        if len(diagnosis) > most:
            lines.append(f"    ... {len(diagnosis) - most} more in summary.json")
    attempts = summary.get("attempts") or []
    if attempts:
        tried = ", ".join(f"{a.get('name')} ({a.get('status')})" for a in attempts)
        lines += ["", f"  attempts: {tried}"]
    return lines


def _solve_line(summary: dict[str, Any]) -> str:
    iterations = summary.get("iterations")
    seconds = summary.get("solve_seconds")
    parts = [f"{iterations} Ipopt iterations" if iterations is not None else "no Ipopt run"]
    if seconds is not None:
        parts.append(f"solve {seconds:.2f} s")
    if summary.get("build_seconds") is not None:
        parts.append(f"build {summary['build_seconds']:.2f} s")
    attempts = summary.get("attempts") or []
    if summary.get("status") == "solved" and attempts:  # e.g. "analytic via N=50"
        parts.append(f"warm start: {attempts[-1].get('name')}")
    elif summary.get("warm_start"):
        parts.append(f"warm start: {summary['warm_start']}")
    return ", ".join(parts)


def _number(value: Any, scale: float, pattern: str) -> str:
    if value is None:
        return "-"
    try:
        return pattern.format(float(value) * scale)
    except (TypeError, ValueError):
        return str(value)


def _yes_no(value: Any) -> str:
    return "-" if value is None else ("yes" if value else "NO")


METHOD_NAMES = {"complete": "completed five-phase", "seed": "seed's three-phase"}
"""How :func:`format_analytic` names ``analytic.method``."""


def format_analytic(body: dict[str, Any], csv: Path | None) -> str:
    """The analytic trajectory's method, status, angles, phases with their forces, figures."""
    what = f"{METHOD_NAMES.get(body['method'], body['method'])} analytic trajectory"
    if not body.get("phases"):
        return f"{body['name']}: no {what}: {body['status']}\n  {body['reason']}"
    lines = [f"{body['name']}: {what}, {body['status']}"]
    if body.get("reason"):
        lines.append(f"  {body['reason']}")
    lines.append(f"  forces from    {body['forces_from']}")
    angles = f"  target angle   {body['target_angle']:.4f} rad"
    if body.get("mirror_angle") is not None:
        angles += f"   mirror angle {body['mirror_angle']:.4f} rad"
    lines.append(angles)
    forces = body.get("phase_forces") or {}
    for phase in body["phases"]:
        force = forces.get(phase["name"])
        shown = "" if force is None else f"   F {force:8.3f} N"
        lines.append(f"  {phase['name']:6} {phase['start']:7.3f} .. {phase['end']:7.3f} s{shown}")
    lines.append(f"  peak |F|       {body['max_abs_force']:.3f} N")
    lines.append(f"  cart x         {body['x_min']:.3f} .. {body['x_max']:.3f} m")
    lines.append(f"  rail margin    {body['rail_margin'] * 1000:.1f} mm")
    clearance = body.get("min_clearance")
    shown = "no obstacles" if clearance is None else f"{clearance * 1000:.1f} mm"
    lines.append(f"  clearance      {shown}")
    lines.append(f"  on the rail    {_yes_no(body.get('within_rail'))}")
    lines.append(f"  within |F| max {_yes_no(body.get('within_force_limit'))}")
    if csv is not None:
        lines += ["trajectory:", f"  {csv.resolve()}"]
    return "\n".join(lines)


def format_batch(result: Any) -> str:
    """Counts by status, the runs that did not solve, and the summary table's path."""
    skipped = sum(o.skipped for o in result.outcomes)
    counts = {}
    for outcome in result.outcomes:
        counts[outcome.status] = counts.get(outcome.status, 0) + 1
    done = ", ".join(f"{n} {status}" for status, n in sorted(counts.items()))
    head = f"batch: {len(result.outcomes)} of {result.total} runs: {done or 'none'}"
    lines = [head + (f" ({skipped} already complete)" if skipped else "")]
    if result.interrupted:
        lines.append("interrupted: finished runs are kept; run the same command to resume")
    for outcome in result.outcomes:
        if outcome.status != "solved":
            lines.append(f"  {outcome.status:10} {outcome.path.resolve()}  {_why(outcome)}")
    undrawn = [o for o in result.outcomes if (o.summary.get("plots") or {}).get("error")]
    if undrawn:
        lines.append(f"pictures NOT drawn for {len(undrawn)} runs (solve.log says why):")
        lines += [f"  {o.path.resolve()}  {o.summary['plots']['error']}" for o in undrawn]
    lines += ["summary:", f"  {result.summary_csv.resolve()}"]
    return "\n".join(lines)


def _why(outcome: Any) -> str:
    error = (outcome.summary.get("run") or {}).get("error") or {}
    return str(error.get("message") or outcome.summary.get("message") or "")


class BatchProgress:
    """A tqdm bar on stderr (runs done, failed, time left) and one line per finished run."""

    def __init__(self, out: Path, enabled: bool = True) -> None:
        self.out, self.enabled = out, enabled
        self.bar = None
        self.solved = self.failed = 0

    def start(self, todo: int, skipped: int) -> None:
        """Open the bar once the batch is planned."""
        if not self.enabled:
            return
        from tqdm import tqdm

        if skipped:
            print(f"{skipped} runs already complete in {self.out}: skipped", file=sys.stderr)
        self.bar = tqdm(
            total=todo + skipped,
            initial=skipped,
            unit="run",
            desc="batch",
            file=sys.stderr,
            dynamic_ncols=True,
            smoothing=0.0,
            disable=None,
        )
        self._postfix()

    def __call__(self, outcome: Any) -> None:
        """Count a finished run and print its line."""
        if outcome.skipped or not self.enabled:
            return
        if outcome.status == "solved":
            self.solved += 1
        else:
            self.failed += 1
        line = f"{outcome.status:10} {outcome.run.name}  {_figures(outcome.summary)}"
        if self.bar is not None:
            self.bar.write(line, file=sys.stderr)
            self._postfix()
            self.bar.update(1)

    def close(self) -> None:
        """Close the bar."""
        if self.bar is not None:
            self.bar.close()

    def _postfix(self) -> None:
        self.bar.set_postfix_str(f"{self.solved} solved, {self.failed} failed", refresh=False)


def _figures(summary: dict[str, Any]) -> str:
    pictures = (summary.get("plots") or {}).get("error")
    said = f"  (pictures NOT drawn: {pictures})" if pictures else ""
    if summary.get("status") != "solved":
        return _why_summary(summary) + said
    return (
        f"T={_number(summary.get('final_time'), 1.0, '{:.3f}')} s  "
        f"objective={_number(summary.get('objective'), 1.0, '{:.4g}')}"
    ) + said


def _why_summary(summary: dict[str, Any]) -> str:
    error = (summary.get("run") or {}).get("error") or {}
    return str(error.get("message") or summary.get("message") or "")


@contextmanager
def stdout_to_stderr() -> Iterator[None]:
    """Point file descriptor 1 at stderr for the duration.

    What C libraries (Ipopt, CasADi) print while a command works then never mixes with the
    results it prints on stdout (``--json``) after.
    """
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        os.dup2(2, 1)
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)
