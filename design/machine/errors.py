"""Typed errors of the machine co-design (all are ``hmgen.HmgenError``)."""

from __future__ import annotations

from hmgen.runtime.errors import HmgenError


class DesignError(HmgenError):
    """Base class of the co-design's errors."""


class SpecError(DesignError, ValueError):
    """A task spec the co-design cannot use (the message names the file and key)."""


class NoFeasibleStartError(DesignError):
    """Every start failed: IPOPT found no design meeting the constraints."""


class ProofFault(DesignError):
    """The C loop of the proof faulted (the CLI exits 3)."""
