"""The one module through which Python talks to ``libfivebar.so``.

Everything above this file (simulation, tests, benchmarks) sees numpy arrays
and typed exceptions; everything below it is the C API declared in
``generated/fivebar.h``.  The dimensions and status codes are read from
``generated/fivebar_meta.json``, which the code generator writes next to the
header, so this module never hard-codes a number the derivation decides.
"""

from __future__ import annotations

import ctypes
import json
import os
from pathlib import Path

import numpy as np

from . import errors

REPO = Path(__file__).resolve().parent.parent
DEFAULT_LIB = REPO / "build" / "libfivebar.so"
DEFAULT_META = REPO / "generated" / "fivebar_meta.json"

_DP = ctypes.POINTER(ctypes.c_double)

# status name (as in the header, without the FIVEBAR_ prefix) -> exception class
_STATUS_CLASSES = {
    "ERR_NULL_POINTER": errors.NullPointerError,
    "ERR_NONFINITE_INPUT": errors.NonFiniteInputError,
    "ERR_INVALID_PARAMETERS": errors.InvalidParametersStatus,
    "ERR_INVALID_MODE": errors.InvalidModeError,
    "ERR_NOT_ASSEMBLED": errors.NotAssembledError,
    "ERR_SINGULAR": errors.SingularConfigurationError,
    "ERR_SINGULAR_INERTIA": errors.SingularInertiaError,
    "ERR_NONFINITE_OUTPUT": errors.NonFiniteOutputError,
    "ERR_INVALID_GAIN": errors.InvalidGainError,
}


def load_meta(path: Path | str = DEFAULT_META) -> dict:
    with open(path, encoding="utf-8") as fh:
        return json.load(fh)


def _vec(x, n: int, name: str) -> np.ndarray:
    a = np.ascontiguousarray(x, dtype=np.float64)
    if a.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},), got {a.shape}")
    return a


def _ptr(a: np.ndarray):
    return a.ctypes.data_as(_DP)


