"""The ``cartpend-ocp`` command line: the only place that knows arguments and exit codes.

Exit codes (``docs/command-line.md``): 0 solved; 1 the solver did not reach a verified solution
(the run directory records why); 2 bad input, one line per problem on stderr and nothing
written; 70 an internal error (a bug); 130 interrupted (Ctrl-C or SIGTERM, also while the
modules are still being imported: this module imports nothing heavy itself).
"""

from __future__ import annotations

import os
import signal
import sys
import traceback
from collections.abc import Sequence
from typing import Any

from cartpend_ocp.cli.codes import (
    BAD_INPUT,
    BROKEN_PIPE,
    INTERNAL_ERROR,
    INTERRUPTED,
    PROG,
    BadInputError,
)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    previous = signal.signal(signal.SIGTERM, _interrupt)  # SIGTERM cleans up as Ctrl-C does
    try:
        return _run(argv)
    except KeyboardInterrupt:
        return _interrupted()
    finally:
        signal.signal(signal.SIGTERM, previous)


def _run(argv: Sequence[str] | None) -> int:
    """Import the commands, parse ``argv`` and run its command under :func:`watch_interrupts`."""
    from cartpend_ocp.cli.parser import build_parser
    from cartpend_ocp.nlp.interrupts import watch_interrupts

    args = build_parser().parse_args(argv)
    with watch_interrupts() as interrupt:
        try:
            return args.command(args)
        except BadInputError as err:
            for line in err.problems:
                print(f"{PROG}: error: {line}", file=sys.stderr)
            return BAD_INPUT
        except BrokenPipeError:  # the reader went away (``... | head``): stop quietly
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
            return BROKEN_PIPE
        except Exception as err:
            if interrupt.requested:  # a C library turned the Ctrl-C into an error
                return _interrupted()
            return _internal_error(err)


def _interrupted() -> int:
    print(f"{PROG}: interrupted", file=sys.stderr)
    return INTERRUPTED


def _internal_error(err: Exception) -> int:
    """A bug: one line for the user, the traceback on request."""
    if os.environ.get("CARTPEND_OCP_DEBUG"):
        traceback.print_exc()
    print(f"{PROG}: internal error: {type(err).__name__}: {err}", file=sys.stderr)
    print(f"{PROG}: (set CARTPEND_OCP_DEBUG=1 to see the traceback)", file=sys.stderr)
    return INTERNAL_ERROR


def _interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt
