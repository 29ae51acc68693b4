"""The design tools' typed errors (one module, so that the spec readers and the closed-loop check share them)."""

from __future__ import annotations

from hmgen.runtime.errors import HmgenError


class SpecError(HmgenError, ValueError):
    """A design spec the optimiser cannot use (names the key)."""
