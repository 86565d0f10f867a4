"""Run names that are safe as directory names, made the same way everywhere."""

from __future__ import annotations

import hashlib
import re
import unicodedata

_UNSAFE = re.compile(r"[^A-Za-z0-9._=+,-]+")
RESERVED = ("summary.csv",)
"""Names a batch writes in its output folder itself (its summary table), so never a run's
(compared without case: some file systems ignore it)."""


# --- names and places ----------------------------------------------------------------------------
def safe_name(text: str, limit: int = 160) -> str:
    """A filesystem-safe, deterministic directory name for ``text``.

    Characters outside ``A-Z a-z 0-9 . _ = + , -`` become ``_``; a leading dot is escaped. A
    name that had characters beyond ASCII (``日本``), or is longer than ``limit``, is cut to
    fit and suffixed with a short hash of the whole (Unicode normalised to NFC), so that
    distinct names stay distinct.
    """
    text = unicodedata.normalize("NFC", text)
    name = _UNSAFE.sub("_", text.strip()) or "run"
    if name.startswith("."):
        name = "_" + name
    if len(name) > limit or not text.strip().isascii():
        digest = hashlib.sha1(text.encode()).hexdigest()[:8]
        name = f"{name[: limit - 9]}-{digest}"
    return name


def reserved(name: str) -> bool:
    """True when the run directory of ``name`` would take a name of :data:`RESERVED`."""
    return safe_name(name).casefold() in RESERVED
