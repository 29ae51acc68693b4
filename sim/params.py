"""Load and validate a five-bar parameter file into the library's ``p[18]``.

File layout (see ``params/table1.toml``)::

    g = 9.81            # m/s^2
    [link.1]            # links 1..4 move: L, Lc [m], m [kg], I [kg m^2]
    L = 0.08
    Lc = 0.006
    m = 0.91
    I = 0.000847
    ...
    [link.5]            # ground link: L [m] only
    L = 0.25

Rules (each error names the file, the field and the rule): every field
present, no unknown key, every value a finite number, L > 0, m >= 0, I >= 0.
``Lc`` may have either sign (a counterweighted crank has its centre of mass
behind the pivot), so only finiteness is required of it.
"""

from __future__ import annotations

import math
import tomllib
import warnings
from pathlib import Path

import numpy as np

from .errors import InvalidParametersError
from .workspace import workspace_warnings


class GeometryWarning(UserWarning):
    """The linkage does not assemble everywhere, or comes near a singular
    configuration, somewhere on the (q1, q2) torus."""

#: Order of ``p[18]`` as declared in ``generated/fivebar.h``.
PARAM_NAMES = (
    "L1", "L2", "L3", "L4", "L5",
    "Lc1", "Lc2", "Lc3", "Lc4",
    "m1", "m2", "m3", "m4",
    "I1", "I2", "I3", "I4",
    "g",
)
MOVING_FIELDS = ("L", "Lc", "m", "I")
UNITS = {"L": "m", "Lc": "m", "m": "kg", "I": "kg m^2", "g": "m/s^2"}


def _fail(path, field: str, rule: str):
    raise InvalidParametersError(f"{path}: {field}: {rule}")


def _number(path, field: str, value, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        _fail(path, field, f"must be a number in {unit}, got {type(value).__name__} {value!r}")
    x = float(value)
    if not math.isfinite(x):
        _fail(path, field, f"non-finite value {value!r}")
    return x


def parse_params(doc: dict, path: str | Path = "<params>") -> np.ndarray:
    """Validate an already-parsed parameter document; return ``p`` of shape (18,)."""
    for key in doc:
        if key not in ("g", "link"):
            _fail(path, key, "unknown key (expected 'g' and [link.1] .. [link.5])")
    if "g" not in doc:
        _fail(path, "g", "missing (gravitational acceleration, m/s^2)")
    if "link" not in doc:
        _fail(path, "link", "missing ([link.1] .. [link.5] tables)")
    links = doc["link"]
    if not isinstance(links, dict):
        _fail(path, "link", "must be a table of [link.1] .. [link.5]")
    for key in links:
        if key not in ("1", "2", "3", "4", "5"):
            _fail(path, f"link.{key}", "unknown key (links are numbered 1..5)")
    values: dict[str, float] = {}
    for i in range(1, 6):
        name = f"link.{i}"
        if str(i) not in links:
            _fail(path, name, "missing")
        tab = links[str(i)]
        if not isinstance(tab, dict):
            _fail(path, name, "must be a table")
        fields = MOVING_FIELDS if i <= 4 else ("L",)
        for key in tab:
            if key not in fields:
                _fail(path, f"{name}.{key}", f"unknown key (expected {', '.join(fields)})")
        for f in fields:
            field = f"{name}.{f}"
            if f not in tab:
                _fail(path, field, f"missing ({UNITS[f]})")
            x = _number(path, field, tab[f], UNITS[f])
            if f == "L" and x <= 0.0:
                _fail(path, field, f"non-positive length {x!r} m (must be > 0)")
            if f == "m" and x < 0.0:
                _fail(path, field, f"negative mass {x!r} kg (must be >= 0)")
            if f == "I" and x < 0.0:
                _fail(path, field, f"negative inertia {x!r} kg m^2 (must be >= 0)")
            values[f"{f}{i}"] = x
    values["g"] = _number(path, "g", doc["g"], UNITS["g"])
    p = np.array([values[n] for n in PARAM_NAMES], dtype=np.float64)
    # A valid parameter set may still describe a linkage that cannot
    # assemble, or passes near a singularity, somewhere on the (q1, q2)
    # torus: legal, but the user should hear where before a run stops there.
    for w in workspace_warnings(p):
        warnings.warn(f"{path}: {w}", GeometryWarning, stacklevel=2)
    return p


def load_params(path: str | Path) -> np.ndarray:
    """Read a parameter TOML file.

    Parameters
    ----------
    path : path
        TOML file in the layout above.

    Returns
    -------
    numpy.ndarray, shape (18,)
        ``p`` in the library's order (:data:`PARAM_NAMES`), SI units.

    Raises
    ------
    InvalidParametersError
        Naming the file, the field and the rule broken.
    """
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            doc = tomllib.load(fh)
    except OSError as exc:
        raise InvalidParametersError(f"{path}: cannot read parameter file: {exc.strerror}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise InvalidParametersError(f"{path}: not valid TOML: {exc}") from exc
    return parse_params(doc, path)
