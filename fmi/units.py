"""meta.json unit strings as FMI unit definitions (SI base-unit exponents).

The meta writes units as text ("kg m^2", "m/s^2", "N m s/rad"); an FMI
importer needs each one's exponents of kg, m, s and rad.  Only the words
below occur in the generated meta files; any other word is refused, so a
new unit in a description fails the FMU build instead of being written
without its dimension.
"""

from __future__ import annotations

from collections import Counter

from .errors import FmuError

# Each word's exponents over the SI base units FMI names (kg, m, s, rad).
_WORDS = {
    "kg": {"kg": 1},
    "m": {"m": 1},
    "s": {"s": 1},
    "rad": {"rad": 1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "J": {"kg": 1, "m": 2, "s": -2},
    "1": {},
}
BASE_ORDER = ("kg", "m", "s", "rad")


def _side(text: str, sign: int, unit: str, into: Counter) -> None:
    for word in text.split():
        name, _, power = word.partition("^")
        if name not in _WORDS:
            raise FmuError(f"unit {unit!r}: unknown word {name!r} (known: {', '.join(_WORDS)})")
        try:
            n = int(power) if power else 1
        except ValueError:
            raise FmuError(f"unit {unit!r}: exponent {power!r} is not an integer") from None
        for base, e in _WORDS[name].items():
            into[base] += sign * n * e


def exponents(unit: str) -> dict[str, int]:
    """``"kg m^2"`` -> ``{"kg": 1, "m": 2}``: the nonzero base exponents, in FMI's order."""
    num, slash, den = unit.partition("/")
    if "/" in den:
        raise FmuError(f"unit {unit!r}: more than one '/'")
    total: Counter = Counter()
    _side(num, 1, unit, total)
    if slash:
        _side(den, -1, unit, total)
    return {b: total[b] for b in BASE_ORDER if total[b] != 0}


def definitions(units) -> list[dict]:
    """One record per distinct unit (sorted by name): ``{"name", "base"}``."""
    return [{"name": u, "base": exponents(u)} for u in sorted(set(u for u in units if u))]
