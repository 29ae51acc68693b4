"""The re-ordered bodies (codegen/sx_schedule.py) compute the same bits as
CasADi's own print of the same functions, and need fewer live values; so do
their workspace forms, within the workspace length the emitter reports.

Independent of the rest of the pipeline: CasADi's unmodified C and the
re-ordered C of one function are each compiled into a shared object and
called through CasADi's calling convention on random inputs (not only
consistent states: bit-identity must hold for any input, NaN included).
"""

from __future__ import annotations

import ctypes
import subprocess
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from hmgen.codegen import casadi_emit, sx_algorithm, sx_schedule
from hmgen.codegen.casadi_model import casadi_model

FUNCTIONS = ("inverse_dynamics", "forward_dynamics", "sliding_mode", "inverse_dynamics_jacobian", "adaptive")


@pytest.fixture(scope="module")
def model():
    return casadi_model("fivebar")


def _casadi_text(f: ca.Function, real: str) -> str:
    cg = ca.CodeGenerator("body.c", {**casadi_emit.CASADI_OPTIONS, "casadi_real": real})
    cg.add(f)
    with tempfile.TemporaryDirectory() as tmp:
        cg.generate(tmp + "/")
        return (Path(tmp) / "body.c").read_text()


def _compile(text: str, where: Path, tag: str):
    src, so = where / f"{tag}.c", where / f"{tag}.so"
    src.write_text(text)
    # the workspace forms are compiled where the library unit asks for them
    subprocess.run(["cc", "-std=c99", "-O2", "-fPIC", "-shared", f"-D{casadi_emit.WORKSPACE_FORM_MACRO}",
                    "-o", str(so), str(src), "-lm"], check=True)
    return ctypes.CDLL(str(so))


def _call(lib, f: ca.Function, real, inputs):
    ptr = ctypes.POINTER(real)
    fn = getattr(lib, f.name())
    fn.argtypes = [ctypes.POINTER(ptr), ctypes.POINTER(ptr), ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int]
    ins = [(real * len(x))(*x) for x in inputs]
    outs = [(real * f.nnz_out(i))() for i in range(f.n_out())]
    arg = (ptr * max(f.sz_arg(), 1))(*[ctypes.cast(x, ptr) for x in ins])
    res = (ptr * max(f.sz_res(), 1))(*[ctypes.cast(x, ptr) for x in outs])
    w = (real * max(f.sz_w(), 1))()   # CasADi's own print may use it; ours does not
    iw = (ctypes.c_int * max(f.sz_iw(), 1))()
    assert fn(arg, res, iw, w, 0) == 0
    return [np.array(o[:]) for o in outs]


@pytest.mark.parametrize("real", ["double", "float"])
@pytest.mark.parametrize("short", FUNCTIONS)
def test_reordered_body_is_bit_identical_to_casadis(model, short, real, tmp_path):
    f = model.raws[short]
    original = _casadi_text(f, real)
    reordered, _ = casadi_emit._reschedule(original, {f.name(): f})
    assert reordered != original
    ctype = ctypes.c_double if real == "double" else ctypes.c_float
    a, b = _compile(original, tmp_path, "casadi"), _compile(reordered, tmp_path, "ours")
    rng = np.random.default_rng(11)
    view = np.uint64 if real == "double" else np.uint32
    for _ in range(200):
        inputs = [rng.uniform(-2.0, 2.0, f.nnz_in(i)) for i in range(f.n_in())]
        inputs[0] = rng.uniform(0.05, 1.5, f.nnz_in(0))  # parameters: positive lengths and masses
        for i, (x, y) in enumerate(zip(_call(a, f, ctype, inputs), _call(b, f, ctype, inputs))):
            dt = np.float64 if real == "double" else np.float32
            assert np.array_equal(x.astype(dt).view(view), y.astype(dt).view(view)), (
                f"{f.name()} output {i} differs in bits:\n{x}\n{y}")


def _call_ws(lib, f: ca.Function, real, inputs, length: int, guard: int = 16):
    """The workspace form with a work vector of exactly ``length`` values
    followed by ``guard`` sentinel cells; returns the outputs and whether
    every sentinel survived."""
    ptr = ctypes.POINTER(real)
    fn = getattr(lib, f"{f.name()}_ws")
    fn.argtypes = [ctypes.POINTER(ptr), ctypes.POINTER(ptr), ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int]
    ins = [(real * len(x))(*x) for x in inputs]
    outs = [(real * f.nnz_out(i))() for i in range(f.n_out())]
    arg = (ptr * max(f.sz_arg(), 1))(*[ctypes.cast(x, ptr) for x in ins])
    res = (ptr * max(f.sz_res(), 1))(*[ctypes.cast(x, ptr) for x in outs])
    w = (real * (length + guard))(*([0.0] * length + [-7.25] * guard))
    assert fn(arg, res, None, w, 0) == 0
    return [np.array(o[:]) for o in outs], all(v == -7.25 for v in w[length:])


