"""The one module through which Python talks to a generated library.

Everything above this file (simulation, tests, benchmarks) sees numpy arrays
and typed exceptions; everything below it is the C API of one mechanism,
``generated/<p>.h``.  Every name, size and storage order comes from the
``<p>_meta.json`` the code generator writes next to the header (see
docs/contract.md): this module types in no number the derivation decides,
and it loads the slider-crank as it loads the five-bar.

>>> lib = library("slidercrank")
>>> lib.dependent_angles(p, +1, [0.3])          # -> q_dep, shape (ndep,)
>>> lib.mass_matrix(p, +1, [0.3])               # -> D, shape (nq, nq)
"""

from __future__ import annotations

import ctypes
import json
import os
from pathlib import Path

import numpy as np

from hmgen.codegen import cbuild

from . import errors, stamp
from .parameter_rules import rule_broken

_DP = ctypes.POINTER(ctypes.c_double)
_CTYPES = {"const double *": _DP, "double *": _DP, "int": ctypes.c_int, "double": ctypes.c_double}

# Status name (as in meta["status"], without the prefix) -> exception class.
# A status the generator adds later and this table lacks still raises, as
# the base class LibraryStatusError.
STATUS_CLASSES = {
    "ERR_NULL_POINTER": errors.NullPointerError,
    "ERR_NONFINITE_INPUT": errors.NonFiniteInputError,
    "ERR_INVALID_PARAMETERS": errors.InvalidParametersStatus,
    "ERR_INVALID_MODE": errors.InvalidModeError,
    "ERR_NOT_ASSEMBLED": errors.NotAssembledError,
    "ERR_SINGULAR": errors.SingularConfigurationError,
    "ERR_SINGULAR_INERTIA": errors.SingularInertiaError,
    "ERR_NONFINITE_OUTPUT": errors.NonFiniteOutputError,
    "ERR_INVALID_GAIN": errors.InvalidGainError,
    "ERR_UNREACHABLE": errors.UnreachableTargetError,
}


def load_meta(path: Path | str | None = None, name: str | None = None) -> dict:
    """Read ``<p>_meta.json`` (default: mechanism ``name``'s, see codegen/cbuild.py)."""
    path = Path(path) if path is not None else cbuild.paths(name).meta
    with open(path, encoding="utf-8") as fh:
        return json.load(fh)


def dimensions(meta: dict) -> dict:
    """``{"nq", "ndep", "np", "ntheta", ...}`` of a meta document."""
    if "dimensions" in meta:
        return {k: int(v) for k, v in meta["dimensions"].items()}
    # A meta.json from before the dimension record (generated/ until the
    # contract of docs/contract.md is regenerated): the same numbers, flat.
    return {"nq": int(meta["nq"]), "ndep": len(meta["q_dep"]), "np": int(meta["np"]),
            "ntheta": int(meta["ntheta"])}


def _prefix(meta: dict) -> str:
    if "prefix" in meta:
        return meta["prefix"]
    return meta["functions"][0]["name"].split("_", 1)[0]


def mode_value(v, allowed, function: str, status: int = -4, message: str = "invalid assembly mode") -> int:
    """``v`` as the C int of an assembly mode, or :class:`errors.ModeArgumentError`.

    Only an exact int (Python or numpy integer, not bool) in ``allowed`` (the
    meta's ``modes`` -> ``values``) is taken: ``int()`` would truncate 1.9 and
    parse '1', and ctypes would wrap 2**32 + 1 to +1.  ``status`` and
    ``message`` are the library's ERR_INVALID_MODE code and text.
    """
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)) or int(v) not in allowed:
        raise errors.ModeArgumentError(status, function, message, v, allowed)
    return int(v)


def mode_values(meta: dict) -> tuple[int, ...]:
    """The assembly modes a mechanism accepts (meta ``modes`` -> ``values``;
    +1 and -1 for a meta from before that record)."""
    modes = meta.get("modes") or {}
    return tuple(int(v) for v in modes.get("values", (1, -1)))


def _as_vector(x, n: int, name: str) -> np.ndarray:
    a = np.ascontiguousarray(x, dtype=np.float64)
    if a.shape == () and n == 1:
        a = a.reshape(1)
    if a.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},), got {a.shape}")
    return a


