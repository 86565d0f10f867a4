"""Identification directories: what ``identify`` and ``excite`` write, atomically.

Each directory is produced in a staging directory beside its final place and renamed when
complete (:func:`cartpend_ocp.runs.rundir.stage_dir` and :func:`~cartpend_ocp.runs.rundir.
commit`), so it either holds a complete result or does not exist (``docs/identification.md``).

``identify`` writes ``OUT/<log stem>/``:

- ``identification.json``: :meth:`~cartpend_ocp.identify.result.IdentificationResult.to_json`,
  or, when the identification raised, a ``failed`` body saying why;
- ``identified.yaml``: the scenario with the estimates (only when ``identified``);
- ``plots/``: ``fit.png``, ``residuals.png``, ``correlation.png``;
- ``identify.log``: tracebacks, when anything raised.

``excite`` writes ``OUT/<scenario name>-excitation/``:

- ``excitation.csv``: the designed profile ``t,F``;
- ``multisine.csv``: the plain multisine of the same power it is compared with, ``t,F``;
- ``excitation.json``: the predicted standard deviations of both, the margins, the settings;
- ``plots/excitation.png``.
"""

from __future__ import annotations

import time
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import Any

from cartpend_ocp.identify.api import IdentifySettings, identify
from cartpend_ocp.identify.excite import Excitation, ExcitationSettings, design_excitation
from cartpend_ocp.identify.log import RigLog
from cartpend_ocp.identify.result import IdentificationResult, identified_yaml
from cartpend_ocp.runs.rundir import commit, discard, stage_dir, write_json
from cartpend_ocp.scenario.schema import Scenario
from cartpend_ocp.viz.identification import (
    plot_correlation,
    plot_excitation,
    plot_fit,
    plot_residuals,
)

IDENTIFICATION = "identification.json"
IDENTIFIED = "identified.yaml"
EXCITATION = "excitation.json"
PROFILE = "excitation.csv"
REFERENCE = "multisine.csv"
LOG = "identify.log"
PLOTS = "plots"


def identify_into(
    log: RigLog,
    scenario: Scenario,
    settings: IdentifySettings,
    out: Path,
    name: str,
    *,
    plots: bool = True,
    overwrite: bool = False,
) -> tuple[Path, dict[str, Any]]:
    """Identify ``log`` and commit ``out/name/``; returns its path and the JSON body.

    A fit that fails, or raises, is recorded with status ``failed``; nothing is left behind
    when writing fails. Without ``overwrite`` an existing directory raises
    :class:`FileExistsError` and stays as it was.
    """
    return _staged(
        out,
        name,
        overwrite,
        lambda s: _identify_stage(s, log, scenario, settings, plots),
        is_identification_dir,
    )


def is_identification_dir(path: Path) -> bool:
    """True for a folder ``identify`` wrote (holding ``identification.json``)."""
    return path.is_dir() and not path.is_symlink() and (path / IDENTIFICATION).is_file()


def is_excitation_dir(path: Path) -> bool:
    """True for a folder ``excite`` wrote (holding ``excitation.json``)."""
    return path.is_dir() and not path.is_symlink() and (path / EXCITATION).is_file()


def _staged(
    out: Path,
    name: str,
    overwrite: bool,
    fill: Callable[[Path], dict[str, Any]],
    ours: Callable[[Path], bool],
) -> tuple[Path, dict[str, Any]]:
    """``fill`` a staging directory and commit it to ``out/name``; the path and ``fill``'s body.

    Nothing is left behind when filling or committing fails; only a directory ``ours``
    recognises is ever replaced (:class:`~cartpend_ocp.runs.rundir.NotARunError` else).
    """
    stage = stage_dir(out, name)
    try:
        body = fill(stage)
        return commit(stage, out / name, replace=overwrite, ours=ours), body
    except BaseException:
        discard(stage)
        raise


