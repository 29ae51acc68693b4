"""Every failure status, from C and through runtime.binding: the specific status
and exception class, a message that names the problem, the exception's
status/function/inputs, and outputs left untouched on failure.

Raw calls go through ctypes on the binding's own function objects so that
NULL can be passed and the output buffers can be prefilled with a sentinel.
"""

from __future__ import annotations

import ctypes
import math

import numpy as np
import pytest

from hmgen.runtime import errors
from tests import fivebar_analytic as R

P = R.TABLE1.copy()
SHORT = R.TABLE1.copy()
SHORT[2] = SHORT[3] = 0.2          # L3 + L4 = 0.4 < max|P1P2| = 0.43
Q = np.array([0.4, 0.3])
DQ = np.array([1.2, -0.7])
DDQ = np.array([3.0, -2.0])
GAIN = np.array([4.0, 2.5])
PHI = 0.05
SENTINEL = np.frombuffer(np.uint64(0x7FF4DEAD0000BEEF).tobytes() * 1, dtype=np.float64)[0]



def _meta_functions():
    from hmgen.runtime.binding import load_meta

    return load_meta()["functions"]


FUNCS = _meta_functions()
FN = {f["name"]: f for f in FUNCS}
WITH_MODE = [f["name"] for f in FUNCS if any(a["role"] == "mode" for a in f["args"])]
# the configuration as q (the RK4 step takes x = [q, dq]; the gate checks its geometry statuses)
WITH_Q = [f["name"] for f in FUNCS if f["name"] in WITH_MODE and any(a["name"] == "q" and a["role"] == "state"
                                                                     for a in f["args"])]


def _sized(v, n: int) -> np.ndarray:
    """``v`` repeated to the argument's declared length (a gain or state
    sized by NTHETA or by the output point, not by NQ)."""
    return np.resize(np.asarray(v, dtype=float), int(n)).copy()


def default_args(fn: dict, p=P) -> dict:
    """Valid inputs for every argument of fn (outputs excluded), by name."""
    vals = {}
    for a in fn["args"]:
        if a["role"] == "params":
            vals[a["name"]] = p.copy()
        elif a["role"] == "mode":
            vals[a["name"]] = 1
        elif a["role"] == "gain":
            vals[a["name"]] = _sized(GAIN, a["length"])
        elif a["role"] == "phi":
            vals[a["name"]] = PHI
        elif a["role"] == "state":
            vals[a["name"]] = _sized({"q": Q, "q_des": Q + 0.1, "dq": DQ, "dq_des": DQ}.get(a["name"], DDQ),
                                     a["length"])
    return vals


def raw_call(fb, name: str, vals: dict, null: str | None = None):
    """Call the C function directly; returns (status, output array).

    The output is prefilled with SENTINEL; ``null`` names one pointer
    argument (input or output) to pass as NULL.
    """
    fn = FN[name]
    keep, cargs = [], []
    out = None
    for a in fn["args"]:
        if a["role"] == "out":
            out = np.full(a["length"], SENTINEL)
            cargs.append(None if null == a["name"] else out.ctypes.data_as(ctypes.POINTER(ctypes.c_double)))
        elif a["ctype"] == "int":
            cargs.append(int(vals[a["name"]]))
        elif a["ctype"] == "double":
            cargs.append(float(vals[a["name"]]))
        else:
            arr = np.ascontiguousarray(vals[a["name"]], dtype=np.float64)
            keep.append(arr)
            cargs.append(None if null == a["name"] else arr.ctypes.data_as(ctypes.POINTER(ctypes.c_double)))
    st = getattr(fb.lib, name)(*cargs)
    return st, out


def py_call(fb, name: str, vals: dict):
    fn = FN[name]
    args = [vals[a["name"]] for a in fn["args"] if a["role"] != "out"]
    return getattr(fb, name.removeprefix("fivebar_"))(*args)


def assert_untouched(out):
    assert out.view(np.uint64).tolist() == [np.float64(SENTINEL).view(np.uint64)] * out.size, \
        f"output written on failure: {out!r}"


