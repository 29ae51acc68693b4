"""The cross-check's verdict logic (crosscheck/verdict.py) against hand-worked cases.

Imports neither SymPy nor the model, so it is the scoped selection that
`make mutate` runs against every mutant of crosscheck/verdict.py (about a
second a run). Expected values are worked out by hand in the comments.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hmgen.crosscheck import verdict as V


def _fresh(s: str) -> str:
    # An equal string that is not the same object: statuses and equation
    # labels arrive from JSON and formatting, never as the module's literals.
    return "".join(list(s))


# ------------------------------------------------------------------ wrap_angle
def test_wrap_angle_maps_into_minus_pi_to_pi():
    a = [0.0, 1.0, 3.5, -3.5, 7.0, math.pi]
    want = [0.0, 1.0, 3.5 - 2 * math.pi, -3.5 + 2 * math.pi, 7.0 - 2 * math.pi, -math.pi]
    np.testing.assert_allclose(V.wrap_angle(a), want, rtol=0, atol=1e-15)


# ------------------------------------------------------------------ discrepancy
def test_discrepancy_is_relative_to_the_largest_correct_entry_and_points_at_the_worst_one():
    # |1 - 1| = 0, |2.5 - 2| = 0.5, |-4 - (-4)| = 0; largest |correct| = 4 -> 0.5 / 4, at index 1
    e, i = V.discrepancy([1.0, 2.5, -4.0], [1.0, 2.0, -4.0])
    assert e == pytest.approx(0.125) and i == 1
    e, i = V.discrepancy([1.0, 2.5], [1.0, 2.0], scale=10.0)     # 0.5 / 10
    assert e == pytest.approx(0.05) and i == 1


def test_discrepancy_of_angles_is_taken_mod_two_pi():
    assert V.discrepancy(0.3 + 2 * math.pi, 0.3, scale=1.0, angle=True)[0] < 1e-12
    assert V.discrepancy(0.3 + 1.0, 0.3, scale=1.0, angle=True)[0] == pytest.approx(1.0)
    assert V.discrepancy(0.3 - 5.0, 0.3, scale=1.0, angle=True)[0] == pytest.approx(2 * math.pi - 5.0)
    assert V.discrepancy(0.3 + 2 * math.pi, 0.3, scale=1.0)[0] == pytest.approx(2 * math.pi)


@pytest.mark.parametrize("printed,correct", [
    ([1.0, 2.0], [1.0, 2.0, 3.0]),      # shorter
    ([1.0, 2.0, 3.0], [1.0, 2.0]),      # longer
    (np.zeros((2, 2)), np.zeros(2)),    # another rank
])
def test_a_shape_mismatch_is_an_infinite_discrepancy_without_an_index(printed, correct):
    assert V.discrepancy(printed, correct) == (math.inf, None)


def test_a_non_finite_difference_is_infinite_at_the_first_such_entry():
    assert V.discrepancy([0.0, math.nan, math.inf], [0.0, 1.0, 1.0]) == (math.inf, 1)


def test_a_nonzero_value_where_the_correct_one_is_exactly_zero_is_wholly_wrong():
    # Scale 0 is replaced by a tiny one, so any nonzero difference is enormous, not 1e-20.
    e, i = V.discrepancy([1e-20], [0.0])
    assert e > 1e200 and i == 0
    assert V.numeric_verdict(e, V.TOL) == V.DISAGREES


def test_two_exact_zeros_agree():
    assert V.discrepancy([0.0, 0.0], [0.0, 0.0]) == (0.0, 0)


# ------------------------------------------------------------------ tolerances
def test_exact_formulas_agree_at_round_off_and_disagree_at_a_part_in_a_hundred_million():
    assert V.numeric_verdict(1e-12, V.TOL) == V.AGREES
    assert V.numeric_verdict(1e-8, V.TOL) == V.DISAGREES


def test_a_central_difference_of_a_right_derivative_agrees_and_a_wrong_one_does_not():
    # d/dx sin at x = 1 is cos(1); the central difference with h = 1e-5 is off by ~h^2/6.
    h, x = 1e-5, 1.0
    fd = (math.sin(x + h) - math.sin(x - h)) / (2 * h)
    assert V.numeric_verdict(V.discrepancy(math.cos(x), fd)[0], V.TOL_FD) == V.AGREES
    assert V.numeric_verdict(V.discrepancy(1.0001 * math.cos(x), fd)[0], V.TOL_FD) == V.DISAGREES


def test_numeric_verdict_disagrees_only_strictly_above_the_tolerance():
    assert V.numeric_verdict(V.TOL, V.TOL) == V.AGREES
    assert V.numeric_verdict(V.TOL * 1.01, V.TOL) == V.DISAGREES
    assert V.numeric_verdict(math.inf, V.TOL) == V.DISAGREES
    assert V.exceeds(0.2, 0.1) and not V.exceeds(0.1, 0.1) and not V.exceeds(0.05, 0.1)


# ------------------------------------------------------------------ aggregate
ERRORS = [[(0.0, 0), (1e-13, 0)],          # state 0: right
          [(1e-3, 1), (5e-2, 0)],          # state 1: both parts wrong, "b" worse
          [(1.0, 0), (0.0, 0)]]            # state 2: worst overall, but not the first wrong one
LABELS = ["Table 1", "Table 2", "Table 2"]
NAMES = [["a", "b"]] * 3


def test_aggregate_summarises_by_set_and_by_part():
    agg = V.aggregate(ERRORS, LABELS, NAMES, tol=1e-9)
    assert agg["status"] == V.DISAGREES and agg["worst"] == 1.0
    assert agg["by_set"] == {"Table 1": 1e-13, "Table 2": 1.0}
    assert agg["by_part"] == {"a": 1.0, "b": 5e-2}


def test_the_counterexample_is_the_worst_part_of_the_first_wrong_state():
    assert V.aggregate(ERRORS, LABELS, NAMES, tol=1e-9)["counterexample"] == (1, 1, 0)
    assert V.aggregate(ERRORS[:1], LABELS[:1], NAMES[:1], tol=1e-9)["counterexample"] is None


def test_the_preferred_part_is_shown_when_it_is_wrong_there():
    assert V.aggregate(ERRORS, LABELS, NAMES, tol=1e-9, preferred="a")["counterexample"] == (1, 0, 1)
    # "a" is worse and sorts before "b", but "b" is the one asked for
    errs = [[(0.5, 4), (0.1, 2)]]
    assert V.aggregate(errs, ["T"], [["a", "b"]], tol=1e-9, preferred="b")["counterexample"] == (0, 1, 2)
    # matched by value: a name built at run time is the same name
    assert V.aggregate(errs, ["T"], [["a", "bb"]], tol=1e-9,
                       preferred=_fresh("bb"))["counterexample"] == (0, 1, 2)


def test_a_preferred_part_that_is_right_there_is_not_shown():
    errs = [[(0.5, 4), (0.0, 2)]]
    assert V.aggregate(errs, ["T"], [["a", "b"]], tol=1e-9, preferred="b")["counterexample"] == (0, 0, 4)


def test_of_several_wrong_parts_with_the_preferred_name_the_first_is_shown():
    errs = [[(0.1, 1), (0.3, 2), (0.2, 3)]]
    assert V.aggregate(errs, ["T"], [["p", "q", "p"]], tol=1e-9, preferred="p")["counterexample"] == (0, 0, 1)


def test_a_tie_for_the_worst_part_goes_to_the_later_part():
    errs = [[(0.5, 3), (0.5, 7)]]
    assert V.aggregate(errs, ["T"], [["a", "b"]], tol=1e-9)["counterexample"] == (0, 1, 7)


def test_all_exact_parts_give_a_worst_of_zero():
    agg = V.aggregate([[(0.0, 0)], [(0.0, 0)]], ["T", "U"], [["a"], ["a"]], tol=1e-9)
    assert agg == {"status": V.AGREES, "worst": 0.0, "by_set": {"T": 0.0, "U": 0.0}, "by_part": {"a": 0.0},
                   "counterexample": None}


def test_no_states_is_no_discrepancy():
    agg = V.aggregate([], [], [], tol=1e-9)
    assert agg["worst"] == 0.0 and agg["status"] == V.AGREES and agg["counterexample"] is None


# ------------------------------------------------------------------ Lyapunov, proof, theorem, passivity
def test_lyapunov_violation_is_the_excess_over_the_bound_relative_to_it():
    assert V.lyapunov_violation(-1.0, -2.0) == pytest.approx(0.5)     # (-1 + 2) / 2: above the bound
    assert V.lyapunov_violation(-3.0, -1.0) == pytest.approx(-2.0)    # (-3 + 1) / 1: below it
    assert V.lyapunov_violation(-6.0, -4.0) == pytest.approx(-0.5)    # (-6 + 4) / 4
    # a zero bound (s = 0): any positive Vdot is a violation of enormous relative size
    assert V.lyapunov_violation(1e-20, 0.0) > 1e200


def test_decrease_verdict_disagrees_only_strictly_above_the_tolerance():
    assert V.decrease_verdict(0.5) == V.DISAGREES and V.decrease_verdict(-0.1) == V.AGREES
    assert V.decrease_verdict(V.TOL_LYAPUNOV) == V.AGREES
    assert V.decrease_verdict(2 * V.TOL_LYAPUNOV) == V.DISAGREES


@pytest.mark.parametrize("direction", [">=", "<", "=", "==", "!=", ""])
def test_only_a_printed_less_or_equal_can_agree(direction):
    assert V.inequality_verdict(direction, -1.0) == V.DISAGREES


def test_a_printed_less_or_equal_agrees_up_to_a_round_off_gap():
    assert V.inequality_verdict("<=", -1.0) == V.AGREES
    assert V.inequality_verdict(_fresh("<="), -1.0) == V.AGREES
    assert V.inequality_verdict("<=", 0.0) == V.AGREES              # equality holds the bound
    assert V.inequality_verdict("<=", 1e-14) == V.AGREES            # round-off, not a sign
    assert V.inequality_verdict("<=", V.TOL_SIGN) == V.AGREES
    assert V.inequality_verdict("<=", 1e-6) == V.DISAGREES


@pytest.mark.parametrize("cited,actual,hyp,want", [
    ("(29)", "(30)", V.AGREES, V.DISAGREES),     # cites an earlier equation
    ("(31)", "(30)", V.AGREES, V.DISAGREES),     # cites a later one
    ("(30)", "(30)", V.DISAGREES, V.DISAGREES),  # right equation, insufficient hypothesis
    ("(30)", "(30)", V.NOT_CHECKABLE, V.DISAGREES),
    ("(30)", "(30)", "Agrees", V.DISAGREES),     # only the exact status counts
    ("(30)", "(30)", "", V.DISAGREES),
    ("(30)", "(30)", V.AGREES, V.AGREES),
])
def test_a_theorem_agrees_only_with_the_right_citation_and_a_sufficient_hypothesis(cited, actual, hyp, want):
    assert V.citation_verdict(cited, actual, hyp) == want


def test_citation_and_status_are_compared_by_value():
    assert V.citation_verdict(_fresh("(30)"), "(30)", _fresh(V.AGREES)) == V.AGREES


@pytest.mark.parametrize("work,want", [(-1e-6, V.DISAGREES), (-5.0, V.DISAGREES), (0.0, V.AGREES),
                                       (1e-6, V.AGREES), (3.0, V.AGREES)])
def test_passivity_fails_only_on_negative_work(work, want):
    assert V.passivity_verdict(work) == want


# ---------------------------------------------------------------- roles_verdict
# speed_range: (max - min) of a joint's prescribed speed over the largest speed.
def test_roles_hold_when_the_joint_named_cv_turns_at_constant_speed():
    named = {"q1": _fresh("CV motor"), "q2": _fresh("servo")}
    assert V.roles_verdict(named, {"q1": 0.0, "q2": 1.0}) == V.AGREES


def test_roles_fail_when_the_joint_named_cv_varies_its_speed():
    # Sec. 2.1's naming against Sec. 4's motion: q2 "CV" swings, q1 is constant.
    named = {"q1": _fresh("servo"), "q2": _fresh("CV motor")}
    assert V.roles_verdict(named, {"q1": 0.0, "q2": 1.0}) == V.DISAGREES
    assert V.roles_verdict({"q1": _fresh("CV motor")}, {"q1": 2 * V.TOL}) == V.DISAGREES


def test_roles_tolerance_is_inclusive():
    assert V.roles_verdict({"q1": _fresh("CV motor")}, {"q1": V.TOL}) == V.AGREES
    assert V.roles_verdict({"q1": _fresh("CV motor")}, {"q1": 0.5 * V.TOL}, tol=V.TOL) == V.AGREES


def test_roles_without_a_cv_joint_disagree():
    # nothing is named the CV motor, so the naming cannot hold
    assert V.roles_verdict({"q1": _fresh("servo"), "q2": _fresh("servo")}, {"q1": 0.0, "q2": 0.0}) == V.DISAGREES
