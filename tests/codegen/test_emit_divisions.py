"""The shared-reciprocal pass (codegen/sx_divisions.py): fewer divisions,
the same values to round-off.

The reference is CasADi's own numeric evaluation of the symbolic function
(no C involved); the rewritten body is compiled and called through CasADi's
calling convention at states near the paper's configuration.
"""

from __future__ import annotations

import ctypes
import json
import tomllib

import casadi as ca
import numpy as np
import pytest

from hmgen.codegen import casadi_emit, sx_algorithm, sx_divisions, sx_schedule
from hmgen.codegen.casadi_model import casadi_model
from hmgen.codegen.cbuild import REPO
from tests.codegen.test_emit_schedule import _call, _casadi_text, _compile

FUNCTIONS = ("inverse_dynamics", "forward_dynamics", "mass_matrix", "sliding_mode", "forward_dynamics_jacobian")


@pytest.fixture(scope="module")
def model():
    return casadi_model("fivebar")


@pytest.fixture(scope="module")
def table1():
    meta = json.loads((REPO / "generated" / "fivebar" / "fivebar_meta.json").read_text())
    given = tomllib.loads((REPO / "params" / "table1.toml").read_text())
    return np.array([given[p["name"]] for p in meta["parameters"]])


def _algorithm(f):
    text = _casadi_text(f, "double")
    head = casadi_emit._BODY.format(dict(casadi_emit._ENTRY.findall(text))[f.name()])
    start = text.index(head) + len(head)
    return sx_algorithm.read(f, text[start:text.index("\n}\n", start)])


def _divisions(alg) -> int:
    return sum(1 for n in alg.nodes if n.op in (ca.OP_DIV, ca.OP_INV))


def test_inverse_dynamics_divides_once_per_distinct_denominator(model):
    alg = _algorithm(model.raws["inverse_dynamics"])
    denominators = {n.args[1] for n in alg.nodes if n.op == ca.OP_DIV}
    denominators |= {n.args[0] for n in alg.nodes if n.op == ca.OP_INV}
    new, replaced = sx_divisions.shared_reciprocals(alg)
    assert replaced > 0
    assert _divisions(new) <= len(denominators) < _divisions(alg)
    assert not any(n.op == ca.OP_DIV for n in new.nodes), "a division by a shared denominator is left"
    assert sx_schedule.live_count(new, sx_schedule.order(new)) > 0


@pytest.mark.parametrize("short", FUNCTIONS)
def test_shared_reciprocals_agree_with_casadi_to_roundoff(model, table1, short, tmp_path):
    f = model.raws[short]
    text, _ = casadi_emit._reschedule(_casadi_text(f, "double"), {f.name(): f}, shared_reciprocals=True)
    lib = _compile(text, tmp_path, "div")
    rng = np.random.default_rng(3)
    worst = 0.0
    for _ in range(100):
        inputs = [rng.uniform(-1.5, 1.5, f.nnz_in(i)) for i in range(f.n_in())]
        inputs[0] = table1 * rng.uniform(0.9, 1.1, table1.size)
        inputs[1] = np.ones(f.nnz_in(1))                               # sigma: mode +1
        inputs[2] = np.array([np.pi / 8, 0.2]) + rng.uniform(-0.3, 0.3, 2)  # q near the paper's start
        exact = [np.array(o).ravel(order="F") for o in f.call([ca.DM(x) for x in inputs])]
        got = _call(lib, f, ctypes.c_double, inputs)
        for e, g in zip(exact, got):
            scale = max(np.max(np.abs(e)), 1e-300)
            worst = max(worst, float(np.max(np.abs(e - g)) / scale))
    assert worst <= 1e-13, f"{f.name()}: max |change| / max |output| = {worst:.2e}"
