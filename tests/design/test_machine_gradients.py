"""Exact derivatives: the gradient of every objective and the Jacobian of every constraint of the co-design NLP
(both drives) agree with central differences, geometry and inertia variables included."""

import math
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

import hmgen
from hmgen.design.machine.model import load_model
from hmgen.design.machine.multistart import refresh_aux, start_points
from hmgen.design.machine.problem import build
from hmgen.design.machine.run import start_params
from hmgen.design.machine.spec import load_spec
from hmgen.design.machine.variables import Layout

SPEC = Path(hmgen.ROOT) / "design" / "specs" / "fivebar_press.toml"


@pytest.mark.parametrize("drive", ["hm", "direct"])
@pytest.mark.parametrize("objective", ["peak", "rms", "energy"])
def test_jacobians_match_central_differences(drive, objective):
    spec = load_spec(SPEC)
    model = load_model("fivebar")
    lay = Layout(spec, model, start_params(spec, model), drive)
    prob = build(lay, 12, objective=objective)
    x0 = start_points(lay, 2)[1]   # a perturbed start: counterweights and geometry off their bounds
    if drive == "hm":
        x0[lay.block("motion.b").offset] = 0.1
    x0 = refresh_aux(prob, x0)
    # the solver's vector: the design variables, then the energy's positive-power slack
    xs = ca.vertcat(prob.x, prob.slack)
    x0 = np.r_[x0, np.maximum(np.array(prob.power(x0)).ravel(), 0.0) + 0.01]
    fg = ca.Function("fg", [xs], [prob.f, prob.g])
    jac = ca.Function("jacobian_fg", [xs], [ca.jacobian(ca.vertcat(prob.f, prob.g), xs)])
    J = np.array(jac(x0))
    assert np.all(np.isfinite(J))
    rng = np.random.default_rng(3)
    scale = np.maximum(np.abs(x0), 0.05)
    for _ in range(4):
        d = rng.standard_normal(len(x0)) * scale
        h = 1e-6
        fp = np.concatenate([np.ravel(v) for v in fg(x0 + h * d)])
        fm = np.concatenate([np.ravel(v) for v in fg(x0 - h * d)])
        fd = (fp - fm) / (2 * h)
        ad = J @ d
        np.testing.assert_allclose(ad, fd, rtol=1e-5, atol=1e-6 * (1 + np.abs(fd).max()))
    # every geometry and counterweight variable moves something (in the direct drive the locked servo crank's
    # counterweight is held by the ground, so it moves nothing there)
    for b in lay.blocks:
        if b.name.startswith(("geometry.", "cw.")) and not (drive == "direct" and b.name.startswith("cw.link2")):
            assert np.any(J[:, b.offset] != 0), b.name