def assert_raises(fb, name, vals, cls, status_key, words, check_inputs=()):
    """Raw C: status and untouched output; Python: class, status, function,
    message words and the named inputs."""
    st, out = raw_call(fb, name, vals)
    assert st == fb.status_codes[status_key], (name, st)
    assert_untouched(out)
    with pytest.raises(cls) as ei:
        py_call(fb, name, vals)
    exc = ei.value
    assert exc.status == fb.status_codes[status_key] and exc.function == name
    msg = str(exc)
    assert name in msg and str(exc.status) in msg
    for w in words:
        assert w in msg, f"{w!r} not in {msg!r}"
    for k in check_inputs:
        assert k in exc.inputs, f"{k} not in exception inputs {exc.inputs}"
    return exc


# ---------------------------------------------------------------- messages
def test_status_messages_match_metadata_and_unknown_is_flagged(fb):
    for code, text in fb.meta["status_messages"].items():
        assert fb.status_message(int(code)) == text
    below = min(int(c) for c in fb.meta["status_messages"]) - 1  # one past the last status the header defines
    for bad in (1, below, 12345, -(2**31)):
        assert fb.status_message(bad) == "unknown status"


# ---------------------------------------------------------------- NULL
NULL_CASES = [(f["name"], a["name"]) for f in FUNCS for a in f["args"] if a["ctype"].endswith("*")]


@pytest.mark.parametrize("name,arg", NULL_CASES, ids=[f"{n[8:]}-{a}" for n, a in NULL_CASES])
def test_null_pointer_per_argument(fb, name, arg):
    st, out = raw_call(fb, name, default_args(FN[name]), null=arg)
    assert st == fb.status_codes["ERR_NULL_POINTER"]
    assert "NULL" in fb.status_message(st)
    if arg != [a["name"] for a in FN[name]["args"] if a["role"] == "out"][0]:
        assert_untouched(out)


# ---------------------------------------------------------------- NaN / Inf
NONFINITE_CASES = [(f["name"], a["name"], k, v) for f in FUNCS for a in f["args"]
                   if a["role"] in ("state", "gain", "phi") for k in range(max(a["length"], 1))
                   for v in (math.nan, math.inf, -math.inf)]


@pytest.mark.parametrize("name,arg,k,v", NONFINITE_CASES,
                         ids=[f"{n[8:]}-{a}[{k}]={v}" for n, a, k, v in NONFINITE_CASES])
def test_nonfinite_input_per_argument(fb, name, arg, k, v):
    vals = default_args(FN[name])
    if isinstance(vals[arg], float):
        vals[arg] = v
    else:
        vals[arg][k] = v
    assert_raises(fb, name, vals, errors.NonFiniteInputError, "ERR_NONFINITE_INPUT", ["NaN or infinite"])


def _naming_param(name):
    return pytest.param(name, id=name[8:])


@pytest.mark.parametrize("name", [_naming_param(f["name"]) for f in FUNCS
                                  if any(a["role"] in ("state", "gain", "phi") for a in f["args"])])
def test_nonfinite_input_message_shows_the_offending_argument(fb, name):
    """For every input argument: a NaN there is visible in the message."""
    missing = []
    for a in FN[name]["args"]:
        if a["role"] not in ("state", "gain", "phi"):
            continue
        vals = default_args(FN[name])
        if a["role"] == "phi":
            vals[a["name"]] = math.nan
        else:
            v = vals[a["name"]]
            v[min(1, len(v) - 1)] = math.nan  # the servo forms take a one-entry angle
        with pytest.raises(errors.NonFiniteInputError) as ei:
            py_call(fb, name, vals)
        if a["name"] not in ei.value.inputs or f"{a['name']}=" not in str(ei.value) or "nan" not in str(ei.value):
            missing.append(a["name"])
    assert not missing, f"{name}: a NaN in {missing} does not show in the exception"


# ---------------------------------------------------------------- parameters
PARAM_CASES = ([(i, v, "length is not positive") for i in range(5) for v in (0.0, -0.0, -0.25)]
               + [(i, -1e-3, "mass or inertia is negative") for i in range(9, 17)]
               + [(i, v, "not finite") for i in range(18) for v in (math.nan, math.inf, -math.inf)])
