"""The gate's check of the batch API (generated/<p>_batch.h).

Every ``<p>_batch_*`` function the shared library exports is found by its
symbol (``nm -D``), so a batch function without a check fails the gate.
Each one is called on batches built from the gate's consistent samples,
with bad states placed among good ones (a NaN angle, an infinite velocity,
a configuration where the loop cannot close, a singular one), and compared
state by state with the scalar function it batches, which the gate checks
against the reference: the same status, outputs equal to
:data:`TOLERANCE_REL` normwise, NaN outputs where the status is not OK.
The batch-wide errors (NULL pointer, invalid mode, invalid parameters) and
the validated-model form are checked too.
"""

from __future__ import annotations

import ctypes
import math
import subprocess
from collections import defaultdict

import numpy as np

# Vector sin/cos (libmvec) are within a few ulp of libm's; everything else
# in the batch unit is the scalar body's IEEE arithmetic in the same order.
# A few ulp in sin q become, through the closed-form loop solution, a
# relative change of about eps / s^2 at singularity measure s (the scalar
# library's own round-off, tests/c/test_roundoff.py): the tolerance is
# TOLERANCE_REL at s >= WELL_CONDITIONED and grows as 1/s^2 below.  The
# body takes sin and cos of q only, so the difference is that of a
# perturbation of q by a few ulp: it is measured relative to the larger of
# |f| and f's sensitivity to q (sum over k of |df/dq_k| (1 + |q_k|)), which
# keeps a result with cancelling terms (a small torque made of large ones)
# from looking inaccurate.
TOLERANCE_REL = 1e-14
WELL_CONDITIONED = 0.2
ISAS = ("avx512f", "avx2", "sse2", "simd", "scalar")

_DP = ctypes.POINTER(ctypes.c_double)
_IP = ctypes.POINTER(ctypes.c_int)


def exported_batch_symbols(lib) -> list[str]:
    """The ``<prefix>_batch_*`` functions defined in ``lib``'s dynamic symbol table."""
    r = subprocess.run(["nm", "-D", "--defined-only", str(lib.lib_path)], capture_output=True, text=True, check=True)
    prefix = f"{lib.prefix}_batch_"
    return sorted({ln.split()[-1] for ln in r.stdout.splitlines()
                   if len(ln.split()) == 3 and ln.split()[-1].startswith(prefix)})


def _ptr(a):
    return None if a is None else a.ctypes.data_as(_DP)


class _Batched:
    """One batch function and the scalar function it batches."""

    def __init__(self, lib, base: str):
        self.lib, self.base = lib, base
        self.scalar = lib.functions[base]
        args = self.scalar["args"]
        self.inputs = [a["name"] for a in args if a["role"] == "state"]
        outs = [a for a in args if a["role"] == "out"]
        self.out_len = int(outs[0]["length"])
        self.fn = getattr(lib.lib, f"{lib.prefix}_batch_{base}")
        self.fn.restype = ctypes.c_int
        self.fn.argtypes = [_DP, ctypes.c_int, ctypes.c_size_t, *[_DP] * len(self.inputs), _DP, _IP]
        self.model_fn = getattr(lib.lib, f"{lib.prefix}_batch_model_{base}")
        self.model_fn.restype = ctypes.c_int
        self.model_fn.argtypes = [ctypes.c_void_p, ctypes.c_size_t, *[_DP] * len(self.inputs), _DP, _IP]

    def call(self, p, mode, states: dict, n=None, null=()):
        n = len(states[self.inputs[0]]) if n is None else n
        arrays = [np.ascontiguousarray(states[k], dtype=np.float64).reshape(-1) for k in self.inputs]
        out = np.full(n * self.out_len, 7.0)
        status = np.full(n, 99, dtype=np.intc)
        st = self.fn(None if "p" in null else _ptr(np.ascontiguousarray(p, float)), int(mode), n, *map(_ptr, arrays),
                     None if "out" in null else _ptr(out), None if "status" in null else status.ctypes.data_as(_IP))
        return int(st), out.reshape(n, self.out_len) if n else out.reshape(0, self.out_len), status

    def call_model(self, model, states: dict):
        n = len(states[self.inputs[0]])
        arrays = [np.ascontiguousarray(states[k], dtype=np.float64).reshape(-1) for k in self.inputs]
        out = np.full(n * self.out_len, 7.0)
        status = np.full(n, 99, dtype=np.intc)
        st = self.model_fn(ctypes.cast(model, ctypes.c_void_p), n, *map(_ptr, arrays), _ptr(out),
                           status.ctypes.data_as(_IP))
        return int(st), out.reshape(n, self.out_len), status