@pytest.mark.parametrize("real", ["double", "float"])
@pytest.mark.parametrize("short", FUNCTIONS + ("rk4_step_jacobian",))
def test_workspace_form_is_bit_identical_and_stays_in_its_length(model, short, real, tmp_path):
    f = model.raws[short]
    original = _casadi_text(f, real)
    ours, lengths = casadi_emit._reschedule(original, {f.name(): f}, real_size=8 if real == "double" else 4)
    # the workspace form's body reaches its values through w only
    body = ours[ours.index(f"{f.name()}_ws("):]
    body = body[:body.index("\n}\n")]
    assert "casadi_real a" not in body and "volatile" in body
    # beyond a load's offset reach the base pointer is re-read (volatile pointer)
    far = lengths[f.name()] * (8 if real == "double" else 4) > casadi_emit.WORKSPACE_REACH
    assert ("volatile *volatile" in body) == far
    # the export macro keeps the extern entry points that _call uses visible
    ours = ours.replace(f"static int {f.name()}_ws(", f"int {f.name()}_ws(")
    ctype = ctypes.c_double if real == "double" else ctypes.c_float
    a, b = _compile(original, tmp_path, "casadi"), _compile(ours, tmp_path, "ours")
    rng = np.random.default_rng(12)
    view = np.uint64 if real == "double" else np.uint32
    dt = np.float64 if real == "double" else np.float32
    finite = 0
    for _ in range(50):
        inputs = [rng.uniform(-2.0, 2.0, f.nnz_in(i)) for i in range(f.n_in())]
        inputs[0] = rng.uniform(0.05, 1.5, f.nnz_in(0))
        got, intact = _call_ws(b, f, ctype, inputs, lengths[f.name()])
        assert intact, f"{f.name()}_ws wrote past its reported workspace length {lengths[f.name()]}"
        for i, (x, y) in enumerate(zip(_call(a, f, ctype, inputs), got)):
            x, y = x.astype(dt), y.astype(dt)
            # a NaN's sign and payload follow the compiler's operand order,
            # which the volatile accesses change; where it is NaN is the result
            assert np.array_equal(np.isnan(x), np.isnan(y)), f"{f.name()}_ws output {i}: NaNs differ\n{x}\n{y}"
            ok = ~np.isnan(x)
            finite += int(ok.sum())
            assert np.array_equal(x[ok].view(view), y[ok].view(view)), (
                f"{f.name()}_ws output {i} differs in bits:\n{x}\n{y}")
    assert finite > 0, "every output was NaN: the comparison checked nothing"


def _algorithm_of(f: ca.Function) -> sx_algorithm.Algorithm:
    """The graph of ``f`` read back from CasADi's print (no rewrite)."""
    text = _casadi_text(f, "double")
    entries = dict(casadi_emit._ENTRY.findall(text))
    head = casadi_emit._BODY.format(entries[f.name()])
    start = text.index(head) + len(head)
    return sx_algorithm.read(f, text[start:text.index("\n}\n", start)])


@pytest.mark.parametrize("short", FUNCTIONS)
def test_schedule_never_needs_more_values_than_casadis_order(model, short):
    f = model.raws[short]
    alg = _algorithm_of(f)
    seq = sx_schedule.order(alg)
    assert sorted(seq) == list(range(len(alg.nodes)))
    casadi_live = sx_schedule.live_count(alg, list(range(len(alg.nodes))))
    assert casadi_live == f.sz_w(), "the live count does not reproduce CasADi's own work size"
    assert sx_schedule.live_count(alg, seq) <= casadi_live


def test_reader_refuses_a_body_that_does_not_match_the_instructions(model):
    f = model.raws["gravity_vector"]
    text = _casadi_text(f, "double")
    entries = dict(casadi_emit._ENTRY.findall(text))
    head = casadi_emit._BODY.format(entries[f.name()])
    start = text.index(head) + len(head)
    body = text[start:text.index("\n}\n", start)]
    line = next(ln for ln in body.splitlines() if "*" in ln and "=(a" in ln)
    # an operand read from another work slot than the instruction's
    broken = body.replace(line, line.replace("=(a", "=(a9", 1))
    with pytest.raises(sx_algorithm.AlgorithmError, match="work slots"):
        sx_algorithm.read(f, broken)
    sx_algorithm.read(f, body)