class Library:
    """ctypes view of one compiled generated library.

    Parameters
    ----------
    lib_path : path, optional
        Shared library (default ``codegen.cbuild.paths(name).lib``).
    meta_path : path, optional
        Its ``<p>_meta.json`` (default ``codegen.cbuild.paths(name).meta``).
    name : str, optional
        Mechanism name (default: the registry's first, the five-bar).

    One method per entry of ``meta["functions"]``, named after the C function
    without its ``<p>_`` prefix, taking the C arguments except the outputs in
    C order: ``p`` / ``p_hat`` of shape (np,), ``mode`` (+1 or -1), state and
    gain vectors of their meta length (nq for q, dq, ...; a bare number is
    taken for a length-1 vector), ``phi`` a float.  Outputs are new numpy
    arrays of their meta length, matrices reshaped (rows, cols) from the
    library's column-major storage; a function with several outputs returns a
    tuple.  A non-OK status raises the matching
    :class:`errors.LibraryStatusError` subclass naming the function and the
    inputs.

    Attributes
    ----------
    meta : dict
        The parsed meta.json.
    prefix : str
        C prefix, e.g. ``"fivebar"``.
    nq, ndep, np, ntheta : int
        Independent and dependent coordinates, parameters, base parameters.
    param_names, theta_names, q_names, qdep_names : tuple of str
        In storage order.
    status_codes : dict
        Status name (``"OK"``, ``"ERR_SINGULAR"``, ...) -> code.
    """

    def __init__(self, lib_path: Path | str | None = None, meta_path: Path | str | None = None,
                 name: str | None = None, *, stamp_path: Path | str | None = None, unverified_by: str | None = None):
        paths = None if (lib_path is not None and meta_path is not None) else cbuild.paths(name)
        self.lib_path = Path(lib_path) if lib_path is not None else paths.lib
        if not self.lib_path.exists():
            raise FileNotFoundError(f"{self.lib_path} does not exist; run `make lib` first")
        meta_path = Path(meta_path) if meta_path is not None else paths.meta
        self.meta = load_meta(meta_path)
        self.prefix = _prefix(self.meta)
        # The trust boundary: C that the gate has not passed is not called,
        # except through the named door, unverified().
        if unverified_by is None:
            self.stamp = stamp.require_verified(meta_path.parent, stamp_path or stamp.stamp_beside(self.lib_path,
                                                                                                   self.prefix))
        else:
            self.stamp = None
        self.trusted_as = unverified_by
        self.dims = dimensions(self.meta)
        self.nq, self.ndep, self.np, self.ntheta = (self.dims[k] for k in ("nq", "ndep", "np", "ntheta"))
        self.param_names = tuple(p["name"] for p in self.meta["parameters"])
        self.theta_names = tuple(t["name"] for t in self.meta["theta"])
        self.q_names, self.qdep_names = tuple(self.meta["q_ind"]), tuple(self.meta["q_dep"])
        if len(self.param_names) != self.np:
            raise ValueError(f"{self.lib_path}: meta lists {len(self.param_names)} parameters, np = {self.np}")
        self.status_codes = {k: int(v) for k, v in self.meta["status"].items()}
        self._status_class = {code: STATUS_CLASSES.get(k, errors.LibraryStatusError)
                              for k, code in self.status_codes.items() if code != 0}
        self.lib = ctypes.CDLL(str(self.lib_path))
        self._message = getattr(self.lib, f"{self.prefix}_status_message")
        self._message.restype = ctypes.c_char_p
        self._message.argtypes = [ctypes.c_int]
        self.functions = {}
        for spec in self.meta["functions"]:
            short = spec["name"].removeprefix(self.prefix + "_")
            cf = getattr(self.lib, spec["name"])
            cf.restype = ctypes.c_int
            cf.argtypes = [_CTYPES[a["ctype"]] for a in spec["args"]]
            self.functions[short] = spec
            setattr(self, short, self._method(short, spec, cf))

    # ------------------------------------------------------------------ helpers
    def status_message(self, status: int) -> str:
        return self._message(int(status)).decode("ascii")

    def raise_for(self, status: int, function: str, inputs: dict, p=None) -> None:
        if status == 0:
            return
        cls = self._status_class.get(status, errors.LibraryStatusError)
        message = self.status_message(status)
        if p is not None and status == self.status_codes.get("ERR_INVALID_PARAMETERS"):
            # The C status cannot say which entry broke which rule; the meta
            # knows each parameter's role, so say it here.
            broken = self.parameter_problems(p)
            if broken:
                message += ": " + "; ".join(broken)
        raise cls(status, function, message, inputs)

    def parameter_problems(self, p) -> list[str]:
        """Human-readable list of the rules ``p`` breaks (empty if none)."""
        out = []
        for spec, v in zip(self.meta["parameters"], np.asarray(p, dtype=float)):
            why = rule_broken(spec["role"], float(v))
            if why:
                out.append(f"{spec['name']} = {v:.6g} {spec['unit']}: {why}")
        return out

    def output_shape(self, arg: dict) -> tuple[int, ...]:
        """numpy shape of output ``arg`` (a meta argument record)."""
        if "shape" in arg:
            shape = tuple(int(n) for n in arg["shape"])
        else:
            shape = (int(arg["length"]),)
        if int(np.prod(shape)) != int(arg["length"]):
            raise ValueError(f"{self.prefix}: output {arg['name']} of length {arg['length']} "
                             f"cannot have shape {shape}")
        return shape

    def _method(self, short: str, spec: dict, cf):
        args = spec["args"]
        ins = [a for a in args if a["role"] != "out"]
        outs = [(a["name"], self.output_shape(a)) for a in args if a["role"] == "out"]
        fname = spec["name"]
        allowed = mode_values(self.meta)
        code = self.status_codes.get("ERR_INVALID_MODE", -4)
        mode_status = (code, self.status_message(code))

        def call(*values):
            if len(values) != len(ins):
                raise TypeError(f"{short}() takes {len(ins)} arguments ({', '.join(a['name'] for a in ins)}), "
                                f"got {len(values)}")
            cargs, inputs, p = [], {}, None
            for a, v in zip(ins, values):
                role = a["role"]
                if role == "mode":
                    v = mode_value(v, allowed, fname, *mode_status)
                    cargs.append(v)
                elif role == "phi":
                    v = float(v)
                    cargs.append(ctypes.c_double(v))
                else:
                    v = _as_vector(v, int(a["length"]), a["name"])
                    cargs.append(v.ctypes.data_as(_DP))
                    if role == "params":
                        p = v
                        continue
                inputs[a["name"]] = v
            results = [np.zeros(int(np.prod(shape))) for _, shape in outs]
            st = cf(*cargs, *[r.ctypes.data_as(_DP) for r in results])
            self.raise_for(st, fname, inputs, p)
            shaped = [r.reshape(shape, order="F") if len(shape) > 1 else r for r, (_, shape) in zip(results, outs)]
            return shaped[0] if len(shaped) == 1 else tuple(shaped)

        call.__name__ = short
        call.__doc__ = (f"{fname}({', '.join(a['name'] for a in ins)}) -> "
                        f"{', '.join(f'{n} {s}' for n, s in outs)}")
        return call





def unverified_library(lib_path: Path | str, meta_path: Path | str, *, who: str) -> Library:
    """The one door to C that no stamp covers: for the gate (which decides
    whether to write the stamp) and the mutation and test tooling (which
    build variants on purpose).  ``who`` names the caller; the Library keeps
    it in ``trusted_as``."""
    if not who:
        raise ValueError("unverified_library needs who: the tool that takes responsibility for the build")
    return Library(lib_path, meta_path, unverified_by=who)


def library(name: str | None = None, lib_path: Path | str | None = None) -> Library:
    """Load mechanism ``name``'s library (default: the registry's first).

    ``lib_path`` (or, for the default mechanism, ``$HMGEN_LIB``) replaces
    the library file, e.g. a sanitiser or mutant build of the same sources.
    """
    if lib_path is None and name is None:
        lib_path = os.environ.get("HMGEN_LIB")
    p = cbuild.paths(name)
    return Library(lib_path or p.lib, p.meta, name)
