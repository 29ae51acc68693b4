"""The metrics users read (metrics.json, report.md, the README tables) against
closed-form answers on synthetic signals.

Every expected value here is worked out by hand from the signal's definition
(a sine over whole periods, a square wave, a ramp), never taken from
sim.metrics itself.  ``make mutate`` runs this file against every mutant of
sim/metrics.py; a mutant that survives it is a number users could read wrong.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from hmgen.sim import metrics as M
from hmgen.sim.cloop import Run
from hmgen.runtime.errors import SimulationFault
from hmgen.sim.scenario import Case


# --------------------------------------------------------------- helpers
class _Scenario:
    """The one attribute of a Scenario that case_metrics reads."""

    def __init__(self, dt):
        self.dt = dt


def _case(controller="computed_torque", boundary_layer=False, gains=None, name="c"):
    if gains is None:
        gains = {"Kp": (400.0, 900.0), "Kv": (40.0, 60.0)} if controller == "computed_torque" else \
            {"P": (30.0, 20.0), "Ks": (2.0, 3.0), "phi": 0.5 if boundary_layer else 0.0}
    return Case(name=name, controller=controller, model="estimated", model_path=Path("/x/params/table2.toml"),
                p_model=np.zeros(18), control="sampled", boundary_layer=boundary_layer, gains=gains)


def _run(q_des, err, tau, complete=True, fault=None, dt=1e-3):
    """A Run whose tracking error is exactly ``err`` (q = q_des + err)."""
    q_des, err, tau = (np.asarray(a, dtype=float) for a in (q_des, err, tau))
    n, nq = tau.shape
    x = np.zeros((n, 2 * nq))
    x[:, :nq] = q_des + err
    xdes = np.zeros((n, 3 * nq))
    xdes[:, :nq] = q_des
    known = {"case": "c", "t": dt * np.arange(n), "x": x, "xdes": xdes, "tau": tau, "complete": complete,
             "fault": fault}
    # Fields metrics never reads (the dependent coordinates, under whatever name the loop gives them) get zeros.
    args = {f.name: known.get(f.name, np.zeros((n, 2))) for f in dataclasses.fields(Run)
            if f.name in known or f.default is dataclasses.MISSING}
    return Run(**args)


def _sines(n, periods, amplitude, phase=(0.0, 0.0)):
    """(n, 2) samples of A_j sin(2 pi periods k / n + ph_j): whole periods, no endpoint."""
    k = np.arange(n)[:, None]
    return np.asarray(amplitude) * np.sin(2 * np.pi * periods * k / n + np.asarray(phase))


def _square(n, K):
    """(n, 2) torque switching between +K_j and -K_j at every sample."""
    sign = np.where(np.arange(n) % 2 == 0, 1.0, -1.0)[:, None]
    return sign * np.asarray(K)


def _ramp(n, start, slope):
    return np.asarray(start) + np.arange(n)[:, None] * np.asarray(slope)


A = (0.3, 2.5)     # rad, per joint: different so a mix-up of joints shows
K = (1.5, 0.25)    # N m


def _assert_list(value, expected, rtol=1e-13, atol=0.0):
    """A per-joint list of plain floats equal to ``expected``; prints both on failure."""
    assert isinstance(value, list) and len(value) == len(expected), f"got {value!r}, expected {expected!r}"
    assert all(type(v) is float for v in value), f"not plain floats: {value!r}"
    assert np.allclose(value, expected, rtol=rtol, atol=atol), f"got {value!r}, expected {expected!r}"


# --------------------------------------------------------------- rms
def test_rms_of_sine_over_whole_periods_is_amplitude_over_sqrt2():
    # sum_k sin^2(2 pi p k / n + ph) = n / 2 exactly for 0 < 2p < n.
    a = _sines(400, 3, A, phase=(0.2, -1.1))
    _assert_list(M.rms(a).tolist(), [A[0] / math.sqrt(2), A[1] / math.sqrt(2)])


def test_rms_of_constant_is_its_magnitude():
    a = np.tile([-3.0, 0.5], (7, 1))
    _assert_list(M.rms(a).tolist(), [3.0, 0.5])


def test_rms_of_two_levels_is_root_of_mean_square():
    # Half the samples at 3, half at -1: sqrt((9 + 1) / 2) = sqrt(5); mean |e| would be 2.
    a = np.array([[3.0, 1.0], [-1.0, 1.0]] * 5)
    _assert_list(M.rms(a).tolist(), [math.sqrt(5.0), 1.0])


def test_rms_is_not_the_mean_absolute_value():
    # The two differ for any signal that is not constant in magnitude: a sine has
    # mean |A sin| = 2A/pi, rms A/sqrt(2).
    a = _sines(1000, 5, A)
    mean_abs = [2 * A[0] / math.pi, 2 * A[1] / math.pi]
    assert not np.allclose(M.rms(a), mean_abs, rtol=1e-3)
    _assert_list(M.rms(a).tolist(), [A[0] / math.sqrt(2), A[1] / math.sqrt(2)])


def test_rms_of_an_all_zero_column_is_zero_not_nan():
    # the peak scaling must not divide a zero signal by its zero peak
    r = M.rms(np.array([[0.0, 3.0], [0.0, -4.0]]))
    assert r[0] == 0.0 and r[1] == pytest.approx(math.sqrt(12.5), rel=1e-15)


def test_rms_of_a_signal_that_reached_infinity_is_infinity():
    r = M.rms(np.array([[1.0, 2.0], [np.inf, 2.0], [1.0, 2.0]]))
    assert r[0] == np.inf and r[1] == pytest.approx(2.0, rel=1e-15)


def test_rms_of_a_run_near_the_overflow_is_finite_and_right():
    # a**2 overflows for |a| > 1.3e154; sqrt(mean(a^2)) itself is 1e200 * sqrt(5/2)
    a = np.array([[1e200, 0.5], [-2e200, 0.5]])
    r = M.rms(a)
    assert r[0] == pytest.approx(1e200 * math.sqrt(2.5), rel=1e-14) and r[1] == pytest.approx(0.5, rel=1e-15)


def test_rms_of_no_samples_has_one_value_per_column():
    with np.errstate(invalid="ignore"), pytest.warns(RuntimeWarning):
        r = M.rms(np.zeros((0, 3)))
    assert r.shape == (3,)


def test_rms_accepts_integer_samples():
    _assert_list(M.rms([[3, 4], [-3, 4]]).tolist(), [3.0, 4.0])


# --------------------------------------------------------------- peak
def test_peak_of_sine_sampled_at_its_crest_is_amplitude():
    # n = 4 p samples per whole period include the crest (k = n / (4 p)).
    _assert_list(M.peak(_sines(400, 2, A)).tolist(), list(A), rtol=1e-15)


def test_peak_is_largest_magnitude_of_either_sign():
    a = np.array([[0.1, 2.0], [-0.7, -0.5], [0.3, -4.0], [0.69, 3.99]])
    _assert_list(M.peak(a).tolist(), [0.7, 4.0], rtol=0)


# --------------------------------------------------------------- chattering
def test_square_wave_at_sample_rate_chatters_twice_its_amplitude():
    _assert_list(M.chattering(_square(101, K)).tolist(), [2 * K[0], 2 * K[1]], rtol=1e-15)


def test_constant_torque_does_not_chatter():
    _assert_list(M.chattering(np.tile([0.8, -0.3], (50, 1))).tolist(), [0.0, 0.0], rtol=0)


def test_ramp_chatters_its_slope_in_either_direction():
    _assert_list(M.chattering(_ramp(40, (1.0, 5.0), (0.25, -0.5))).tolist(), [0.25, 0.5])


def test_square_wave_at_half_the_sample_rate_chatters_six_sevenths_of_amplitude():
    # +K +K -K -K +K +K -K -K: 7 steps, 3 of them 2K in size, so mean 6K/7.
    sign = np.array([1, 1, -1, -1, 1, 1, -1, -1], dtype=float)[:, None]
    _assert_list(M.chattering(sign * np.asarray(K)).tolist(), [6 * K[0] / 7, 6 * K[1] / 7])


def test_two_samples_chatter_by_their_difference():
    _assert_list(M.chattering([[1.0, -2.0], [0.5, 1.0]]).tolist(), [0.5, 3.0], rtol=0)


def test_single_sample_scores_zero_chattering_not_nan():
    _assert_list(M.chattering([[1.0, -2.0]]).tolist(), [0.0, 0.0], rtol=0)


# --------------------------------------------------------------- one run
def test_case_metrics_of_synthetic_run_match_closed_forms():
    n = 400
    # q_des is far from zero and moving, so any statistic of q instead of q - q_des shows.
    q_des = _ramp(n, (1.0, -2.0), (0.01, 0.02))
    run = _run(q_des, _sines(n, 4, A, phase=(0.0, math.pi)), _square(n, K))
    m = M.case_metrics(_Scenario(1e-3), _case(), run)
    _assert_list(m["rms_error"], [A[0] / math.sqrt(2), A[1] / math.sqrt(2)], rtol=1e-12)
    _assert_list(m["max_error"], list(A), rtol=1e-12)
    _assert_list(m["rms_torque"], list(K))          # |tau| = K at every sample
    _assert_list(m["max_torque"], list(K))
    _assert_list(m["chattering"], [2 * K[0], 2 * K[1]])
    assert m["samples"] == n and type(m["samples"]) is int
    assert m["complete"] is True and "fault" not in m


def test_error_metrics_use_q_minus_q_des_not_q():
    n = 8
    q_des = np.tile([10.0, -10.0], (n, 1))
    err = np.array([[0.5, -0.25]] * n)
    m = M.case_metrics(_Scenario(1e-3), _case(), _run(q_des, err, np.zeros((n, 2))))
    _assert_list(m["rms_error"], [0.5, 0.25])
    _assert_list(m["max_error"], [0.5, 0.25])


def test_torque_statistics_are_per_joint_and_independent_of_error():
    n = 6
    tau = np.array([[2.0, 0.0], [-2.0, 0.0], [2.0, 1.0], [-2.0, 1.0], [2.0, 0.0], [-2.0, 0.0]])
    m = M.case_metrics(_Scenario(1e-3), _case(), _run(np.zeros((n, 2)), np.ones((n, 2)), tau))
    _assert_list(m["rms_torque"], [2.0, math.sqrt(2.0 / 6.0)])
    _assert_list(m["max_torque"], [2.0, 1.0])
    _assert_list(m["chattering"], [4.0, 2.0 / 5.0])
    _assert_list(m["rms_error"], [1.0, 1.0])


def test_one_sample_run_has_statistics_and_zero_chattering():
    m = M.case_metrics(_Scenario(1e-3), _case(), _run([[0.0, 0.0]], [[0.2, -0.1]], [[1.0, -3.0]]))
    _assert_list(m["rms_error"], [0.2, 0.1])
    _assert_list(m["max_torque"], [1.0, 3.0])
    _assert_list(m["chattering"], [0.0, 0.0], rtol=0)
    assert m["samples"] == 1


def test_run_without_samples_reports_none_not_nan():
    fault = SimulationFault(-3, "singular", 0.0, 0, [0.1, 0.2, 0.0, 0.0])
    run = _run(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2)), complete=False, fault=fault)
    m = M.case_metrics(_Scenario(1e-3), _case(), run)
    for key in M.STATISTICS:
        assert m[key] is None, key
    assert m["samples"] == 0


def test_statistics_names_are_the_five_user_facing_ones():
    assert M.STATISTICS == ("rms_error", "max_error", "rms_torque", "max_torque", "chattering")
    n = 4
    stats = M.run_statistics(_run(np.zeros((n, 2)), np.ones((n, 2)), np.ones((n, 2))))
    assert tuple(stats) == M.STATISTICS


def test_incomplete_run_reports_its_fault():
    fault = SimulationFault(-7, "plant failed", 0.0123, 123, [0.1, 0.2, 0.3, 0.4])
    n = 124
    run = _run(np.zeros((n, 2)), np.zeros((n, 2)), np.zeros((n, 2)), complete=False, fault=fault)
    m = M.case_metrics(_Scenario(1e-4), _case(), run)
    assert m["complete"] is False
    assert m["fault"] == {"status": -7, "time": 0.0123, "step": 123, "message": str(fault)}
    assert "t=0.0123 s (step 123)" in m["fault"]["message"]


def test_case_description_fields_come_from_case_and_scenario():
    run = _run(np.zeros((3, 2)), np.zeros((3, 2)), np.zeros((3, 2)))
    m = M.case_metrics(_Scenario(2.5e-4), _case(), run)
    assert (m["controller"], m["model"], m["model_file"], m["control"], m["dt"]) == \
        ("computed_torque", "estimated", "table2.toml", "sampled", 2.5e-4)
    assert m["gains"] == {"Kp": [400.0, 900.0], "Kv": [40.0, 60.0]}


@pytest.mark.parametrize("controller, boundary_layer, expected", [
    ("computed_torque", False, None),
    ("computed_torque", True, None),
    ("sliding_mode", False, "sgn(s)"),
    ("sliding_mode", True, "sat(s/phi)"),
])
def test_switching_law_names_the_sliding_mode_term(controller, boundary_layer, expected):
    case = _case(controller, boundary_layer)
    assert M.switching_law(case) == expected
    run = _run(np.zeros((3, 2)), np.zeros((3, 2)), np.zeros((3, 2)))
    assert M.case_metrics(_Scenario(1e-3), case, run)["switching"] == expected


@pytest.mark.parametrize("controller", ["computed_torque", "a_future_law", "z_future_law"])
def test_switching_law_is_none_for_every_controller_but_sliding_mode(controller):
    # Names on both sides of "sliding_mode" in sort order: the test is of equality, not of order.
    assert M.switching_law(_case(controller, True, gains={})) is None


def test_switching_law_compares_controller_names_by_value():
    # In a run the name is parsed from the scenario file: a new str object, not the interned literal.
    name = tomllib.loads('c = "sliding_mode"')["c"]
    name = "".join(list(name))
    assert M.switching_law(_case(name, False)) == "sgn(s)"
    assert M.switching_law(_case(name, True)) == "sat(s/phi)"


def test_gains_tuples_become_lists_and_scalars_stay():
    case = _case("sliding_mode", True, gains={"P": (30.0, 20.0), "Ks": (2.0, 3.0), "phi": 0.5})
    run = _run(np.zeros((3, 2)), np.zeros((3, 2)), np.zeros((3, 2)))
    g = M.case_metrics(_Scenario(1e-3), case, run)["gains"]
    assert g == {"P": [30.0, 20.0], "Ks": [2.0, 3.0], "phi": 0.5}
    assert type(g["P"]) is list and type(g["phi"]) is float


# --------------------------------------------------------------- rounding
def test_rounding_keeps_twelve_significant_digits():
    assert M.DIGITS == 12
    assert M.rounded(2.0 / 3.0) == 0.666666666667
    assert M.rounded(-1234.56789012345678) == -1234.56789012
    assert M.rounded(1.0e-7 / 3.0) == 3.33333333333e-8


def test_rounding_recurses_and_leaves_non_floats_alone():
    doc = {"a": (1.0 / 3.0, [2.0 / 3.0, "x"]), "n": 7, "b": True, "none": None, "s": "1.23456789012345"}
    out = M.rounded(doc)
    assert out == {"a": [0.333333333333, [0.666666666667, "x"]], "n": 7, "b": True, "none": None,
                   "s": "1.23456789012345"}
    assert type(out["a"]) is list and type(out["n"]) is int and out["b"] is True
