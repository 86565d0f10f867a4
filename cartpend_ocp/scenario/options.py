"""Ipopt options from ``solver.ipopt``, checked when a scenario is loaded.

Options that name files (:data:`FILE_OPTIONS`) are refused outright: Ipopt opens (and empties)
an output file, reads an options file and loads a linear-solver library as soon as a solver is
built, so a scenario may name none of them, and checking one would already do the harm. For
the others Ipopt itself is asked (:func:`ipopt_refusal`), with no options file read and no
output file, so an unknown name, a value of the wrong type or out of the option's range is
refused at load rather than when a solve starts.
"""

from __future__ import annotations

import contextlib
import functools
import math
import os
import sys
from collections.abc import Iterator
from typing import Any

import casadi as ca

from cartpend_ocp.scenario.errors import number_hint, show

FILE_OPTIONS = {
    "output_file": "Ipopt's output goes to the run's solve.log, file_print_level sets its detail",
    "option_file_name": "options are given here, in solver.ipopt",
    "hsllib": "it loads a library of code",
    "pardisolib": "it loads a library of code",
}
"""The Ipopt options that name a file, and why a scenario may not set them."""
CONSOLE_OPTIONS = ("print_level", "sb")
"""Options of Ipopt's printing on the terminal, which a solve keeps silent (:func:`log_only`)."""


def option_problems(key: Any, value: Any) -> Iterator[str]:
    """What is wrong with one Ipopt option: a name, and a text, whole or finite number."""
    if not isinstance(key, str) or not key.isidentifier():
        yield f"{show(key)} is not an option name"
    elif key.lower() in FILE_OPTIONS:
        yield f"{key}: names a file, which a scenario may not do ({FILE_OPTIONS[key.lower()]})"
    elif isinstance(value, bool) or not isinstance(value, str | int | float):
        yield f"{key}: expected text or a number, got {show(value)}"
    elif isinstance(value, float) and not math.isfinite(value):
        yield f"{key}: must be a finite number, got {show(value)}"
    elif key == "max_wall_time" and not (isinstance(value, int | float) and value > 0):
        yield f"max_wall_time: must be a number of seconds > 0, got {show(value)}"
    elif (refusal := ipopt_refusal(key, value)) is not None:
        yield f"{key}: {refusal}"


def log_only(options: dict[str, Any]) -> dict[str, Any]:
    """``options`` with Ipopt silent on the terminal, its output in the log file only.

    A ``print_level`` asked for becomes the log's ``file_print_level`` (unless that is given
    too); the terminal's ``print_level`` is 0 and the banner off (``sb: yes``). So stdout
    holds only what the command prints (``--json``), whatever the scenario asks.
    """
    chosen = {key: value for key, value in options.items() if key not in CONSOLE_OPTIONS}
    if "print_level" in options:
        chosen.setdefault("file_print_level", options["print_level"])
    return {**chosen, "print_level": 0, "sb": "yes"}


@functools.lru_cache(maxsize=512)
def ipopt_refusal(key: str, value: str | int | float) -> str | None:
    """Why Ipopt refuses the option ``key: value``, or None if it accepts it.

    Ipopt itself is asked: a solver of a one-variable problem is built with the option (about
    1 ms), so an unknown name, a value of the wrong type or out of the option's range is
    refused when the scenario is loaded rather than when its first solve starts.
    """
    if key.lower() in FILE_OPTIONS:  # never given to Ipopt, even to check
        return "names a file"
    x = ca.SX.sym("x")
    options = {"print_level": 0, "sb": "yes", key: value, "option_file_name": ""}
    try:
        with _quiet_stdout():  # Ipopt prints its complaint and the option's documentation
            ca.nlpsol("option_check", "ipopt", {"x": x, "f": x**2}, {"ipopt": options})
    except RuntimeError as err:
        text = str(err)
        if "No such IPOPT option" in text:
            return "no such Ipopt option"
        if "type mismatch" in text:
            hint = number_hint(value)
            return f"Ipopt expects another type of value for it, got {show(value)}{hint}"
        return f"Ipopt refuses the value {show(value)} (see Ipopt's options reference)"
    return None


@contextlib.contextmanager
def _quiet_stdout() -> Iterator[None]:
    """Silence file descriptor 1 (what C libraries print) for the duration."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 1)
            yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)
