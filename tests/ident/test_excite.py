"""Excitation design: the trajectory it writes is one the simulator follows,
obeys its limits, and conditions the regressor better than where it started."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from hmgen.ident import excite
from hmgen.runtime.binding import library
from hmgen.runtime.geometry import Geometry
from hmgen.ident.identification import estimate
from hmgen.runtime.params import load_params
from hmgen.sim.scenario import parse_scenario
from tests.scenario_text import PARAMS, SCENARIO, paper_doc

VMAX, AMAX, MARGIN = 6.0, 60.0, 0.3


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    out = tmp_path_factory.mktemp("excite") / "fragment.toml"
    rc = excite.main(["--params", str(PARAMS / "table1.toml"), "--out", str(out), "--harmonics", "2",
                      "--offset", "0.39,0", "--rate", "1.5,0", "--vmax", str(VMAX), "--amax", str(AMAX),
                      "--margin", str(MARGIN), "--maxiter", "250", "--restarts", "1"])
    assert rc == 0
    return tomllib.loads(out.read_text())


def test_fragment_replaces_a_scenario_trajectory(written):
    doc = paper_doc()
    doc["trajectory"] = written["trajectory"]
    doc.pop("study", None)
    s = parse_scenario(doc, SCENARIO.parent)
    assert s.trajectory.rate == (1.5, 0.0)


def test_design_keeps_speed_acceleration_and_singularity_limits(written):
    lib = library("fivebar")
    p = load_params(PARAMS / "table1.toml", check_geometry=False)
    doc = paper_doc()
    doc["trajectory"] = written["trajectory"]
    doc.pop("study", None)
    tr = parse_scenario(doc, SCENARIO.parent).trajectory
    t = np.linspace(0.0, 4.0, 4001)  # finer than the design's own samples
    q, dq, ddq = tr.evaluate(t)
    assert np.max(np.abs(dq)) <= VMAX * 1.01 and np.max(np.abs(ddq)) <= AMAX * 1.01
    qdep = np.array([lib.dependent_angles(p, 1, qk) for qk in q])
    measure = Geometry(lib.meta, p).singularity_measure(np.concatenate([q, qdep], axis=1))
    assert np.min(measure) >= MARGIN * 0.98


def test_design_lowers_the_condition_number_below_the_starting_guess():
    lib = library("fivebar")
    p = load_params(PARAMS / "table1.toml", check_geometry=False)
    prob = excite.Problem(lib, p, 1, 4.0, 2, [0.39, 0.0], [1.5, 0.0], VMAX, AMAX, MARGIN)
    x0 = prob.start(np.random.default_rng(0))
    d = excite.design(lib, p, 1, 4.0, 2, [0.39, 0.0], [1.5, 0.0], VMAX, AMAX, MARGIN, maxiter=250, restarts=1)
    assert d.condition_number < prob.evaluate(x0).condition_number
    # Independent recomputation of the objective from the written trajectory.
    q, dq, ddq = d.trajectory.evaluate(prob.t)
    A = estimate.regressor_rows(lib, p, 1, q, dq, ddq).reshape(-1, lib.ntheta + 4)
    assert np.isclose(np.linalg.cond(A / np.linalg.norm(A, axis=0)), d.condition_number, rtol=1e-9)


def test_bad_arguments_exit_2_with_one_line(tmp_path, capsys):
    assert excite.main(["--params", str(PARAMS / "table1.toml"), "--out", str(tmp_path / "f.toml"),
                        "--rate", "1.5"]) == 2
    assert "--rate" in capsys.readouterr().err
    assert excite.main(["--params", str(PARAMS / "table1.toml"), "--out", str(tmp_path / "f.toml"),
                        "--harmonics", "12"]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