class FiveBar:
    """ctypes view of one compiled ``libfivebar.so``.

    Parameters
    ----------
    lib_path : path, optional
        Shared library to load (default ``build/libfivebar.so``).
    meta_path : path, optional
        The ``fivebar_meta.json`` generated with it.

    Every model method takes the parameter vector ``p`` (shape (18,), order as
    in the header), the assembly ``mode`` (+1 or -1) and state vectors of shape
    (2,), and returns new numpy arrays.  A non-OK status raises the matching
    :class:`errors.LibraryStatusError` subclass naming the function and the
    inputs.
    """

    def __init__(self, lib_path: Path | str = DEFAULT_LIB, meta_path: Path | str = DEFAULT_META):
        self.lib_path = Path(lib_path)
        if not self.lib_path.exists():
            raise FileNotFoundError(f"{self.lib_path} does not exist; run `make lib` first")
        self.meta = load_meta(meta_path)
        self.nq = int(self.meta["nq"])
        self.np = int(self.meta["np"])
        self.ntheta = int(self.meta["ntheta"])
        self.status_codes = {k: int(v) for k, v in self.meta["status"].items()}
        self._status_class = {self.status_codes[k]: c for k, c in _STATUS_CLASSES.items() if k in self.status_codes}
        self.lib = ctypes.CDLL(str(self.lib_path))
        self.lib.fivebar_status_message.restype = ctypes.c_char_p
        self.lib.fivebar_status_message.argtypes = [ctypes.c_int]
        for fn in self.meta["functions"]:
            cf = getattr(self.lib, fn["name"])
            cf.restype = ctypes.c_int
            cf.argtypes = [_ctype(a["ctype"]) for a in fn["args"]]

    # ------------------------------------------------------------------ helpers
    def status_message(self, status: int) -> str:
        return self.lib.fivebar_status_message(int(status)).decode("ascii")

    def raise_for(self, status: int, function: str, inputs: dict, p=None) -> None:
        if status == 0:
            return
        cls = self._status_class.get(status, errors.LibraryStatusError)
        message = self.status_message(status)
        if p is not None and status == self.status_codes.get("ERR_INVALID_PARAMETERS"):
            # The C status cannot say which entry broke which rule; the
            # metadata knows each parameter's role, so say it here.
            broken = self.parameter_problems(p)
            if broken:
                message += ": " + "; ".join(broken)
        raise cls(status, function, message, inputs)

    def parameter_problems(self, p) -> list[str]:
        """Human-readable list of the rules ``p`` breaks (empty if none)."""
        out = []
        for spec, v in zip(self.meta["parameters"], np.asarray(p, dtype=float)):
            name, role = spec["name"], spec["role"]
            if not np.isfinite(v):
                out.append(f"{name} = {v} is not finite")
            elif role == "length" and not v > 0:
                out.append(f"{name} = {v:.6g} {spec['unit']}: a length must be > 0")
            elif role in ("mass", "inertia") and v < 0:
                out.append(f"{name} = {v:.6g} {spec['unit']}: a {role} must be >= 0")
        return out

    def _call(self, name: str, inputs: dict, out_sizes: tuple[int, ...], *cargs, p=None):
        outs = [np.zeros(n) for n in out_sizes]
        st = getattr(self.lib, name)(*cargs, *[_ptr(o) for o in outs])
        self.raise_for(st, name, inputs, p)
        return outs[0] if len(outs) == 1 else outs

    # ------------------------------------------------------------------ API
    def dependent_angles(self, p, mode, q):
        p, q = _vec(p, self.np, "p"), _vec(q, 2, "q")
        return self._call("fivebar_dependent_angles", {"mode": mode, "q": q}, (2,), _ptr(p), int(mode), _ptr(q), p=p)

    def mass_matrix(self, p, mode, q):
        p, q = _vec(p, self.np, "p"), _vec(q, 2, "q")
        D = self._call("fivebar_mass_matrix", {"mode": mode, "q": q}, (4,), _ptr(p), int(mode), _ptr(q), p=p)
        return D.reshape(2, 2, order="F")

    def coriolis_matrix(self, p, mode, q, dq):
        p, q, dq = _vec(p, self.np, "p"), _vec(q, 2, "q"), _vec(dq, 2, "dq")
        C = self._call("fivebar_coriolis_matrix", {"mode": mode, "q": q, "dq": dq}, (4,),
                       _ptr(p), int(mode), _ptr(q), _ptr(dq), p=p)
        return C.reshape(2, 2, order="F")

    def gravity_vector(self, p, mode, q):
        p, q = _vec(p, self.np, "p"), _vec(q, 2, "q")
        return self._call("fivebar_gravity_vector", {"mode": mode, "q": q}, (2,), _ptr(p), int(mode), _ptr(q), p=p)

    def mass_matrix_dot(self, p, mode, q, dq):
        p, q, dq = _vec(p, self.np, "p"), _vec(q, 2, "q"), _vec(dq, 2, "dq")
        M = self._call("fivebar_mass_matrix_dot", {"mode": mode, "q": q, "dq": dq}, (4,),
                       _ptr(p), int(mode), _ptr(q), _ptr(dq), p=p)
        return M.reshape(2, 2, order="F")

    def inverse_dynamics(self, p, mode, q, dq, ddq):
        p, q, dq, ddq = _vec(p, self.np, "p"), _vec(q, 2, "q"), _vec(dq, 2, "dq"), _vec(ddq, 2, "ddq")
        return self._call("fivebar_inverse_dynamics", {"mode": mode, "q": q, "dq": dq, "ddq": ddq}, (2,),
                          _ptr(p), int(mode), _ptr(q), _ptr(dq), _ptr(ddq), p=p)

    def forward_dynamics(self, p, mode, q, dq, tau):
        p, q, dq, tau = _vec(p, self.np, "p"), _vec(q, 2, "q"), _vec(dq, 2, "dq"), _vec(tau, 2, "tau")
        return self._call("fivebar_forward_dynamics", {"mode": mode, "q": q, "dq": dq, "tau": tau}, (2,),
                          _ptr(p), int(mode), _ptr(q), _ptr(dq), _ptr(tau), p=p)

    def energy(self, p, mode, q, dq):
        """Return ``[kinetic, potential]`` [J]."""
        p, q, dq = _vec(p, self.np, "p"), _vec(q, 2, "q"), _vec(dq, 2, "dq")
        return self._call("fivebar_energy", {"mode": mode, "q": q, "dq": dq}, (2,),
                          _ptr(p), int(mode), _ptr(q), _ptr(dq), p=p)

    def base_parameters(self, p):
        p = _vec(p, self.np, "p")
        return self._call("fivebar_base_parameters", {}, (self.ntheta,), _ptr(p), p=p)

    def regressor(self, p, mode, q, dq, ddq):
        p, q, dq, ddq = _vec(p, self.np, "p"), _vec(q, 2, "q"), _vec(dq, 2, "dq"), _vec(ddq, 2, "ddq")
        Y = self._call("fivebar_regressor", {"mode": mode, "q": q, "dq": dq, "ddq": ddq}, (2 * self.ntheta,),
                       _ptr(p), int(mode), _ptr(q), _ptr(dq), _ptr(ddq), p=p)
        return Y.reshape(2, self.ntheta, order="F")

    def computed_torque(self, p_hat, mode, Kp, Kv, q, dq, q_des, dq_des, ddq_des):
        a = [_vec(x, n, nm) for x, n, nm in ((p_hat, self.np, "p_hat"), (Kp, 2, "Kp"), (Kv, 2, "Kv"), (q, 2, "q"),
                                             (dq, 2, "dq"), (q_des, 2, "q_des"), (dq_des, 2, "dq_des"),
                                             (ddq_des, 2, "ddq_des"))]
        names = ("Kp", "Kv", "q", "dq", "q_des", "dq_des", "ddq_des")
        inputs = {"mode": mode, **dict(zip(names, a[1:]))}
        return self._call("fivebar_computed_torque", inputs, (2,),
                          _ptr(a[0]), int(mode), *[_ptr(x) for x in a[1:]], p=a[0])

    def sliding_mode(self, p_hat, mode, P, Ks, phi, q, dq, q_des, dq_des, ddq_des):
        a = [_vec(x, n, nm) for x, n, nm in ((p_hat, self.np, "p_hat"), (P, 2, "P"), (Ks, 2, "Ks"))]
        b = [_vec(x, 2, nm) for x, nm in ((q, "q"), (dq, "dq"), (q_des, "q_des"), (dq_des, "dq_des"),
                                            (ddq_des, "ddq_des"))]
        inputs = {"mode": mode, "P": a[1], "Ks": a[2], "phi": phi,
                  **dict(zip(("q", "dq", "q_des", "dq_des", "ddq_des"), b))}
        return self._call("fivebar_sliding_mode", inputs,
                          (2,), _ptr(a[0]), int(mode), _ptr(a[1]), _ptr(a[2]), ctypes.c_double(phi),
                          *[_ptr(x) for x in b], p=a[0])


def _ctype(name: str):
    return {"const double *": _DP, "double *": _DP, "int": ctypes.c_int, "double": ctypes.c_double}[name]


def library(lib_path: Path | str | None = None) -> FiveBar:
    """Load the library at ``lib_path`` or ``$HMGEN_LIB`` or the default build path."""
    return FiveBar(lib_path or os.environ.get("HMGEN_LIB", DEFAULT_LIB))
