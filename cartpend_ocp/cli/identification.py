"""``cartpend-ocp identify LOG.csv`` and ``cartpend-ocp excite FILE``: the rig's parameters.

The parser's options are added by :func:`add_identify` and :func:`add_excite`; the commands
check their input before anything is written (a bad log or option: exit 2, one line each, the
log's line number where there is one), write their directory
(:mod:`cartpend_ocp.runs.identification`) and return the exit code: 0 identified (designed),
1 not (the directory records why), 2 bad input.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import Any

from cartpend_ocp.cli.codes import NOT_VERIFIED, SOLVED, BadInputError
from cartpend_ocp.cli.commands import check_out, print_json, read_scenario
from cartpend_ocp.scenario.names import safe_name

IDENTIFY_EXAMPLES = (
    "identify rig.csv --scenario configs/obstacle_course.yaml --out runs",
    "identify rig.csv --scenario FILE --estimate cart_mass friction.cart_coulomb",
    "identify rig.csv --scenario FILE --validate-fraction 0 --jit --json",
)
EXCITE_EXAMPLES = (
    "excite configs/obstacle_course.yaml --duration 20 --out runs",
    "excite runs/rig/identified.yaml --duration 20 --jit",
)
OPTIONS = {
    "estimate": "--estimate",
    "validate_fraction": "--validate-fraction",
    "duration": "--duration",
    "rate": "--rate",
    "hold": "--hold",
    "rms_force": "--rms-force",
    "max_iter": "--max-iter",
}
"""Settings fields and the options that set them (for the messages of bad values)."""


def add_identify(sub: argparse.ArgumentParser) -> None:
    """The ``identify`` subcommand's arguments."""
    from cartpend_ocp.identify.discrete import PARAMETERS, SEED_ESTIMATED

    sub.add_argument("log", metavar="LOG.csv", type=Path, help="the rig's log: t,x,theta,F")
    sub.add_argument(
        "--scenario",
        type=Path,
        required=True,
        metavar="FILE",
        help="the scenario whose model is identified (its rail, force limit, held values)",
    )
    _add_out(sub)
    sub.add_argument(
        "--estimate",
        nargs="+",
        action="extend",
        metavar="NAME",
        help=f"parameters to estimate (default: {' '.join(SEED_ESTIMATED)}; any of "
        f"{', '.join(PARAMETERS)})",
    )
    sub.add_argument(
        "--validate-fraction",
        type=float,
        default=0.25,
        metavar="SHARE",
        help="share of the log, at its end, held back and simulated freely (default 0.25)",
    )
    sub.add_argument(
        "--allow-off-rail",
        action="store_true",
        help="fit a log whose cart leaves the scenario's rail (warned) instead of refusing it",
    )
    _add_common(sub, "the fit's interval derivatives")


def add_excite(sub: argparse.ArgumentParser) -> None:
    """The ``excite`` subcommand's arguments."""
    sub.add_argument("file", metavar="FILE", type=Path, help="scenario file: the prior model")
    sub.add_argument(
        "--duration",
        type=float,
        default=20.0,
        metavar="SECONDS",
        help="length of the profile (default 20)",
    )
    sub.add_argument(
        "--rate",
        type=float,
        default=200.0,
        metavar="HZ",
        help="the rig's sample rate the profile is for (default 200)",
    )
    sub.add_argument(
        "--hold",
        type=float,
        default=0.1,
        metavar="SECONDS",
        help="length of each constant-force piece (default 0.1)",
    )
    sub.add_argument(
        "--rms-force",
        type=float,
        metavar="N",
        help="root-mean-square force of the design and of its multisine (default: the most "
        "the multisine can have with the cart on the rail)",
    )
    sub.add_argument(
        "--estimate",
        nargs="+",
        action="extend",
        metavar="NAME",
        help="parameters to make identifiable (default: the five of identify)",
    )
    sub.add_argument(
        "--max-iter",
        type=int,
        default=200,
        metavar="N",
        help="Ipopt iterations of the design (default 200)",
    )
    _add_out(sub)
    _add_common(sub, "the design's information gradient")


def _add_out(sub: argparse.ArgumentParser) -> None:
    sub.add_argument(
        "--out",
        type=Path,
        default=Path("runs"),
        metavar="DIR",
        help="output folder (default: runs)",
    )
    sub.add_argument(
        "--overwrite",
        action="store_true",
        help="replace an existing directory (default: refuse, exit 2)",
    )


