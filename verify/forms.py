"""Every exported form of every function against the flat double one.

The gate's reference checks the flat form ``<p>_<fn>(p, mode, ...)``.  A
library also ships, per function, a validated-model form
``<p>_model_<fn>(model, ...)``, a bounded-stack form
``<p>_ws_<fn>(model, workspace, ...)`` and, in single precision, the same
three with ``_f32``.  An MCU user flashes the last ones, so the stamp must
cover them too.  At the very calls the gate makes (same function, same
inputs), this module calls the other forms:

- double model and bounded-stack forms: the same operations in the same
  order, so the same status and the same bits (NaN where the flat is NaN);
- f32 flat, model and bounded-stack forms, at the float-rounded inputs,
  against the double flat form at those same (exactly representable)
  inputs: the same status where both evaluate, and

      |f32_j - f64_j| <= K eps_f (|f64_j| + sum_i |df_j/dx_i| |x_i|)

  with K = max(8, op_count / 2) and the sensitivity from central
  differences of the double flat form (a first-order rounding bound over
  the longest path of the function's operations; the float check in
  docs/float.md measures how far inside it the results lie).  The f32 model
  and bounded-stack forms must equal the f32 flat form bit for bit.

The gate module owns the tally; this one only calls and compares.
"""

from __future__ import annotations

import ctypes

import numpy as np

_DP = ctypes.POINTER(ctypes.c_double)
_FP = ctypes.POINTER(ctypes.c_float)
EPS_F = float(np.finfo(np.float32).eps)
K_FLOOR = 8.0
REL_STEP = 1e-6
# Calls per function whose other forms are compared (the gate calls some
# functions thousands of times; a few dozen states per function cover the
# paths of a straight-line body).
DOUBLE_CALLS = 10
FLOAT_CALLS = 3


def _model_buffer_bytes(lib) -> int:
    # p, one sign per mode bit and the mode, with room to spare: the
    # struct's size is not in the meta, and a too-large buffer is harmless.
    return 8 * (lib.np + 16 + 4)


