"""The whole co-design on the five-bar task (slow: ~3 minutes on 2 cores): the design's cycle reproduces the spec's stroke and
dwell on the dense grid, evaluated with the verified C library; and the proof's C-loop figures come from the C
loop: a perturbed plant changes them."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

import hmgen

SPEC = Path(hmgen.ROOT) / "design" / "specs" / "fivebar_press.toml"


def _libs(env):
    p = env.paths
    return {"lib": p.lib, "hmsim": p.hmsim, "generated": p.generated, "stamp": p.stamp}


@pytest.fixture(scope="module")
def libs(sim_env):
    """The five-bar's gated library and C loop (make's build when current, else the session's own)."""
    return _libs(sim_env("fivebar"))


@pytest.fixture(scope="module")
def design(tmp_path_factory, libs):
    """The five-bar task with 2 starts per optimisation and no swept front (the design at the spec's energy
    bound only), so the whole pipeline (direct drives, HM, baselines, gate, C loop) fits in a few minutes."""
    import dataclasses

    from hmgen.design.machine import design_machine
    from hmgen.design.machine.spec import load_spec

    out = tmp_path_factory.mktemp("dm5")
    spec = dataclasses.replace(load_spec(SPEC), starts=2, pareto_fractions=())
    with open("/dev/null", "w") as null:
        d = design_machine(spec, out, progress=null, libs=libs)
    return out, d


@pytest.mark.slow
def test_cycle_reproduces_stroke_and_dwell_with_the_c_library(design, libs):
    from hmgen.design.machine.spec import load_spec

    out, _ = design
    d = json.loads((out / "design.json").read_text())
    spec = load_spec(SPEC)
    lib = hmgen.library(d["mechanism"], lib_path=libs["lib"])
    p = np.array([d["params"][n] for n in hmgen.param_names(d["mechanism"])])
    q = np.array(d["cycle"]["q"])
    assert len(q) >= 2000
    z = np.zeros(2)
    y = np.array([lib.output_kinematics(p, d["mode"], qi, z, z)[0][spec.axis] for qi in q])
    assert abs(y.max() - spec.top) <= spec.top_tol
    assert abs(y.min() - spec.bottom) <= spec.bottom_tol
    th = np.array(d["cycle"]["t"]) * spec.rate
    dw = (th >= spec.dwell[0]) & (th <= spec.dwell[1])
    assert np.max(np.abs(y[dw] - spec.bottom)) <= spec.dwell_band
    assert d["results"]["gate"]["passed"]
    assert all(a["feasible_on_dense_grid"] for a in d["starts"]["hm"])


@pytest.mark.slow
def test_closed_loop_figures_change_when_the_plant_changes(design, libs):
    from hmgen.design.machine.proof import c_loop
    from hmgen.design.machine.spec import load_spec

    out, d = design
    spec = load_spec(SPEC)
    sc = hmgen.load_scenario(out / "scenario.toml")
    law = lambda th: np.zeros_like(th)  # noqa: E731
    base = c_loop(spec, out / "scenario.toml", law, libs=libs)
    heavy = sc.p_plant.copy()
    names = hmgen.param_names(d["mechanism"])
    heavy[names.index("m4")] *= 1.5
    pert = c_loop(spec, out / "scenario.toml", law, plant_override=heavy, libs=libs)
    assert base["servo"]["rms"] == pytest.approx(d["results"]["closed_loop"]["servo"]["rms"], rel=1e-9)
    assert pert["servo"]["rms"] != pytest.approx(base["servo"]["rms"], rel=1e-3)
    assert pert["cv_ripple"] != pytest.approx(base["cv_ripple"], rel=1e-4)