def _add_common(sub: argparse.ArgumentParser, compiled: str) -> None:
    sub.add_argument(
        "--jit",
        action=argparse.BooleanOptionalAction,
        default=None,
        help=f"compile {compiled} to C, once per machine, cached on disk (default: the "
        "scenario's ocp.jit)",
    )
    sub.add_argument("--no-plots", action="store_true", help="skip the pictures in plots/")
    sub.add_argument("--json", action="store_true", help="print the JSON body for scripts")


# --- identify ------------------------------------------------------------------------------------
def identify_command(args: argparse.Namespace) -> int:
    """``identify LOG.csv --scenario FILE [--out DIR] [--estimate NAME ...] ...``."""
    from cartpend_ocp.identify.api import IdentifySettings
    from cartpend_ocp.identify.discrete import SEED_ESTIMATED
    from cartpend_ocp.identify.log import LogError, check_log, read_log
    from cartpend_ocp.runs.identification import identify_into, is_identification_dir

    scenario = read_scenario(args.scenario)
    changes = {"estimate": tuple(args.estimate or SEED_ESTIMATED)}
    changes["validate_fraction"] = args.validate_fraction
    settings = _settings(
        IdentifySettings,
        changes
        | {
            "allow_off_rail": args.allow_off_rail,
            "jit": scenario.ocp.jit if args.jit is None else args.jit,
        },
    )
    try:
        log = read_log(args.log)
        check_log(
            log,
            n_estimated=len(settings.estimate),
            rail=tuple(scenario.limits.rail),
            fit_fraction=1.0 - settings.validate_fraction,
            allow_off_rail=settings.allow_off_rail,
        )
    except LogError as err:
        raise BadInputError(err.problems) from None
    check_out(args.out)
    name = safe_name(args.log.stem)
    inputs = (log, scenario, settings)
    path, body = _write(identify_into, inputs, args, name, is_identification_dir)
    if args.json:
        print_json({"identification_dir": str(path.resolve()), **body})
    else:
        print(format_identification(body, path.resolve()))
    return SOLVED if body["status"] == "identified" else NOT_VERIFIED


def _settings(kind: type, values: dict[str, Any]) -> Any:
    """``kind(**values)``, its refusal turned into :class:`BadInputError` naming the option."""
    try:
        return kind(**values)
    except ValueError as err:
        lines = str(err).splitlines()
        raise BadInputError([_as_option(line) for line in lines]) from None


def _as_option(line: str) -> str:
    field, _, reason = line.partition(":")
    return f"{OPTIONS.get(field, field)}:{reason}"


def _write(
    produce: Any, inputs: tuple, args: argparse.Namespace, name: str, ours: Callable
) -> tuple[Path, dict]:
    """``produce(*inputs, out, name, ...)`` with the command's output options.

    ``ours`` recognises a directory of this command: anything else at ``OUT/name`` is never
    replaced, and without ``--overwrite`` neither is one of ours.
    """
    from cartpend_ocp.runs.rundir import NotARunError

    target = args.out / name
    _check_place(target, args.overwrite, ours)
    try:
        return produce(*inputs, args.out, name, plots=not args.no_plots, overwrite=args.overwrite)
    except NotARunError as err:  # something else appeared meanwhile
        raise BadInputError(err.problems) from None
    except FileExistsError:  # appeared meanwhile
        _check_place(target, False, ours)
        raise


def _check_place(target: Path, overwrite: bool, ours: Callable) -> None:
    """Refuse ``target`` when something not ``ours`` is there, or, without ``overwrite``, ours."""
    if not (target.exists() or target.is_symlink()):
        return
    if target.is_symlink() or not ours(target):
        raise BadInputError(
            [
                f"{target}: exists and is not a directory this command wrote; it is never "
                "replaced: move it away or write elsewhere (--out)"
            ]
        )
    if not overwrite:
        raise BadInputError([f"{target}: exists already (use --overwrite to replace it)"])