PNAMES = ["L1", "L2", "L3", "L4", "L5", "Lc1", "Lc2", "Lc3", "Lc4", "m1", "m2", "m3", "m4", "I1", "I2", "I3", "I4",
          "g"]


@pytest.mark.parametrize("i,v,words", PARAM_CASES, ids=[f"{PNAMES[i]}={v}" for i, v, _ in PARAM_CASES])
def test_each_parameter_rule(fb, i, v, words):
    for f in FUNCS:
        vals = default_args(f)
        pkey = f["args"][0]["name"]
        vals[pkey][i] = v
        exc = assert_raises(fb, f["name"], vals, errors.InvalidParametersStatus, "ERR_INVALID_PARAMETERS", [words])
        assert isinstance(exc, errors.InvalidParametersError)


def test_zero_mass_and_negative_lc_and_g_are_legal(fb):
    p = P.copy()
    p[9] = p[13] = 0.0
    p[5] = -0.01
    p[17] = -9.81
    assert np.all(np.isfinite(fb.mass_matrix(p, 1, Q)))


def test_parameter_error_names_the_parameter(fb):
    p = P.copy()
    p[2] = -0.25
    with pytest.raises(errors.InvalidParametersStatus, match="L3"):
        fb.mass_matrix(p, 1, Q)


# ---------------------------------------------------------------- mode
@pytest.mark.parametrize("mode", [0, 7, 2, -2])
@pytest.mark.parametrize("name", WITH_MODE)
def test_invalid_mode(fb, name, mode):
    vals = default_args(FN[name])
    vals["mode"] = mode
    exc = assert_raises(fb, name, vals, errors.InvalidModeError, "ERR_INVALID_MODE", ["+1 or -1", f"mode={mode}"],
                        check_inputs=["mode"])
    assert exc.inputs["mode"] == mode


# ---------------------------------------------------------------- geometry
@pytest.mark.parametrize("name", WITH_Q)
def test_not_assembled(fb, name):
    """q = (pi, 0) puts the crank tips 0.43 m apart; L3 + L4 = 0.4 m."""
    vals = default_args(FN[name], SHORT)
    vals["q"] = np.array([math.pi, 0.0])
    vals["q_des"] = vals["q"] if "q_des" in vals else None
    vals = {k: v for k, v in vals.items() if v is not None}
    assert_raises(fb, name, vals, errors.NotAssembledError, "ERR_NOT_ASSEMBLED", ["cannot close", "q=["],
                  check_inputs=["q"])


@pytest.fixture(scope="module")
def singular_q(fb):
    """q with |P1P2| = L3 + L4 - tiny: bisect q1 (q2 = 0) between an
    assembled and a non-assembled configuration until the library reports
    SINGULAR, then confirm the geometry independently."""
    lo, hi = 0.0, math.pi  # r(0) = 0.27 < 0.4 < r(pi) = 0.43
    sing = fb.status_codes["ERR_SINGULAR"]
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        st, _ = raw_call(fb, "fivebar_dependent_angles", {"p": SHORT, "mode": 1, "q": np.array([mid, 0.0])})
        if st == sing:
            q = np.array([mid, 0.0])
            r = math.hypot(SHORT[0] * math.cos(mid) - SHORT[4] - SHORT[1], SHORT[0] * math.sin(mid))
            gap = SHORT[2] + SHORT[3] - r
            # Near full extension the angle between links 3 and 4 is
            # s ~ sqrt(2 gap (L3 + L4) / (L3 L4)); SINGULAR means s < tol.
            L3, L4, tol = SHORT[2], SHORT[3], fb.meta["singularity_tol"]
            assert -1e-15 < gap < 1.01 * L3 * L4 * tol**2 / (2 * (L3 + L4)), gap
            return q
        if st == 0:
            lo = mid
        else:
            hi = mid
    pytest.fail("no SINGULAR configuration found by bisection")


