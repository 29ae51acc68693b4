"""Plant friction, torque limits and the measurement channel of a simulated run.

All of it is off unless a scenario asks: a run without [actuators] is the
run it always was, and the paper's scenario has none.
"""

from __future__ import annotations

import numpy as np
import pytest

from hmgen.runtime.binding import library
from hmgen.sim.cloop import default_loop
from hmgen.runtime.errors import InvalidScenarioError
from hmgen.ident.identification import data, pipeline
from hmgen.sim.sensors import measured_signals, write_measured_csv
from hmgen.runtime.params import load_params
from hmgen.sim.scenario import load_scenario, parse_scenario
from tests.scenario_text import PARAMS, SCENARIO, paper_doc

EXPERIMENT = SCENARIO.parent / "identification_experiment.toml"


def _short(doc=None, horizon=0.5, **tables):
    doc = doc or paper_doc()
    doc["simulation"]["horizon"] = horizon
    doc.pop("study", None)
    doc["case"] = doc["case"][:1]
    doc.update(tables)
    return parse_scenario(doc, SCENARIO.parent)


@pytest.fixture(scope="module")
def loop():
    return default_loop("fivebar")


def test_paper_scenario_has_no_friction_limits_or_sensors():
    s = load_scenario(SCENARIO)
    assert s.actuation is None and s.sensors is None


def test_zero_friction_and_no_limits_reproduce_the_ideal_run_bit_for_bit(loop):
    ideal = _short()
    zero = _short(actuators={"viscous": [0.0, 0.0], "coulomb": [0.0, 0.0], "tau_max": [0.0, 0.0]})
    a, b = loop.run_case(ideal, ideal.cases[0]), loop.run_case(zero, zero.cases[0])
    assert np.array_equal(a.x, b.x) and np.array_equal(a.tau, b.tau)


def test_viscous_friction_enters_the_plant_as_minus_b_dq(loop):
    # Over one step from the same state and torque, the friction changes the
    # velocity increment by -b dq dt / D to first order: compare with the
    # ideal run's own mass matrix.
    lib = library("fivebar")
    b = np.array([0.5, 0.0])
    ideal = _short(horizon=0.0002)
    fric = _short(horizon=0.0002, actuators={"viscous": b.tolist()})
    a, f = loop.run_case(ideal, ideal.cases[0]), loop.run_case(fric, fric.cases[0])
    q0, dq0 = a.x[0, :2], a.x[0, 2:]
    D = lib.mass_matrix(ideal.p_plant, 1, q0)
    expected = -np.linalg.solve(D, b * dq0) * ideal.dt
    got = f.x[1, 2:] - a.x[1, 2:]
    assert np.allclose(got, expected, rtol=2e-2, atol=1e-9)


def test_torque_limit_clips_what_is_applied_and_logged(loop):
    s = _short(horizon=0.2, actuators={"tau_max": [0.05, 0.05]})
    run = loop.run_case(s, s.cases[0])
    assert np.max(np.abs(run.tau)) <= 0.05 + 1e-15
    assert np.any(np.abs(run.tau) == 0.05)


def test_bad_actuator_and_sensor_values_name_their_key():
    with pytest.raises(InvalidScenarioError, match=r"actuators\.viscous\[1\]"):
        _short(actuators={"viscous": [0.0, -1.0]})
    with pytest.raises(InvalidScenarioError, match=r"actuators\.coulomb_eps"):
        _short(actuators={"coulomb": [0.1, 0.1], "coulomb_eps": 0.0})
    with pytest.raises(InvalidScenarioError, match=r"sensors\.delay_samples"):
        _short(sensors={"delay_samples": -2})
    with pytest.raises(InvalidScenarioError, match=r"sensors"):
        _short(sensors={"gain": 1.0})


def test_measured_signals_quantise_angles_and_delay_torques(loop, tmp_path):
    s = _short(horizon=0.05, sensors={"counts_per_rev": 4096, "delay_samples": 3})
    run = loop.run_case(s, s.cases[0])
    t, q, tau = measured_signals(run, s)
    step = 2 * np.pi / 4096
    assert np.allclose(q / step, np.round(q / step), atol=1e-9)
    assert np.max(np.abs(q - run.q)) <= step / 2 + 1e-12
    assert np.array_equal(tau[3:], run.tau[:-3])
    path = write_measured_csv(run, s, tmp_path / "m.csv")
    back = data.read_csv(path, ("q1", "q2"))
    assert np.array_equal(back.q, q) and np.array_equal(back.tau, tau)


def test_closed_loop_experiment_with_friction_noise_and_quantisation_is_identified(loop):
    """The shipped experiment: Table 1 machine plus friction, under computed torque that
    does not know the friction, logged through a 16-bit encoder and noisy torque sensors."""
    s = load_scenario(EXPERIMENT)
    run = loop.run_case(s, s.cases[0])
    lib = library("fivebar")
    p1 = load_params(PARAMS / "table1.toml", check_geometry=False)
    truth = np.concatenate([lib.base_parameters(p1), s.actuation.viscous, s.actuation.coulomb])
    t, q, tau = measured_signals(run, s)
    meas = data.Measurements(t=t, q=q, tau=tau, dt=float(t[1] - t[0]), q_names=("q1", "q2"),
                             tau_names=("tau1", "tau2"), path="<run>")
    est = pipeline.identify(lib, meas, p1).estimate
    z = (est.value - truth) / est.std
    assert np.all(np.abs(z) < 3.0), dict(zip(est.names, np.round(z, 2)))
