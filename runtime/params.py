"""Load and validate a parameter file into a library's ``p[np]``, for any mechanism.

A parameter file is flat TOML keyed on the parameter names of the
mechanism's meta.json (see ``params/table1.toml``)::

    mechanism = "fivebar"   # optional; must match the mechanism it is loaded for
    L1 = 0.08               # m
    Lc1 = 0.006             # m
    ...

Rules (each error names the file, the key and the rule): every parameter
present, no other key, every value a finite number, and the rule of the
parameter's role in meta.json (:data:`RULES`).  An offset (a mass-centre
distance) may have either sign - a counterweighted crank has its centre of
mass behind the pivot - so only finiteness is asked of it.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np

from hmgen.codegen import cbuild

from .binding import Library, load_meta
from .errors import InvalidParametersError, UnverifiedLibraryError
from .parameter_rules import RULES, rule_broken  # noqa: F401  (part of this module's API)
from .workspace import workspace_warnings


class GeometryWarning(UserWarning):
    """The linkage does not assemble everywhere, or comes near a singular
    configuration, somewhere on the torus of its independent angles."""


# Shown once per distinct message (a scenario often loads one file twice).
_WARNED: dict = {}


def _fail(path, key: str, rule: str):
    raise InvalidParametersError(f"{path}: {key}: {rule}")


def _resolve(doc: dict, path, mechanism: str | None, lib, meta: dict | None) -> tuple[str, dict]:
    """(mechanism name, its meta.json) for a parameter document."""
    if lib is not None:
        meta = lib.meta
    if meta is not None:
        known = meta.get("prefix") or meta["functions"][0]["name"].split("_", 1)[0]
        if mechanism is not None and mechanism != known:
            raise ValueError(f"mechanism {mechanism!r} given with the meta.json of {known!r}")
        mechanism = known
    stated = doc.get("mechanism")
    if stated is not None:
        if not isinstance(stated, str):
            _fail(path, "mechanism", f"must be a string naming the mechanism, got {stated!r}")
        if mechanism is not None and stated != mechanism:
            _fail(path, "mechanism", f"the file is for {stated!r} but is loaded for {mechanism!r}")
        mechanism = stated
    mechanism = mechanism or cbuild.default_mechanism()
    if meta is None:
        if mechanism not in cbuild.mechanisms():
            _fail(path, "mechanism", f"unknown mechanism {mechanism!r} (known: {', '.join(cbuild.mechanisms())})")

        meta_path = cbuild.paths(mechanism).meta
        if not meta_path.exists():
            raise InvalidParametersError(f"{path}: no {meta_path} for mechanism {mechanism!r}: run `make derive`")
        meta = load_meta(meta_path)
    return mechanism, meta


def parse_params(doc: dict, path: str | Path = "<params>", mechanism: str | None = None, *, lib=None,
                 meta: dict | None = None, check_geometry: bool = True) -> np.ndarray:
    """Validate an already-parsed parameter document; return ``p`` of shape (np,).

    The mechanism is ``mechanism``, else that of ``lib`` or ``meta``, else
    the file's ``mechanism`` key, else the default (the five-bar); a file
    that names another mechanism is refused.  With ``check_geometry`` the
    torus of the independent angles is sampled with ``lib`` (default: the
    mechanism's built library, skipped while it is not built) and every
    finding issued as one :class:`GeometryWarning` line.
    """
    mechanism, meta = _resolve(doc, path, mechanism, lib, meta)
    specs = meta["parameters"]
    names = [s["name"] for s in specs]
    for key in doc:
        if key != "mechanism" and key not in names:
            _fail(path, key, f"unknown key (the parameters of {mechanism} are {', '.join(names)}; "
                             "plus an optional mechanism = \"...\")")
    values = []
    for s in specs:
        key, unit = s["name"], s["unit"]
        if key not in doc:
            what = f"{s['description']}, " if s.get("description") else ""
            _fail(path, key, f"missing ({what}{s['role']} in {unit})")
        v = doc[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            _fail(path, key, f"must be a number in {unit}, got {type(v).__name__} {v!r}")
        try:
            value = float(v)
        except OverflowError:
            _fail(path, key, f"{str(v)[:12]}... ({len(str(v))} digits) {unit}: too large for a double "
                             f"(at most {np.finfo(float).max:.3g})")
        why = rule_broken(s["role"], value)
        if why:
            _fail(path, key, f"{v!r} {unit}: {why}")
        values.append(value)
    p = np.array(values, dtype=np.float64)
    if check_geometry:
        _warn_geometry(p, path, mechanism, lib)
    return p


def _warn_geometry(p: np.ndarray, path, mechanism: str, lib) -> None:
    # A valid parameter set may still describe a linkage that cannot
    # assemble, or passes near a singularity, somewhere on the torus: legal,
    # but the user should hear where before a run stops there.
    if lib is None:
        paths = cbuild.paths(mechanism)
        if not paths.lib.exists():
            return
        try:
            lib = Library(paths.lib, paths.meta)
        except UnverifiedLibraryError:
            return  # advisory only: no unverified C is called for it
    for w in workspace_warnings(lib, p):
        # warn_explicit with the parameter file as the location and line 0:
        # Python then prints one line, "FILE:0: GeometryWarning: ...", with
        # no echoed source line.
        warnings.warn_explicit(w, GeometryWarning, str(path), 0, registry=_WARNED)


def load_params(path: str | Path, mechanism: str | None = None, *, lib=None, meta: dict | None = None,
                check_geometry: bool = True) -> np.ndarray:
    """Read a parameter TOML file.

    Parameters
    ----------
    path : path
        TOML file in the layout above.
    mechanism : str, optional
        Mechanism name (a key of the registry); see :func:`parse_params`.
    lib : runtime.binding.Library, optional
        The library whose meta.json defines the parameters (and which samples
        the workspace).
    meta : dict, optional
        A meta.json to validate against instead (no library needed).

    Returns
    -------
    numpy.ndarray, shape (np,)
        ``p`` in the library's storage order, SI units.

    Raises
    ------
    InvalidParametersError
        Naming the file, the key and the rule broken.
    """
    from hmgen.runtime.textfile import read_toml

    path = Path(path)
    doc = read_toml(path, "parameter file", InvalidParametersError)
    return parse_params(doc, path, mechanism, lib=lib, meta=meta, check_geometry=check_geometry)


def param_names(mechanism: str | None = None) -> tuple[str, ...]:
    """Parameter names of ``mechanism`` (default: the registry's first), in storage order."""
    _, meta = _resolve({}, "<names>", mechanism, None, None)
    return tuple(s["name"] for s in meta["parameters"])