def _model(lib, p, mode):
    """A <prefix>_model set up by <prefix>_model_init, in a buffer larger
    than the struct (p, the mode signs and the mode)."""
    buf = ctypes.create_string_buffer(8 * (lib.np + 8 + 2))
    init = getattr(lib.lib, f"{lib.prefix}_model_init")
    init.restype = ctypes.c_int
    init.argtypes = [ctypes.c_void_p, _DP, ctypes.c_int]
    st = init(ctypes.cast(buf, ctypes.c_void_p), _ptr(np.ascontiguousarray(p, float)), int(mode))
    return buf if st == lib.status_codes["OK"] else None


def _tolerance(measure) -> float:
    return TOLERANCE_REL * max(1.0, (WELL_CONDITIONED / max(float(measure), 1e-3)) ** 2)


def _sensitivity(lib, base, p, mode, state: dict, h=1e-6) -> float:
    """sum_k |df/dq_k| (1 + |q_k|), by central differences of the scalar call
    (0 where a neighbour does not evaluate)."""
    total = 0.0
    q = np.asarray(state["q"], float)
    for k in range(q.size):
        vals = []
        for sgn in (1.0, -1.0):
            qk = q.copy()
            qk[k] += sgn * h
            st, o = lib.raw(base, {"p": p, "mode": mode, **state, "q": qk})
            if st != lib.status_codes["OK"]:
                return total
            vals.append(next(iter(o.values())))
        total += float(np.max(np.abs(vals[0] - vals[1]))) / (2 * h) * (1.0 + abs(q[k]))
    return total


def _compare(tally, lib, b: _Batched, p, mode, states: dict, where: str, measures=None):
    """Batch call vs one scalar call per state: statuses, values (to
    :func:`_tolerance` of the state's singularity measure), NaN rows."""
    codes = lib.status_codes
    st, out, status = b.call(p, mode, states)
    n = len(status)
    first_bad = None
    for i in range(n):
        state = {k: states[k][i] for k in b.inputs}
        s_st, s_out = lib.raw(b.base, {"p": p, "mode": mode, **state})
        ref = next(iter(s_out.values()))
        w = f"{where} state {i}"
        tally.ok(f"batch: status equals the scalar call's ({b.base})", int(status[i]) == s_st, w,
                 f"batch {lib.status_name(int(status[i]))}, scalar {lib.status_name(s_st)}")
        if s_st == codes["OK"] and status[i] == codes["OK"]:
            scale = max(float(np.max(np.abs(ref))), _sensitivity(lib, b.base, p, mode, state)) or 1.0
            m = 1.0 if measures is None or measures[i] is None else measures[i]
            tally.add(f"batch vs scalar ({b.base})", out[i], ref, scale, f"{w} (measure {m:.3g})", rtol=_tolerance(m))
        elif status[i] != codes["OK"]:
            tally.ok("batch: a failed state's outputs are NaN", bool(np.all(np.isnan(out[i]))), w,
                     f"outputs {out[i][:4]}")
            first_bad = int(status[i]) if first_bad is None else first_bad
    want = codes["OK"] if first_bad is None else first_bad
    tally.ok("batch: returns the first failing state's status", st == want, where,
             f"returned {lib.status_name(st)}, want {lib.status_name(want)}")


