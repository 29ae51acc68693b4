"""What a parameter of each role may be: one table, read by the parameter
files' loader and by the binding's error messages."""

from __future__ import annotations

import math

from .errors import InvalidParametersError

#: role -> (test, rule as printed); a value is accepted iff finite and test(value).
RULES = {
    "length": (lambda x: x > 0.0, "a length must be > 0"),
    "offset": (lambda x: True, "an offset must be finite"),
    "mass": (lambda x: x >= 0.0, "a mass must be >= 0"),
    "inertia": (lambda x: x >= 0.0, "an inertia must be >= 0"),
    "gravity": (lambda x: True, "gravity must be finite"),
}


def rule_broken(role: str, x: float) -> str | None:
    """The rule of ``role`` that ``x`` breaks, or None."""
    if role not in RULES:
        raise InvalidParametersError(f"unknown parameter role {role!r} in meta.json (known: {', '.join(RULES)})")
    test, rule = RULES[role]
    if not math.isfinite(x):
        return "non-finite value"
    return None if test(x) else rule
