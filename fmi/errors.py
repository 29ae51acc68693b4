"""The exceptions of ``hmgen.fmi``: every refusal names what it refuses."""

from __future__ import annotations

from hmgen import HmgenError


class FmuError(HmgenError):
    """An FMU cannot be written as asked (bad option, mechanism, parameter or start state)."""


class FmuBuildError(FmuError, RuntimeError):
    """The compiler refused the FMU's sources (its output is in the message)."""