class Forms:
    """Wraps ``lib.raw`` so that each checked call also runs the other forms."""

    def __init__(self, lib, tally):
        self.lib, self.tally = lib, tally
        self.flat_raw = lib.raw
        self.prec = lib.meta.get("precisions", {})
        self.ws_len = int(lib.meta.get("workspace_length", 0))
        self.calls: dict[str, int] = {}
        self.checked: dict[str, set] = {}
        self._bind()

    # ----------------------------------------------------------------- binding
    def _sym(self, name):
        return getattr(self.lib.lib, name, None)

    def _bind(self):
        p = self.lib.prefix
        self.init = {}
        for real, suffix in (("double", ""), ("float", "_f32")):
            f = self._sym(f"{p}_model_init{suffix}")
            if f is not None:
                f.restype = ctypes.c_int
                f.argtypes = [ctypes.c_void_p, _DP if real == "double" else _FP, ctypes.c_int]
                self.init[real] = f
        self.has_f32 = "float" in self.prec and "float" in self.init

    def install(self):
        self.lib.raw = self.raw
        return self

    def uninstall(self):
        self.lib.raw = self.flat_raw

    def expected_forms(self, fn) -> list[str]:
        forms = []
        if fn.get("model_name"):
            forms.append("model")
        if fn.get("ws_name"):
            forms.append("ws")
        if self.has_f32:
            forms += ["f32"] + [f"f32_{k}" for k in ("model", "ws") if fn.get(f"{k}_name")]
        return forms

    # ------------------------------------------------------------------- calls
    def _call(self, fname, fn, inputs, real, model=None, ws=None):
        """Call the C function ``fname`` with ``fn``'s arguments (the meta's
        flat signature; model forms drop p and mode and take the model, and
        ws, first).  Returns (status, {out: float64 array})."""
        f = self._sym(fname)
        if f is None:
            return None
        fp, ct_real, np_real = (_DP, ctypes.c_double, np.float64) if real == "double" else \
            (_FP, ctypes.c_float, np.float32)
        args, types, outs, keep = [], [], {}, []
        if model is not None:
            args.append(ctypes.cast(model, ctypes.c_void_p))
            types.append(ctypes.c_void_p)
            if ws is not None:
                args.append(ctypes.cast(ws, ctypes.c_void_p))
                types.append(ctypes.c_void_p)
        for a in fn["args"]:
            nm, ct, n = a["name"], a["ctype"], int(a["length"])
            if model is not None and a["role"] in ("params", "mode"):
                continue
            if a["role"] == "out" or ct == "double *":
                outs[nm] = np.full(n, np.nan, dtype=np_real)
                args.append(outs[nm].ctypes.data_as(fp))
                types.append(fp)
            elif ct == "int":
                args.append(int(inputs[nm]))
                types.append(ctypes.c_int)
            elif ct == "double":
                args.append(float(np_real(inputs[nm])))
                types.append(ct_real)
            else:
                arr = np.ascontiguousarray(inputs[nm], dtype=np_real).ravel()
                keep.append(arr)
                args.append(arr.ctypes.data_as(fp))
                types.append(fp)
        f.restype, f.argtypes = ctypes.c_int, types
        st = int(f(*args))
        return st, {k: v.astype(np.float64) for k, v in outs.items()}

    def _model(self, real, inputs):
        buf = ctypes.create_string_buffer(_model_buffer_bytes(self.lib))
        np_real = np.float64 if real == "double" else np.float32
        p = np.ascontiguousarray(inputs["p"], dtype=np_real)
        fp = _DP if real == "double" else _FP
        st = self.init[real](ctypes.cast(buf, ctypes.c_void_p), p.ctypes.data_as(fp), int(inputs["mode"]))
        return buf, st

    def _ws(self, real):
        size = 8 if real == "double" else 4
        return ctypes.create_string_buffer(size * max(self.ws_len, 1))

    # ----------------------------------------------------------------- compare
    def raw(self, suffix, inputs, null=()):
        st, outs = self.flat_raw(suffix, inputs, null)
        fn = self.lib.functions.get(suffix)
        if fn is None or null or "p" not in inputs:
            return st, outs
        if "mode" not in inputs:  # a function of p alone: any valid mode sets up the model
            inputs = {**inputs, "mode": self.lib.meta["modes"]["values"][0]}
        k = self.calls.get(suffix, 0)
        self.calls[suffix] = k + 1
        if k < DOUBLE_CALLS:
            self._double_forms(suffix, fn, inputs, st, outs)
        if self.has_f32 and k < FLOAT_CALLS:
            self._float_forms(suffix, fn, inputs)
        return st, outs

    def _mark(self, suffix, form):
        self.checked.setdefault(suffix, set()).add(form)

    def _same(self, a: dict, b: dict) -> bool:
        return all(np.array_equal(a[k], b[k], equal_nan=True) for k in a)

    def _double_forms(self, suffix, fn, inputs, st, outs):
        model, mst = self._model("double", inputs)
        where = f"{fn['name']} call {self.calls[suffix]}"
        if mst != self.lib.status_codes["OK"]:
            # parameters (or a mode) model_init refuses: the flat form must refuse
            # the call too (possibly for an input it checks first)
            self.tally.ok("model form: the flat form refuses what model_init refuses", st != self.lib.status_codes["OK"],
                          where, f"model_init {self.lib.status_name(mst)}, flat {self.lib.status_name(st)}")
            return
        for form, key in (("model", "model_name"), ("ws", "ws_name")):
            if not fn.get(key):
                continue
            got = self._call(fn[key], fn, inputs, "double", model, self._ws("double") if form == "ws" else None)
            if got is None:
                self.tally.ok(f"{form} form exported", False, fn[key], "declared in the meta, missing from the library")
                continue
            gst, gouts = got
            self.tally.ok(f"{form} form: same status and bits as the flat form", gst == st and self._same(outs, gouts),
                          where, f"{form} {self.lib.status_name(gst)}, flat {self.lib.status_name(st)}; "
                                 f"max |diff| {self._maxdiff(outs, gouts):.3g}")
            self._mark(suffix, form)

    @staticmethod
    def _maxdiff(a, b):
        d = [np.nanmax(np.abs(a[k] - b[k])) if np.any(np.isfinite(a[k] - b[k])) else 0.0 for k in a]
        return float(max(d, default=0.0))

    def _rounded(self, fn, inputs):
        ints = {a["name"] for a in fn["args"] if a["ctype"] == "int"} | {"mode"}
        return {nm: v if nm in ints else np.asarray(v, dtype=np.float32).astype(np.float64)
                for nm, v in inputs.items()}

    def _sensitivity(self, suffix, fn, x: dict, base: dict) -> dict:
        """sum_i |df/dx_i| |x_i| per output element, by central differences."""
        sens = {k: np.zeros_like(v) for k, v in base.items()}
        for a in fn["args"]:
            if a["role"] == "out" or a["ctype"] == "int" or a["name"] not in x:
                continue
            v = np.atleast_1d(np.asarray(x[a["name"]], dtype=float))
            for i in range(v.size):
                if v[i] == 0.0:
                    continue
                h = REL_STEP * abs(v[i])
                vals = []
                for sgn in (1.0, -1.0):
                    w = v.copy()
                    w[i] += sgn * h
                    xi = dict(x)
                    xi[a["name"]] = w if np.ndim(x[a["name"]]) else float(w[0])
                    st, o = self.flat_raw(suffix, xi)
                    if st != self.lib.status_codes["OK"]:
                        return {k: np.full_like(s, np.inf) for k, s in sens.items()}
                    vals.append(o)
                for k in sens:
                    sens[k] += np.abs(vals[0][k] - vals[1][k]) / (2 * h) * abs(v[i])
        return sens

    def _float_forms(self, suffix, fn, inputs):
        codes = self.lib.status_codes
        x = self._rounded(fn, inputs)
        st64, o64 = self.flat_raw(suffix, x)
        got = self._call(fn["name"] + "_f32", fn, x, "float")
        where = f"{fn['name']}_f32 call {self.calls[suffix]}"
        if got is None:
            self.tally.ok("f32 form exported", False, fn["name"] + "_f32", "the meta declares a float library")
            return
        st32, o32 = got
        if st64 == codes["OK"] and st32 == codes["OK"]:
            k = max(K_FLOOR, fn.get("op_count", 0) / 2)
            sens = self._sensitivity(suffix, fn, x, o64)
            ok = all(np.all(np.abs(o32[n] - o64[n]) <= k * EPS_F * (np.abs(o64[n]) + sens[n])) for n in o64)
            worst = max(float(np.max(np.abs(o32[n] - o64[n]) / (k * EPS_F * (np.abs(o64[n]) + sens[n]) + 1e-300)))
                        for n in o64)
            self.tally.ok("f32 form within its conditioning bound of the double form", ok, where,
                          f"worst |error| / bound = {worst:.3g}")
            self._mark(suffix, "f32")
        model, mst = self._model("float", x)
        if mst != codes["OK"]:
            return
        for form, key in (("f32_model", "model_name"), ("f32_ws", "ws_name")):
            if not fn.get(key):
                continue
            r = self._call(fn[key] + "_f32", fn, x, "float", model, self._ws("float") if form == "f32_ws" else None)
            if r is None:
                self.tally.ok(f"{form} form exported", False, fn[key] + "_f32", "missing from the library")
                continue
            gst, gouts = r
            self.tally.ok(f"{form} form: same status and bits as the f32 flat form",
                          gst == st32 and self._same(o32, gouts), where,
                          f"{form} {self.lib.status_name(gst)}, f32 flat {self.lib.status_name(st32)}")
            self._mark(suffix, form)

    def report_coverage(self):
        """Fail the gate for any (function, form) that no call compared."""
        missing = []
        for suffix, fn in self.lib.functions.items():
            want = set(self.expected_forms(fn))
            missing += [f"{fn['name']}: {f}" for f in sorted(want - self.checked.get(suffix, set()))]
        self.tally.ok("every exported form checked", not missing, "all",
                      "; ".join(missing[:8]) + (" ..." if len(missing) > 8 else ""))
        return sorted({f for forms in self.checked.values() for f in forms})
