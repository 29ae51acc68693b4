"""sim design's closed loop (sim/design_closed_loop.py): the designed motion,
run on the plant with the paper's sliding mode (and with the CV motor),
keeps the output within the spec's tolerance of the required law; the
measure is able to see a motion that does not; bad tables are refused."""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path

import numpy as np
import pytest

from hmgen.design import motion as design
from hmgen.runtime.binding import Library
from hmgen.sim.cloop import Loop
from hmgen.design.closed_loop import closed_loop, required_output
from hmgen.runtime.params import load_params

REPO = Path(__file__).resolve().parents[2]
SPEC = REPO / "design/specs/fivebar_dwell.toml"


def _spec(tmp_path, **changes):
    text = SPEC.read_text().replace('"../../params/', f'"{REPO / "params"}/')
    # 60 nodes (15 harmonics in trajectory.toml) and one turn keep it quick;
    # the fit's coarser error needs a wider margin than the committed spec's
    text = text.replace("nodes = 120", "nodes = 60").replace("cycles = 2 ", "cycles = 1 ")
    text = text.replace("margin = 2.0e-4", "margin = 4.0e-4")
    for old, new in changes.items():
        assert old in text, old
        text = text.replace(old, new)
    path = tmp_path / "spec.toml"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def designed(tmp_path_factory, sim_env):
    e = sim_env("fivebar")
    d = tmp_path_factory.mktemp("design_cl")
    out = d / "out"
    assert design.main([str(_spec(d)), "--out", str(out)]) == 0
    lib = Library(e.paths.lib, e.verified.meta)
    loop = Loop(e.paths.hmsim, e.paths.generated, name="fivebar")
    spec = design.load_spec(d / "spec.toml")
    return json.loads((out / "design.json").read_text()), out, spec, lib, loop


def test_designed_motion_tracks_within_tolerance_closed_loop(designed):
    r, out, spec, _, _ = designed
    cl = r["closed_loop"]
    assert cl["complete"]
    assert cl["output_error_max"] <= spec.tolerance, cl
    assert cl["within_tolerance"]
    # the optimiser's band is tolerance - margin; what the loop adds is small
    assert cl["output_error_max"] > r["optimised"]["output_error"] - 1e-5
    assert "## Closed loop" in (out / "design.md").read_text()
    assert (out / cl["figure"]).stat().st_size > 0


def test_closed_loop_with_the_cv_motor_tracks_within_tolerance(designed):
    r, out, spec, lib, loop = designed
    p = load_params(spec.params, spec.mechanism)
    s2 = dataclasses.replace(spec, closed_loop=dict(spec.closed_loop, cv_motor={"J": 0.5, "k": 2.0,
                                                                                 "tau_breakdown": 0.0}))
    cl = closed_loop(s2, lib, p, (out / "trajectory.toml").read_text(), out, loop=loop)
    assert cl["cv_motor"]["joint"] == "q1"
    assert cl["cv_speed_fluctuation"] > 0.01      # the CV speed does fluctuate ...
    assert cl["output_error_max"] <= spec.tolerance  # ... and the phase-locked servo keeps the law


def test_the_measure_sees_a_motion_off_the_law(designed):
    # the same run with the servo's offset moved by 0.05 rad: the output is
    # then several mm off, and the check must say so
    r, out, spec, lib, loop = designed
    p = load_params(spec.params, spec.mechanism)
    text = (out / "trajectory.toml").read_text()
    sv = f"q{2 - spec.cv_joint}"
    m = re.search(rf"\[trajectory\.{sv}\]\noffset = (\S+)", text)
    shifted = text.replace(m.group(0), m.group(0).replace(m.group(1), repr(float(m.group(1)) + 0.05)))
    cl = closed_loop(spec, lib, p, shifted, out, loop=loop)
    assert not cl["within_tolerance"] and cl["output_error_max"] > 3 * spec.tolerance


def test_required_output_is_the_designs_law_at_the_nodes(designed):
    _, _, spec, lib, _ = designed
    p = load_params(spec.params, spec.mechanism)
    t, q_cv, target = design.problem_data(spec, lib, p)[:3]
    got = required_output(spec, lib, p, q_cv - spec.cv_phase)
    # both hold the dwell at the natural height at its start, found by
    # linear interpolation: on the design's 60 nodes (spacing h = 0.105 rad,
    # error up to h^2/8 |y''| ~ 1e-4 m for the ~0.1 m/rad^2 curvature here)
    # and on the closed loop's fine grid; outside the dwell they agree closely
    dwell = (np.mod(q_cv - spec.cv_phase, 2 * np.pi) > spec.dwell[0] - spec.ramp) & \
            (np.mod(q_cv - spec.cv_phase, 2 * np.pi) < spec.dwell[1] + spec.ramp)
    np.testing.assert_allclose(got[~dwell], target[~dwell], rtol=0, atol=1e-7)
    np.testing.assert_allclose(got[dwell], target[dwell], rtol=0, atol=1.5e-4)


@pytest.mark.parametrize("old,new,key", [
    ("phi = 0.2 ", "phi = -0.2 ", "phi"),
    ("margin = 4.0e-4", "margin = 2.0e-3", "margin"),
    ("cycles = 1 ", "cycles = 0 ", "cycles"),
    ("P = [100.0, 200.0]", "P = [100.0]", "P"),
    ("dt = 1.0e-4 ", "speed_of_light = 3 ", "speed_of_light"),
])
def test_bad_closed_loop_table_is_refused_naming_the_key(tmp_path, capsys, old, new, key):
    path = _spec(tmp_path, **{old: new})
    assert design.main([str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and key in err[0] and "closed_loop" in err[0]


def test_sevenbar_spec_is_valid():
    spec = design.load_spec(REPO / "design/specs/sevenbar_dwell.toml")
    assert spec.mechanism == "sevenbar" and spec.closed_loop["model"].name == "sevenbar_estimated.toml"
    assert spec.margin < spec.tolerance


@pytest.mark.slow
def test_sevenbar_design_converges_and_tracks_within_tolerance(tmp_path, sim_env):
    sim_env("sevenbar")  # a gate-verified seven-bar library exists
    text = (REPO / "design/specs/sevenbar_dwell.toml").read_text().replace('"../../params/', f'"{REPO / "params"}/')
    path = tmp_path / "spec.toml"
    path.write_text(text)
    assert design.main([str(path), "--out", str(tmp_path / "out")]) == 0
    r = json.loads((tmp_path / "out" / "design.json").read_text())
    assert r["solver"]["success"] and r["optimised"]["violation"] < 1e-6
    assert r["closed_loop"]["within_tolerance"], r["closed_loop"]
