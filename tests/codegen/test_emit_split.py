"""A body split into non-inlined parts (codegen/sx_split.py) computes the
same bits as the unsplit re-ordered body, and each part needs at most about
the budget's values.

The reference is the same function re-printed without splitting (itself
bit-identical to CasADi's print, tests/codegen/test_emit_schedule.py); both are
compiled and called on random inputs, NaN-producing ones included.
"""

from __future__ import annotations

import ctypes

import numpy as np
import pytest

from hmgen.codegen import casadi_emit, sx_schedule, sx_split
from hmgen.codegen.casadi_model import casadi_model
from tests.codegen.test_emit_schedule import _algorithm_of, _call, _casadi_text, _compile

FUNCTIONS = ("sliding_mode", "inverse_dynamics_jacobian", "adaptive", "mass_matrix")


@pytest.fixture(scope="module")
def model():
    return casadi_model("fivebar")


@pytest.mark.parametrize("real", ["double", "float"])
@pytest.mark.parametrize("short", FUNCTIONS)
def test_split_body_is_bit_identical_to_the_unsplit_one(model, short, real, tmp_path):
    f = model.raws[short]
    original = _casadi_text(f, real)
    whole, _ = casadi_emit._reschedule(original, {f.name(): f}, True, None)
    parts, _ = casadi_emit._reschedule(original, {f.name(): f}, True, 12, 30, None)
    assert "HMGEN_NOINLINE" in parts and "HMGEN_NOINLINE" not in whole
    ctype = ctypes.c_double if real == "double" else ctypes.c_float
    a, b = _compile(whole, tmp_path, "whole"), _compile(parts, tmp_path, "parts")
    rng = np.random.default_rng(12)
    dt, view = (np.float64, np.uint64) if real == "double" else (np.float32, np.uint32)
    for _ in range(200):
        inputs = [rng.uniform(-2.0, 2.0, f.nnz_in(i)) for i in range(f.n_in())]
        inputs[0] = rng.uniform(0.05, 1.5, f.nnz_in(0))
        for i, (x, y) in enumerate(zip(_call(a, f, ctype, inputs), _call(b, f, ctype, inputs))):
            assert np.array_equal(x.astype(dt).view(view), y.astype(dt).view(view)), (
                f"{f.name()} output {i} differs in bits:\n{x}\n{y}")


@pytest.mark.parametrize("short", FUNCTIONS)
def test_every_part_is_far_narrower_than_the_body_and_every_output_is_stored_once(model, short):
    alg = _algorithm_of(model.raws[short])
    seq = sx_schedule.order(alg)
    whole = sx_schedule.live_count(alg, seq)
    sp = sx_split.split(alg, seq, 16, max_ratio=None)
    assert sp is not None and len(sp.parts) > 1
    for p in sp.parts:
        # the greedy measures a draft of each part (every anchor with a
        # reader outside it passed on); the final part can differ from it by a
        # few values (seen: 22 at a budget of 16), never by the body's width
        assert sx_schedule.live_count(p.alg, p.seq) <= min(2 * 16, whole - 1)
    stored = sorted((s.out, s.nz) for p in sp.parts for s in p.alg.stores if hasattr(s, "out"))
    assert stored == sorted((s.out, s.nz) for s in alg.stores)


def test_the_jacobians_split_and_the_sliding_mode_does_not(model):
    """The gate that declines a split saving too little (max_ratio)."""
    for short, splits in (("inverse_dynamics_jacobian", True), ("sliding_mode", False)):
        alg = _algorithm_of(model.raws[short])
        seq = sx_schedule.order(alg)
        sp = sx_split.split(alg, seq, 16, 30)
        assert (sp is not None) == splits, short
        if sp is not None:
            assert sx_split.needed(sp) <= 0.7 * sx_schedule.live_count(alg, seq)


def test_a_body_within_the_budget_is_not_split(model):
    alg = _algorithm_of(model.raws["base_parameters"])
    seq = sx_schedule.order(alg)
    assert sx_split.split(alg, seq, sx_schedule.live_count(alg, seq)) is None
