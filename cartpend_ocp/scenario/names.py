"""Run names that are safe as directory names, made the same way everywhere."""

from __future__ import annotations

import hashlib
import re

_UNSAFE = re.compile(r"[^A-Za-z0-9._=+,-]+")


# --- names and places ----------------------------------------------------------------------------
def safe_name(text: str, limit: int = 160) -> str:
    """A filesystem-safe, deterministic directory name for ``text``.

    Characters outside ``A-Z a-z 0-9 . _ = + , -`` become ``_``; a leading dot is escaped; a
    name longer than ``limit`` is cut and suffixed with a short hash of the whole.
    """
    name = _UNSAFE.sub("_", text.strip()) or "run"
    if name.startswith("."):
        name = "_" + name
    if len(name) > limit:
        digest = hashlib.sha1(text.encode()).hexdigest()[:8]
        name = f"{name[: limit - 9]}-{digest}"
    return name
