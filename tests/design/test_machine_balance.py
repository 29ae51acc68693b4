"""A known answer: a single crank balanced by a counterweight (m_cw r_cw = m Lc) has no gravity torque at any
angle, and the co-design's variables, composition and epigraph objective find that counterweight."""

import dataclasses
import math
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

import hmgen
from hmgen.design.machine.model import load_model
from hmgen.design.machine.spec import Counterweight, load_spec
from hmgen.design.machine.variables import Layout

SPEC = Path(hmgen.ROOT) / "design" / "specs" / "fivebar_press.toml"


@pytest.fixture(scope="module")
def crank():
    """The five-bar with only its CV crank massive: joint 1's static torque is that crank's gravity torque."""
    spec = load_spec(SPEC)
    spec = dataclasses.replace(spec, geometry={}, counterweights=(Counterweight("link1", (0.0, 5.0), (-0.2, 0.2)),),
                               scale_bars=False)
    model = load_model("fivebar")
    p0 = hmgen.load_params(spec.params, "fivebar")
    names = [p["name"] for p in sorted(model.meta["parameters"], key=lambda p: p["index"])]
    for k in ("m2", "m3", "m4"):
        p0[names.index(k)] = 1e-9
    lay = Layout(spec, model, p0, "hm")
    return spec, model, p0, names, lay


def _static_torque(model, p, q1s, q2=0.3):
    f = model.f("inverse_dynamics")
    return [f(p, model.sigma(1), ca.vertcat(q, q2), ca.DM.zeros(2), ca.DM.zeros(2))[0] for q in q1s]


def test_balanced_crank_has_zero_gravity_torque_at_every_angle(crank):
    spec, model, p0, names, lay = crank
    m1, lc1 = p0[names.index("m1")], p0[names.index("Lc1")]
    m_cw = 0.5
    x = lay.pack({"cw.link1.mass": m_cw, "cw.link1.position": -m1 * lc1 / m_cw})
    p = lay.params(x)
    q1s = np.linspace(-math.pi, math.pi, 37)
    tau = np.array([float(t) for t in _static_torque(model, ca.DM(p), q1s)])
    unbalanced = np.array([float(t) for t in _static_torque(model, ca.DM(p0), q1s)])
    assert np.max(np.abs(unbalanced)) > 1e-3           # the crank alone does pull
    assert np.max(np.abs(tau)) < 1e-12 * 1e3


def test_optimiser_finds_the_balancing_counterweight(crank):
    spec, model, p0, names, lay = crank
    x = ca.MX.sym("x", lay.nx)
    p = lay.params(x)
    q1s = np.linspace(0, 2 * math.pi, 24, endpoint=False)
    tau = ca.vertcat(*_static_torque(model, p, q1s))
    t = lay.get(x, "peak")
    lo, hi = lay.bounds()
    fixed = [b for b in lay.blocks if not b.name.startswith(("cw.", "peak"))]
    for b in fixed:
        lo[b.offset:b.offset + b.size] = hi[b.offset:b.offset + b.size] = 0.0
    solver = ca.nlpsol("balance", "ipopt", {"x": x, "f": t, "g": ca.vertcat(t - tau, t + tau)},
                       {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes"})
    x0 = lay.pack({"cw.link1.mass": 0.2, "cw.link1.position": 0.1, "peak": 1.0})
    r = solver(x0=x0, lbx=lo, ubx=hi, lbg=0, ubg=np.inf)
    v = lay.unpack(np.array(r["x"]).ravel())
    m1, lc1 = p0[names.index("m1")], p0[names.index("Lc1")]
    assert solver.stats()["success"]
    assert v["cw.link1.mass"] * v["cw.link1.position"] == pytest.approx(-m1 * lc1, abs=1e-6)
    assert float(r["f"]) < 1e-6
