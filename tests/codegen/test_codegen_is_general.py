"""codegen/ emits a working, checked C library for any description, not
only the five-bar: every description of the registry, as generated
(tests/fresh.py: under_test), compiled with codegen.cbuild's strict flags and compared
at consistent states with the derivation it came from."""

from __future__ import annotations

import ctypes
import importlib
import json
import math

import numpy as np
import pytest

from hmgen.codegen import cbuild
from hmgen.derive.model import derive_model
from tests import drivertable, fresh
from tests.derive.test_mechanism_description_is_general import _signs
from hmgen.verify import parameters as vparams
from hmgen.verify.reference import Reference
from hmgen.verify.sampling import sample_states

PS = [0.04, 0.15, 0.015, 0.05, 0.3, 0.2, 0.5, 1e-4, 6e-4, 9.81]
DP = ctypes.POINTER(ctypes.c_double)
MECHANISMS = list(cbuild.mechanisms())


def _build(name, tmp):
    gen = fresh.under_test(name)
    meta = json.loads((gen / f"{name}_meta.json").read_text(encoding="utf-8"))
    so = cbuild.compile_shared(fresh.double_sources(gen, meta), tmp / f"lib{name}.so")
    return ctypes.CDLL(str(so)), meta


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    return _build("slidercrank", tmp_path_factory.mktemp("slidercrank"))


def _call(lib, name, *arrays_and_scalars, n_out):
    out = np.full(n_out, 7.0)
    args = []
    for a in arrays_and_scalars:
        if isinstance(a, int):
            args.append(ctypes.c_int(a))
        else:
            args.append(np.ascontiguousarray(a, dtype=float).ctypes.data_as(DP))
    st = getattr(lib, name)(*args, out.ctypes.data_as(DP))
    return st, out


@pytest.mark.parametrize("name", MECHANISMS)
def test_generated_library_matches_its_derivation(name, tmp_path):
    """Inverse dynamics (Christoffel form of the derivation vs the C's
    projected form), D and forward dynamics, at states the independent
    reference samples in every mode."""
    so, meta = _build(name, tmp_path)
    spec = cbuild.mechanisms()[name]
    mod, _, attr = spec.partition(":")
    model = derive_model(getattr(importlib.import_module(mod), attr))
    tau_sym = model.lambdify(model.dynamics.inverse_dynamics)
    D_sym = model.lambdify(model.dynamics.mass_matrix)
    ref = Reference(meta)
    nq = ref.nq
    files = vparams.files_for(cbuild.REPO / "params", name)
    p = vparams.load(files[0], meta) if files else np.array(drivertable.role_parameter_sets(meta)[0])
    for s in sample_states(ref, np.random.default_rng(5), p, 4, name):
        signs = _signs(s.mode, meta)
        st, tau = _call(so, f"{name}_inverse_dynamics", s.p, s.mode, s.q, s.dq, s.ddq, n_out=nq)
        assert st == 0, (name, s.mode, s.q, st)
        want = np.array(tau_sym(s.p, signs, s.q, s.dq, s.ddq), dtype=float).ravel()
        assert np.max(np.abs(tau - want)) <= 1e-9 * max(1.0, float(np.max(np.abs(want)))), (name, tau, want)
        st, D = _call(so, f"{name}_mass_matrix", s.p, s.mode, s.q, n_out=nq * nq)
        Dw = np.array(D_sym(s.p, signs, s.q), dtype=float).reshape(nq, nq)
        assert st == 0 and np.max(np.abs(D - Dw.ravel(order="F"))) <= 1e-12 * float(np.max(np.abs(Dw))), (D, Dw)
        st, acc = _call(so, f"{name}_forward_dynamics", s.p, s.mode, s.q, s.dq, tau, n_out=nq)
        assert st == 0 and np.max(np.abs(Dw @ (acc - s.ddq))) <= 1e-9 * max(1.0, float(np.max(np.abs(tau)))), (
            acc, s.ddq)


def test_slider_crank_library_refuses_a_crank_the_rod_cannot_follow(lib):
    so, meta = lib
    p = np.array(PS)
    p[0] = 0.2  # crank longer than the 0.15 m rod: at q1 = pi/2 the rod cannot reach the slider's line
    st, out = _call(so, "slidercrank_inverse_dynamics", p, 1, [math.pi / 2], [0.0], [0.0], n_out=1)
    assert st == meta["status"]["ERR_NOT_ASSEMBLED"] and out[0] == 7.0
    msg = ctypes.CDLL.__getitem__(so, "slidercrank_status_message")
    msg.restype = ctypes.c_char_p
    assert b"perpendicular" in msg(meta["status"]["ERR_SINGULAR"])
