"""Exit codes, the program's name and the bad-input error: what every command module shares.

Imports nothing heavy, so that :mod:`cartpend_ocp.cli.main` can catch a Ctrl-C while the rest
is still being imported.
"""

from __future__ import annotations

import signal
from collections.abc import Sequence

SOLVED = 0
"""Exit code: solved and verified (for ``analytic``, ``plot``...: done)."""
NOT_VERIFIED = 1
"""Exit code: the solver did not reach a verified solution; the run directory says why."""
BAD_INPUT = 2
"""Exit code: bad input, one line per problem on stderr, nothing written."""
INTERNAL_ERROR = 70
"""Exit code: a bug in cartpend-ocp (``EX_SOFTWARE`` of sysexits.h); one line on stderr."""
INTERRUPTED = 130
"""Exit code: Ctrl-C or SIGTERM; nothing half-written is left."""
BROKEN_PIPE = 128 + signal.SIGPIPE
"""Exit code when stdout's reader closed early, as a shell reports a process ended by SIGPIPE."""
PROG = "cartpend-ocp"


class BadInputError(Exception):
    """Input refused before anything is written; ``problems`` holds one line each."""

    def __init__(self, problems: Sequence[str]) -> None:
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))
