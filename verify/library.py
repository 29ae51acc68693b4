"""A ctypes view of any generated library, built from its meta.json.

The gate talks to the library under test through this module only.  It
does not use ``runtime.binding`` on purpose: the gate must check the C exactly
as the meta declares it (every exported function, every argument, raw
status codes, NULL pointers), and must keep working when the simulator's
binding changes.  Signatures, sizes and the storage order come from the
meta; the only knowledge added here is which outputs are matrices, and of
which shape (meta.json's "shape" of each matrix output).
"""

from __future__ import annotations

import ctypes
import json
from pathlib import Path

import numpy as np

_DP = ctypes.POINTER(ctypes.c_double)
_CTYPES = {"const double *": _DP, "double *": _DP, "int": ctypes.c_int, "double": ctypes.c_double}



class StatusError(RuntimeError):
    """A library function returned a non-OK status."""

    def __init__(self, status: int, name: str, function: str, message: str):
        self.status, self.name, self.function = status, name, function
        super().__init__(f"{function} returned {status} {name} ({message})")


def load_meta(path: Path | str) -> dict:
    with open(path, encoding="utf-8") as fh:
        return json.load(fh)


def dimensions(meta: dict) -> dict:
    """The meta's size record (``dimensions``; older metas had nq/np/ntheta at top level)."""
    d = dict(meta.get("dimensions") or {})
    for k in ("nq", "np", "ntheta"):
        d.setdefault(k, meta.get(k))
    d.setdefault("ndep", len(meta["q_dep"]))
    return d


class Library:
    """One compiled library and its meta.

    Attributes: meta, prefix, nq, ndep, np, ntheta, status_codes (name ->
    code), functions (suffix -> meta entry, in the meta's order).
    """

    def __init__(self, lib_path: Path | str, meta: dict | Path | str):
        self.meta = meta if isinstance(meta, dict) else load_meta(meta)
        if not str(self.meta.get("storage", "")).startswith("column-major"):
            raise ValueError(f"unsupported storage order {self.meta.get('storage')!r} (expected column-major)")
        d = dimensions(self.meta)
        self.nq, self.ndep, self.np, self.ntheta = int(d["nq"]), int(d["ndep"]), int(d["np"]), int(d["ntheta"])
        self.prefix = self.meta.get("prefix") or self.meta["functions"][0]["name"].split("_")[0]
        self.status_codes = {k: int(v) for k, v in self.meta["status"].items()}
        self._status_names = {v: k for k, v in self.status_codes.items()}
        self.lib_path = Path(lib_path)
        self.lib = ctypes.CDLL(str(self.lib_path))
        msg = getattr(self.lib, f"{self.prefix}_status_message")
        msg.restype, msg.argtypes = ctypes.c_char_p, [ctypes.c_int]
        self._msg = msg
        self.functions = {}
        for fn in self.meta["functions"]:
            cf = getattr(self.lib, fn["name"])
            cf.restype = ctypes.c_int
            cf.argtypes = [_CTYPES[a["ctype"]] for a in fn["args"]]
            suffix = fn["name"][len(self.prefix) + 1:] if fn["name"].startswith(self.prefix + "_") else fn["name"]
            self.functions[suffix] = fn

    def status_message(self, status: int) -> str:
        return self._msg(int(status)).decode("ascii", "replace")

    def status_name(self, status: int) -> str:
        return self._status_names.get(int(status), f"unknown status {status}")

    def raw(self, suffix: str, inputs: dict, null=()):
        """Call ``suffix`` with ``inputs`` (arg name -> value); outputs named in
        ``null`` get a NULL pointer.  Returns (status, {output name: array}).

        Missing inputs are an error; arrays are checked against the declared length."""
        fn = self.functions[suffix]
        args, outs = [], {}
        for a in fn["args"]:
            nm, ct, n = a["name"], a["ctype"], int(a["length"])
            if a["role"] == "out" or ct == "double *":
                if nm in null:
                    args.append(None)
                    continue
                outs[nm] = np.full(n, np.nan)
                args.append(outs[nm].ctypes.data_as(_DP))
                continue
            if nm in null:
                args.append(None)
                continue
            if nm not in inputs:
                raise KeyError(f"{fn['name']}: no value for argument {nm!r}")
            v = inputs[nm]
            if ct == "int":
                args.append(int(v))
            elif ct == "double":
                args.append(float(v))
            else:
                arr = np.ascontiguousarray(v, dtype=np.float64).ravel()
                if arr.size != n:
                    raise ValueError(f"{fn['name']}: argument {nm} needs {n} values, got {arr.size}")
                outs.setdefault("_keep", []).append(arr)
                args.append(arr.ctypes.data_as(_DP))
        st = int(getattr(self.lib, fn["name"])(*args))
        outs.pop("_keep", None)
        return st, outs

    def call(self, suffix: str, **inputs):
        """The output of ``suffix`` (a tuple when it has several), each
        shaped as meta.json's ``shape`` says (column-major); raises
        :class:`StatusError` on a non-OK status."""
        st, outs = self.raw(suffix, inputs)
        if st != self.status_codes["OK"]:
            raise StatusError(st, self.status_name(st), self.functions[suffix]["name"], self.status_message(st))
        shapes = {a["name"]: a.get("shape") for a in self.functions[suffix]["args"] if a["role"] == "out"}
        res = tuple(out.reshape(shapes[nm], order="F") if shapes.get(nm) else out for nm, out in outs.items())
        return res[0] if len(res) == 1 else res
