"""Reading input files with a cap on their size, before any parsing.

A scenario, a warm-start CSV or a rig log is a few kilobytes to a few megabytes; a file much
larger is a mistake (or an attack) that would take minutes and gigabytes to parse. Each reader
has its cap (``docs/scenario.md``); :func:`read_limited` refuses a file past it having read at
most one byte more, so a file that never ends (a pipe, ``/dev/zero``) is refused too.
"""

from __future__ import annotations

from pathlib import Path

MEBIBYTE = 1 << 20


def read_limited(path: str | Path, limit: int, what: str) -> str:
    """The text of ``path`` (UTF-8), refused past ``limit`` bytes.

    Parameters
    ----------
    path : the file.
    limit : the most bytes accepted.
    what : what the file is, for the message (``"scenario file"``, ``"trajectory CSV"``).

    Raises
    ------
    ValueError
        Naming the file, when it is larger than ``limit`` bytes.
    OSError, UnicodeDecodeError
        When it cannot be read, or is not text.
    """
    with open(path, "rb") as f:
        data = f.read(limit + 1)
    if len(data) > limit:
        raise ValueError(f"{path}: larger than {_size(limit)}, the most a {what} may be")
    return data.decode()


def _size(limit: int) -> str:
    """``limit`` bytes in words: ``1 MiB``, ``64 KiB`` or ``1000 bytes``."""
    for unit, name in ((MEBIBYTE, "MiB"), (1024, "KiB")):
        if limit >= unit and limit % unit == 0:
            return f"{limit // unit} {name}"
    return f"{limit} bytes"
