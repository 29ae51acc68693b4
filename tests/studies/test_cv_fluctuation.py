"""studies.cv_fluctuation: the CV speed fluctuation falls monotonically with the
flywheel inertia and approaches the coefficient-of-fluctuation estimate
E_fluct / (J_total omega^2) once the flywheel, not the motor's slip,
carries the load; the energy swing is checked against a closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hmgen.runtime.binding import Library
from hmgen.sim.cloop import REPO, Loop
from hmgen.studies import cv_fluctuation
from hmgen.sim.scenario import load_scenario

SCENARIO = REPO / "sim" / "scenarios" / "cv_motor.toml"
J_VALUES = (0.0, 0.3, 1.0, 3.0, 10.0, 30.0)


@pytest.fixture(scope="module")
def result(sim_env, tmp_path_factory):
    e = sim_env("fivebar")
    lib = Library(e.paths.lib, e.verified.meta)
    loop = Loop(e.paths.hmsim, e.paths.generated, name="fivebar")
    sc = load_scenario(SCENARIO)
    res = cv_fluctuation.study(sc, J_VALUES, "ct_exact", lib=lib, loop=loop)
    out = tmp_path_factory.mktemp("cvf")
    return res, cv_fluctuation.write(res, out), out


def test_fluctuation_decreases_monotonically_with_flywheel_inertia(result):
    res, _, _ = result
    d = [r["delta"] for r in res["rows"]]
    assert all(b < a for a, b in zip(d, d[1:])), d


def test_fluctuation_approaches_the_coefficient_of_fluctuation_estimate(result):
    res, _, _ = result
    gaps = [abs(1 - r["ratio"]) for r in res["rows"]]
    # the slip stiffness k lets the motor carry part of the load unless
    # J_total dominates k / Omega: the gap shrinks as J grows, and is small
    # at the largest J
    assert all(b < a for a, b in zip(gaps, gaps[1:])), gaps
    assert gaps[-1] < 0.01, gaps
    # below the estimate: the motor's torque helps, it never hurts
    assert all(r["ratio"] < 1 for r in res["rows"])


def test_without_flywheel_fluctuation_is_the_slip_limit(result):
    # J_total / k is 1.6 ms against a 4.2 s turn: the motor follows its
    # characteristic, so the speed swing is the load torque's swing over k
    res, _, _ = result
    assert res["rows"][0]["J"] == 0.0
    assert res["rows"][0]["delta"] == pytest.approx(res["slip_limit"], rel=0.02)


def test_mean_speed_is_the_nominal_one(result):
    # omega_sync is set from the angle-mean load, which the time mean of the
    # speed meets up to terms of second order in the fluctuation
    res, _, _ = result
    for r in res["rows"]:
        if r["delta"] > 0.1:
            continue
        assert r["mean_speed"] == pytest.approx(res["omega"], rel=2e-3)


def test_energy_swing_of_a_pure_sine_load_is_its_closed_form():
    # tau_L = a sin(theta): int (tau_L) dtheta swings by 2 a over a turn
    n, w, a = 2000, 1.5, 0.7
    t = np.arange(n) * (2 * math.pi / w / n)
    e, d = cv_fluctuation.estimate(t, 0.2 + a * np.sin(w * t), w, J_total=2.0)
    assert e == pytest.approx(2 * a, rel=1e-5)
    assert d == pytest.approx(2 * a / (2.0 * w ** 2), rel=1e-5)


def test_writes_table_and_figure(result):
    _, files, out = result
    assert set(files) >= {"cv_fluctuation.md", "cv_fluctuation.png", "cv_fluctuation.csv"}
    md = (out / "cv_fluctuation.md").read_text()
    assert md.count("\n| ") == len(J_VALUES) + 1
    assert (out / "cv_fluctuation.png").stat().st_size > 0


def test_non_periodic_servo_motion_is_refused(tmp_path):
    text = SCENARIO.read_text().replace("omega = [1.5, 4.5, 9.0]", "omega = [1.5707963267948966, 4.5, 9.0]")
    text = text.replace('"../../params/', f'"{REPO / "params"}/')
    p = tmp_path / "s.toml"
    p.write_text(text)
    with pytest.raises(cv_fluctuation.FluctuationError, match=r"trajectory\.q2\.omega\[0\]"):
        cv_fluctuation.study(load_scenario(p), (1.0,), lib=object(), loop=object())