@pytest.mark.parametrize("name", WITH_Q)
@pytest.mark.parametrize("mode", [1, -1])
def test_near_singular(fb, singular_q, name, mode):
    vals = default_args(FN[name], SHORT)
    vals["mode"] = mode
    vals["q"] = singular_q.copy()
    if "q_des" in vals:
        vals["q_des"] = singular_q.copy()
    assert_raises(fb, name, vals, errors.SingularConfigurationError, "ERR_SINGULAR", ["aligned", "q=["],
                  check_inputs=["q"])


def test_singular_inertia_all_masses_and_inertias_zero(fb):
    p = P.copy()
    p[9:17] = 0.0
    vals = default_args(FN["fivebar_forward_dynamics"], p)
    assert_raises(fb, "fivebar_forward_dynamics", vals, errors.SingularInertiaError, "ERR_SINGULAR_INERTIA",
                  ["positive definite"], check_inputs=["q", "dq", "tau"])
    # the other functions are well defined (and zero) for a massless linkage
    assert np.all(fb.mass_matrix(p, 1, Q) == 0.0)


def test_nonfinite_output_on_overflow(fb):
    """Finite but absurd velocities overflow the kinetic energy (~dq^2):
    refused, not returned as inf."""
    vals = default_args(FN["fivebar_energy"])
    vals["dq"] = np.array([1e200, -1e200])
    assert_raises(fb, "fivebar_energy", vals, errors.NonFiniteOutputError, "ERR_NONFINITE_OUTPUT",
                  ["non-finite value", "dq=["], check_inputs=["dq"])


# ---------------------------------------------------------------- gains
GAIN_CASES = [(f["name"], a["name"], k) for f in FUNCS for a in f["args"] if a["role"] == "gain" for k in (0, 1)]


@pytest.mark.parametrize("name,arg,k", GAIN_CASES, ids=[f"{n[8:]}-{a}[{k}]" for n, a, k in GAIN_CASES])
@pytest.mark.parametrize("v", [-1.0, -5e-324])
def test_negative_gain(fb, name, arg, k, v):
    vals = default_args(FN[name])
    vals[arg][k] = v
    assert_raises(fb, name, vals, errors.InvalidGainError, "ERR_INVALID_GAIN", ["gain is negative"])


@pytest.mark.parametrize("phi", [-1e-3, -5e-324, -math.inf, math.nan])
def test_bad_phi(fb, phi):
    vals = default_args(FN["fivebar_sliding_mode"])
    vals["phi"] = phi
    if math.isfinite(phi):
        assert_raises(fb, "fivebar_sliding_mode", vals, errors.InvalidGainError, "ERR_INVALID_GAIN",
                      ["phi is negative", "phi="], check_inputs=["phi"])
    else:
        assert_raises(fb, "fivebar_sliding_mode", vals, errors.NonFiniteInputError, "ERR_NONFINITE_INPUT",
                      ["NaN or infinite", "phi="], check_inputs=["phi"])


def test_zero_gains_and_minus_zero_phi_are_legal(fb):
    vals = default_args(FN["fivebar_sliding_mode"])
    vals["P"][:] = 0.0
    vals["Ks"][:] = -0.0
    vals["phi"] = -0.0
    assert np.all(np.isfinite(py_call(fb, "fivebar_sliding_mode", vals)))


# ---------------------------------------------------------------- scale
@pytest.mark.parametrize("scale", [1e-80, 1e-100, 1e80])
def test_scaled_mechanism_keeps_its_answer(fb, scale):
    """A linkage scaled uniformly has the same angles and the same verdicts."""
    p = SHORT.copy()
    p[:9] *= scale
    rng = np.random.default_rng(0)
    for q in rng.uniform(-math.pi, math.pi, (200, 2)):
        st0, o0 = raw_call(fb, "fivebar_dependent_angles", {"p": SHORT, "mode": 1, "q": q})
        st1, o1 = raw_call(fb, "fivebar_dependent_angles", {"p": p, "mode": 1, "q": q})
        assert st1 in (st0, fb.status_codes["ERR_NONFINITE_OUTPUT"]), (scale, q, st0, st1)
        if st0 == st1 == 0:
            np.testing.assert_allclose(o1, o0, rtol=0, atol=1e-9, err_msg=f"scale {scale} q {q}")