def _identify_stage(
    stage: Path, log: RigLog, scenario: Scenario, settings: IdentifySettings, plots: bool
) -> dict[str, Any]:
    """Fill ``stage`` with an identification; the JSON body."""
    began, errors = time.perf_counter(), []
    result = _attempt(errors, "identification", lambda: identify(log, scenario, settings))
    if result is None:
        body = failure_body(log, errors[0].splitlines()[0], time.perf_counter() - began)
    else:
        body = result.to_json()
        if result.status == "identified":
            (stage / IDENTIFIED).write_text(identified_yaml(scenario, result))
        if plots:
            _attempt(errors, "plots", lambda: _plot_identification(stage / PLOTS, result))
    if errors:
        (stage / LOG).write_text("\n".join(errors))
    write_json(stage / IDENTIFICATION, body)
    return body


def failure_body(log: RigLog, message: str, seconds: float) -> dict[str, Any]:
    """An ``identification.json`` body for an identification that produced no result."""
    return {
        "status": "failed",
        "message": message,
        "log": log.source,
        "estimates": {},
        "residual_rms": None,
        "samples": log.samples,
        "seconds": seconds,
        "warnings": [],
    }


def _plot_identification(folder: Path, result: IdentificationResult) -> list[Path]:
    """``fit.png``, ``residuals.png`` and ``correlation.png`` in ``folder``."""
    paths = [folder / f"{name}.png" for name in ("fit", "residuals", "correlation")]
    for draw, path in zip((plot_fit, plot_residuals, plot_correlation), paths, strict=True):
        draw(result, path)
    return paths


def excite_into(
    scenario: Scenario,
    settings: ExcitationSettings,
    out: Path,
    name: str,
    *,
    plots: bool = True,
    overwrite: bool = False,
) -> tuple[Path, dict[str, Any]]:
    """Design an excitation for ``scenario`` and commit ``out/name/``; its path and JSON body.

    The prior is the scenario's model (a friction of 0 taken as unknown, see
    :func:`~cartpend_ocp.identify.excite.design_excitation`), the rail and the force limit
    the scenario's. A design that raises is recorded with status ``failed``.
    """
    return _staged(
        out,
        name,
        overwrite,
        lambda s: _excite_stage(s, scenario, settings, plots),
        is_excitation_dir,
    )


def _excite_stage(
    stage: Path, scenario: Scenario, settings: ExcitationSettings, plots: bool
) -> dict[str, Any]:
    """Fill ``stage`` with an excitation design; the JSON body."""
    began, errors = time.perf_counter(), []
    limits = scenario.limits
    model = scenario.model.to_model()
    excitation: Excitation | None = _attempt(
        errors,
        "design",
        lambda: design_excitation(model, tuple(limits.rail), limits.force, settings),
    )
    if excitation is None:
        message = errors[0].splitlines()[0]
        body = {"status": "failed", "message": message, "seconds": time.perf_counter() - began}
    else:
        (stage / PROFILE).write_text(excitation.to_csv())
        (stage / REFERENCE).write_text(excitation.reference_csv())
        body = excitation.to_json() | {"scenario": scenario.name, "files": [PROFILE, REFERENCE]}
        if plots:
            _attempt(
                errors,
                "plots",
                lambda: plot_excitation(excitation, stage / PLOTS / "excitation.png"),
            )
    body["settings"] = _settings_json(settings)
    if errors:
        (stage / LOG).write_text("\n".join(errors))
    write_json(stage / EXCITATION, body)
    return body


def _settings_json(settings: ExcitationSettings) -> dict[str, Any]:
    """The design's settings as JSON values."""
    keys = ("duration", "rate", "hold", "rail_margin", "max_swing", "rms_force")
    return {key: getattr(settings, key) for key in keys} | {
        "estimate": list(settings.estimate),
        "force_fraction": settings.force_fraction,
        "variations": [list(v) for v in settings.variations],
        "max_iter": settings.max_iter,
    }


def _attempt(errors: list[str], what: str, fn: Callable[[], Any]) -> Any:
    """``fn()``, or None with ``what`` and the traceback appended to ``errors``."""
    try:
        return fn()
    except Exception as err:  # a failure is recorded in the directory, never propagated
        errors.append(f"the {what} raised {type(err).__name__}: {err}\n{traceback.format_exc()}")
        return None