def check(lib, tally, samples, rng, boundary=None) -> set:
    """Check every exported batch function; return the bases checked.

    ``boundary`` is (p, mode, q_bad, q_sing) or None: parameters whose loop
    does not close everywhere, a q where it cannot close and a singular q
    (either may be None); samples drawn at those parameters and that mode
    give the good states around them."""
    codes = lib.status_codes
    symbols = exported_batch_symbols(lib)
    isa_name = f"{lib.prefix}_batch_isa"
    bases = sorted({s[len(f"{lib.prefix}_batch_"):].removeprefix("model_") for s in symbols} - {"isa"})
    unknown = [b for b in bases if b not in lib.functions]
    for b in unknown:
        tally.ok("batch: every exported batch function checked", False, b, "no scalar function of that name")
    if isa_name in symbols:
        isa = getattr(lib.lib, isa_name)
        isa.restype, isa.argtypes = ctypes.c_char_p, []
        name = isa().decode()
        tally.ok("batch: instruction set is a known one", name in ISAS, name)
    checked = set()
    groups = defaultdict(list)
    for s in samples:
        groups[(s.label, s.mode)].append(s)
    nq = lib.nq
    for base in [b for b in bases if b in lib.functions]:
        b = _Batched(lib, base)
        for (label, mode), ss in groups.items():
            p = ss[0].p
            states = {k: np.array([getattr(s, k) for s in ss]) for k in b.inputs}
            measures = [s.measure for s in ss]
            _compare(tally, lib, b, p, mode, states, f"{base} {label} mode {mode}", measures)
            # Bad states among good ones: each must fail alone.
            bad = {k: v.copy() for k, v in states.items()}
            if len(ss) >= 4:
                bad["q"][1, -1] = math.nan
                last = b.inputs[-1]
                bad[last][len(ss) // 2, 0] = math.inf
                _compare(tally, lib, b, p, mode, bad, f"{base} {label} mode {mode}, non-finite states", measures)
            model = _model(lib, p, mode)
            if model is not None:
                st, out, status = b.call(p, mode, states)
                mst, mout, mstatus = b.call_model(model, states)
                same = st == mst and np.array_equal(status, mstatus) and np.array_equal(out, mout, equal_nan=True)
                tally.ok("batch: validated-model form equals the plain form", bool(same), f"{base} {label} {mode}")
        if boundary is not None:
            bp, bmode, q_bad, q_sing = boundary
            good = [s for s in samples if s.mode == bmode and np.array_equal(s.p, bp)][:6]
            bad_q = [q for q in (q_bad, q_sing) if q is not None]
            if good and bad_q:
                qs = [s.q for s in good[:3]] + bad_q + [s.q for s in good[3:]]
                measures = [s.measure for s in good[:3]] + [None] * len(bad_q) + [s.measure for s in good[3:]]
                states = {"q": np.array(qs)}
                for k in b.inputs[1:]:
                    states[k] = rng.normal(0.0, 1.0, (len(qs), nq))
                _compare(tally, lib, b, bp, bmode, states, f"{base} boundary parameters, unassembled/singular states",
                         measures)
        # Batch-wide errors.
        p0 = samples[0].p
        states = {k: np.array([getattr(s, k) for s in samples[:5]]) for k in b.inputs}
        st, out, status = b.call(p0, samples[0].mode, states, null=("status",))
        tally.ok("batch: NULL pointer", st == codes["ERR_NULL_POINTER"], f"{base} status")
        st, out, status = b.call(None, samples[0].mode, states, null=("p",))
        tally.ok("batch: NULL pointer", st == codes["ERR_NULL_POINTER"], f"{base} p")
        for m in (0, 2, -3, 99):
            if m in lib.meta["modes"]["values"]:
                continue
            st, out, status = b.call(p0, m, states)
            tally.ok("batch: invalid mode on every state", st == codes["ERR_INVALID_MODE"]
                     and bool(np.all(status == st)) and bool(np.all(np.isnan(out))), f"{base} mode={m}")
        pbad = np.array(p0, float)
        pbad[0] = math.nan
        st, out, status = b.call(pbad, samples[0].mode, states)
        tally.ok("batch: invalid parameters on every state", st == codes["ERR_INVALID_PARAMETERS"]
                 and bool(np.all(status == st)) and bool(np.all(np.isnan(out))), base)
        st, out, status = b.call(p0, samples[0].mode, {k: np.zeros((0, nq)) for k in b.inputs}, n=0)
        tally.ok("batch: n = 0 is OK", st == codes["OK"], base)
        checked.add(base)
    tally.ok("batch: every exported batch function checked", not unknown, "all", ", ".join(unknown))
    return checked