def format_identification(body: dict[str, Any], path: Path) -> str:
    """An identification on one screen: the estimates, the fit, the warnings, the path."""
    lines = [f"{Path(str(body.get('log'))).name}: {body['status']}  ({body.get('message', '')})"]
    estimates = body.get("estimates") or {}
    if estimates:
        lines += ["", f"  {'parameter':28}{'value':>12}{'std':>11}  {'ci95':25}ci95_total"]
    for name, e in estimates.items():
        lines.append(
            f"  {name:28}{e['value']:>12.5g}{e['std']:>11.2g}  "
            f"{_interval(e['ci95']):25}{_interval(e['ci95_total'])}  {e.get('unit', '')}"
        )
    lines += _fit_lines(body)
    warnings = body.get("warnings") or []
    if warnings:
        lines += ["", "  warnings:", *(f"    - {w}" for w in warnings)]
    return "\n".join([*lines, "", "identification directory:", f"  {path}"])


def _interval(bounds: list[float] | None) -> str:
    return "-" if not bounds else f"[{bounds[0]:.5g}, {bounds[1]:.5g}]"


def _fit_lines(body: dict[str, Any]) -> list[str]:
    """The residuals and the free simulation's errors, over the noise."""
    rms, noise = body.get("residual_rms"), body.get("noise")
    if not rms or not noise:
        return []
    lines = [
        "",
        f"  fit residual rms: x {1e3 * rms['x']:.3f} mm, theta {1e3 * rms['theta']:.3f} mrad "
        f"(noise {1e3 * noise['x']:.3f} mm, {1e3 * noise['theta']:.3f} mrad)",
    ]
    for part in ("fit", "held_out"):
        figures = (body.get("validation") or {}).get(part)
        if figures:
            lines.append(
                f"  free simulation, {part.replace('_', '-')} part ({figures['seconds']:.1f} s): "
                f"x {figures['rms_x_over_noise']:.2f}, theta "
                f"{figures['rms_theta_over_noise']:.2f} noise stds"
            )
    return lines + [f"  {body['samples']} samples, {body['seconds']:.1f} s"]


# --- excite --------------------------------------------------------------------------------------
def excite_command(args: argparse.Namespace) -> int:
    """``excite FILE [--duration 20] [--out DIR] [--rms-force N] ...``."""
    from cartpend_ocp.identify.discrete import SEED_ESTIMATED
    from cartpend_ocp.identify.excite import ExcitationSettings
    from cartpend_ocp.runs.identification import excite_into, is_excitation_dir

    scenario = read_scenario(args.file)
    values = {key: getattr(args, key) for key in ("duration", "rate", "hold", "rms_force")}
    values |= {
        "max_iter": args.max_iter,
        "estimate": tuple(args.estimate or SEED_ESTIMATED),
        "jit": scenario.ocp.jit if args.jit is None else args.jit,
    }
    settings = _settings(ExcitationSettings, values)
    check_out(args.out)
    name = safe_name(f"{scenario.name}-excitation")
    path, body = _write(excite_into, (scenario, settings), args, name, is_excitation_dir)
    if args.json:
        print_json({"excitation_dir": str(path.resolve()), **body})
    else:
        print(format_excitation(body, path.resolve()))
    return SOLVED if body["status"] == "designed" else NOT_VERIFIED


def format_excitation(body: dict[str, Any], path: Path) -> str:
    """A design on one screen: predicted stds against the multisine's, margins, the path."""
    why = body.get("solver_status") or body.get("message", "")
    lines = [f"{body.get('scenario', '')}: {body['status']}  ({why})"]
    ratio = body.get("std_ratio") or {}
    if ratio:
        lines += ["", f"  {'parameter':28}{'design std':>12}{'multisine std':>15}{'ratio':>8}"]
    for name, r in ratio.items():
        lines.append(
            f"  {name:28}{body['predicted_std'][name]:>12.3g}"
            f"{body['multisine_std'][name]:>15.3g}{r:>8.2f}"
        )
    if "rms_force" in body:
        margins = ", ".join(f"{1e3 * m:.0f}" for m in body["rail_margins"])
        lines += [
            "",
            f"  {body['rms_force']:.2f} N rms (multisine {body['reference_rms_force']:.2f} N), "
            f"peak {body['max_abs_force']:.2f} N; rail margins {margins} mm; "
            f"{body['seconds']:.0f} s",
            f"  start the profile at rest, hanging, with the cart at x = {body['start']['x']:g} m",
        ]
    return "\n".join([*lines, "", "excitation directory:", f"  {path}"])
