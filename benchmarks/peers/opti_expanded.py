"""Peer: the same ``Opti`` transcription, expanded to SX, limits detected as simple bounds.

What an expert does to Opti: ``expand`` (SX evaluation and exact sparsity) and
``detect_simple_bounds`` (the start, goal, rail and force rows become Ipopt bounds).
"""

from __future__ import annotations

import opti_mx


class Peer(opti_mx.Peer):
    """:class:`opti_mx.Peer` with ``expand`` and ``detect_simple_bounds``."""

    options = {"expand": True, "detect_simple_bounds": True}
