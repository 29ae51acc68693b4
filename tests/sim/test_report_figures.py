"""The figures report.md derives from the metrics document, against closed forms.

A synthetic document whose errors, torques and gains are chosen so that every
ratio, "x times" statement and the decomposition of the headline factor has a
round answer worked out by hand (in the comments); the test then reads that
answer back out of the rendered text. These are the scoped tests `make mutate`
runs against every mutant of sim/report.py.
"""

from __future__ import annotations

import copy
import re

import pytest

from hmgen.sim import report

P = [10.0, 20.0]
KS = [2.0, 8.0]
PHI = 0.3


def _fresh(s):
    # An equal string that is not the same object, as every string of a document read from JSON is.
    return None if s is None else "".join(list(s))


def _case(controller, gains, rms, tau, chat, switching=None, control="sampled", model="est", label="x"):
    return {"controller": _fresh(controller), "model": _fresh(model), "control": _fresh(control),
            "switching": _fresh(switching), "gains": gains,
            "complete": True, "rms_error": list(rms), "max_error": [3 * x for x in rms], "rms_torque": list(tau),
            "max_torque": [2 * x for x in tau], "chattering": list(chat), "label": label}


def _doc(paper="yu2006"):
    cases = {
        # reference computed torque (the paper's gains): s^2 + 5 s + 6 = (s + 2)(s + 3), s^2 + 10 s + 9 = (s + 1)(s + 9)
        "r": _case("computed_torque", {"Kp": [6.0, 9.0], "Kv": [5.0, 10.0]}, rms=(0.6, 0.09), tau=(0.4, 0.2),
                   chat=(3.3e-5, 4e-5), label="ref CT"),
        "s": _case("sliding_mode", {"P": P, "Ks": KS, "phi": 0.0}, rms=(0.001, 0.0018), tau=(2.2, 1.5),
                   chat=(2.5e-4, 30.0), switching="sgn(s)", label="sgn SMC"),
        "l": _case("sliding_mode", {"P": P, "Ks": KS, "phi": PHI}, rms=(0.0001, 0.00009), tau=(0.5, 0.3),
                   chat=(3e-4, 2e-4), switching="sat(s/phi)", label="layer SMC"),
        # matched: Kp = P^2, Kv = 2 P
        "m": _case("computed_torque", {"Kp": [100.0, 400.0], "Kv": [20.0, 40.0]}, rms=(0.003, 0.0009),
                   tau=(0.5, 0.25), chat=(1e-4, 2e-4), label="matched CT"),
    }
    return {
        "scenario": "s.toml", "library_sha256": "0" * 64, "plant": {"mode": 1},
        "discretisation": {"dt": 1e-3, "substeps": 2, "horizon": 2.0, "nsteps": 2000},
        "complete": True, "cases": cases, "mechanism": {"name": "fivebar", "nq": 2, "q": ["q1", "q2"]},
        "parameter_files": {"plant": {"path": "/x/t1.toml", "sha256": "1" * 64},
                            "est": {"path": "/x/t2.toml", "sha256": "2" * 64}},
        "report": {"paper": paper, "models": {}},
        "condition_31": {"model": "est", "case": "s", "points": 7, "max_model_error_torque": [0.5, 0.3], "Ks": KS,
                         "Ks_minus_max_model_error": [1.5, 7.7], "eta": [0.4, 0.4]},
    }


def _para(text: str, head: str) -> str:
    """The paragraph that starts with the bold ``head``."""
    i = text.index(f"**{head}")
    j = text.find("\n\n", i)
    return text[i:] if j < 0 else text[i:j]


def _numbers(s: str) -> list[float]:
    return [float(x) for x in re.findall(r"[-+]?\d+(?:\.\d*)?(?:e[-+]?\d+)?", s)]


# ------------------------------------------------------------------ like-for-like ratios
def test_sgn_errors_are_compared_joint_by_joint_as_ratios_of_the_larger_to_the_smaller():
    p = _para(report.render(_doc()), "sgn(s) against matched")
    # q1: 0.003 / 0.001 = 3 (smaller); q2: 0.0018 / 0.0009 = 2 (larger)
    assert "errors are 3x smaller on q1, 2x larger on q2," in p


def test_torque_and_chattering_are_stated_as_times_those_of_matched_computed_torque():
    p = _para(report.render(_doc()), "sgn(s) against matched")
    # rms torque 2.2 / 0.5 = 4.4, 1.5 / 0.25 = 6; chattering 2.5e-4 / 1e-4 = 2.5, 30 / 2e-4 = 1.5e5
    assert "for 4.40 / 6.00 times the rms torque" in p
    assert "2.50 / 1.5e+05 times the chattering" in p


def test_a_chattering_free_reference_gives_an_infinite_factor():
    doc = _doc()
    doc["cases"]["m"]["chattering"] = [0.0, 2e-4]
    p = _para(report.render(doc), "sgn(s) against matched")
    assert "inf / 1.5e+05 times the chattering" in p


def test_boundary_layer_ratios_and_in_layer_gain():
    p = _para(report.render(_doc()), "sat(s/phi) against matched")
    # errors 0.003 / 1e-4 = 30, 9e-4 / 9e-5 = 10; torque 0.5 / 0.5 = 1, 0.3 / 0.25 = 1.2;
    # chattering 3e-4 / 1e-4 = 3, 2e-4 / 2e-4 = 1; Ks / phi = 2 / 0.3 = 6.667, 8 / 0.3 = 26.67
    assert "phi = 0.3 rad/s the errors are 30x smaller on q1, 10x smaller on q2," in p
    assert "for 1.00 / 1.20 times the rms torque and 3.00 / 1.00 times the chattering" in p
    assert "Ks/phi = (6.66667, 26.6667) N m s/rad" in p


@pytest.mark.parametrize("e_smc,words", [
    ((0.003, 0.0009), "equal on q1, equal on q2"),
    ((0.0015, 0.0045), "2x smaller on q1, 5x larger on q2"),
    ((0.012, 0.0003), "4x larger on q1, 3x smaller on q2"),
])
def test_comparison_words_follow_which_error_is_larger(e_smc, words):
    doc = _doc()
    doc["cases"]["s"]["rms_error"] = list(e_smc)
    assert f"errors are {words}," in report.render(doc)


def test_an_exact_zero_error_is_infinitely_smaller():
    doc = _doc()
    doc["cases"]["l"]["rms_error"] = [0.0, 0.00009]
    assert "errors are infx smaller on q1, 10x smaller on q2" in report.render(doc)


# ------------------------------------------------------------------ the headline factor
def test_the_headline_factor_splits_into_gains_times_switching_term():
    p = _para(report.render(_doc()), "Where the headline factor")
    # total 0.6 / 0.001 = 600, 0.09 / 0.0018 = 50; gains 0.6 / 0.003 = 200, 0.09 / 0.0009 = 100;
    # term 0.003 / 0.001 = 3, 0.0009 / 0.0018 = 0.5; and 200 * 3 = 600, 100 * 0.5 = 50
    assert "Its rms errors are 600 / 90 mrad, 600 / 50 times those of sgn(s) sliding mode." in p
    assert "200 / 100 come from the faster error dynamics alone" in p
    assert "and 3 / 0.5 from the sliding-mode term" in p
    total = _numbers(p.split("mrad, ")[1].split(" times")[0])
    gains = _numbers(p.split("Of these factors, ")[1].split(" come")[0])
    term = _numbers(p.split("alone (matched computed torque) and ")[1].split(" from")[0])
    assert [g * t for g, t in zip(gains, term)] == pytest.approx(total)


def test_the_reference_poles_are_the_slowest_roots_of_its_error_dynamics():
    p = _para(report.render(_doc()), "Where the headline factor")
    # (s + 2)(s + 3) -> 2; (s + 1)(s + 9) -> 1
    assert "Kp = (6, 9), Kv = (5, 10) (ref CT, `r`), whose slowest error pole decays at (2, 1) 1/s" in p
    assert "against the surface's (10, 20) 1/s" in p


def test_complex_poles_decay_at_their_real_part():
    doc = _doc()
    # s^2 + 2 s + 5 = (s + 1)^2 + 4: decay 1; s^2 + 6 s + 25 = (s + 3)^2 + 16: decay 3
    doc["cases"]["r"]["gains"] = {"Kp": [5.0, 25.0], "Kv": [2.0, 6.0]}
    assert "slowest error pole decays at (1, 3) 1/s" in report.render(doc)


def test_without_the_paper_the_headline_names_the_scenario():
    text = report.render(_doc(paper=None))
    assert "**Where the headline factor comes from.** The scenario also compares" in text
    assert "Figs. 4-5" not in text and "## More on the sliding-mode law" in text


# ------------------------------------------------------------------ the conclusion
def test_conclusion_when_the_gains_dominate_on_every_joint():
    p = _para(report.render(_doc()), "What this changes")
    # sgn better on q1 (0.001 < 0.003), worse on q2; rms torque of sgn over the layer: 2.2 / 0.5 = 4.4, 1.5 / 0.3 = 5
    assert "sgn(s) sliding mode tracks better than matched computed torque on q1 but worse on q2" in p
    assert "(rms torque 4.4 / 5 times that of the boundary-layer law)" in p
    assert "the boundary-layer law beats matched computed torque on every coordinate" in p
    # gains 200 > term 3 and 100 > 0.5
    assert "rests mostly on the sliding-mode controller's faster error dynamics" in p
    assert "the stiffer in-layer feedback of the saturated law" in p


def test_conclusion_when_the_switching_term_factor_is_larger_somewhere():
    doc = _doc()
    doc["cases"]["s"]["rms_error"] = [0.00001, 0.0018]   # term on q1: 0.003 / 1e-5 = 300 > gains 200
    p = _para(report.render(doc), "What this changes")
    assert "holds even with the gains matched" in p


def test_conclusion_when_a_tie_of_gains_and_term_counts_against_the_gains():
    doc = _doc()
    # gains on q1 0.6 / 0.003 = 200; term 0.003 / 1.5e-5 = 200: not larger, so not "mostly the gains"
    doc["cases"]["s"]["rms_error"] = [1.5e-5, 0.0018]
    doc["cases"]["r"]["rms_error"] = [0.6, 0.09]
    p = _para(report.render(doc), "What this changes")
    assert "holds even with the gains matched" in p


@pytest.mark.parametrize("e_smc,words", [
    ((0.001, 0.0003), "still tracks better than matched computed torque on every coordinate"),
    ((0.003, 0.0009), "tracks worse than matched computed torque on every coordinate"),   # equal is not better
    ((0.004, 0.0003), "tracks better than matched computed torque on q2 but worse on q1"),
])
def test_conclusion_says_on_which_joints_sgn_tracks_better(e_smc, words):
    doc = _doc()
    doc["cases"]["s"]["rms_error"] = list(e_smc)
    assert f"sgn(s) sliding mode {words}" in _para(report.render(doc), "What this changes")


def test_a_boundary_layer_law_that_ties_on_one_joint_does_not_beat():
    doc = _doc()
    doc["cases"]["l"]["rms_error"] = [0.0001, 0.0009]   # equal to matched on q2
    p = _para(report.render(doc), "What this changes")
    assert "the boundary-layer law does not beat matched computed torque" in p
    assert "in-layer feedback" not in p


def test_a_boundary_layer_law_worse_on_one_joint_does_not_beat():
    doc = _doc()
    doc["cases"]["l"]["rms_error"] = [0.004, 0.00009]   # worse than matched (0.003) on q1
    assert "the boundary-layer law does not beat matched computed torque" in _para(report.render(doc),
                                                                                   "What this changes")


def test_without_a_boundary_layer_case_the_conclusion_omits_it():
    doc = _doc()
    del doc["cases"]["l"]
    text = report.render(doc)
    assert "sat(s/phi) against matched" not in text
    p = _para(text, "What this changes")
    assert "boundary-layer" not in p and "while it switches the full Ks every sample." in p


# ------------------------------------------------------------------ which case plays which part
def test_matching_tolerates_round_off_but_not_a_real_difference():
    smc = {"gains": {"P": [0.1, 0.3]}}
    assert report.matched_to({"gains": {"Kp": [0.01, 0.09], "Kv": [0.2, 0.6]}}, smc)   # 0.1**2 != 0.01 exactly
    assert not report.matched_to({"gains": {"Kp": [0.01 * (1 + 1e-9), 0.09], "Kv": [0.2, 0.6]}}, smc)
    assert not report.matched_to({"gains": {"Kp": [0.01, 0.09], "Kv": [0.2, 0.6 * (1 - 1e-9)]}}, smc)
    assert not report.matched_to({"gains": {"Kp": [0.01], "Kv": [0.2]}}, smc)             # shorter
    # shorter, though it would broadcast against equal gains
    assert not report.matched_to({"gains": {"Kp": [0.01], "Kv": [0.2]}}, {"gains": {"P": [0.1, 0.1]}})
    assert not report.matched_to({"gains": {"Kp": [0.01, 0.09, 1.0], "Kv": [0.2, 0.6, 2.0]}}, smc)   # longer
    assert not report.matched_to({"gains": {"Kp": None, "Kv": [0.2, 0.6]}}, smc)


def test_an_incomplete_case_plays_no_part():
    doc = _doc()
    doc["cases"]["m"]["complete"] = False
    text = report.render(doc)
    assert "like-for-like" not in text
    doc = _doc()
    doc["cases"]["s"]["complete"] = False
    doc["complete"] = False
    text = report.render(doc)
    assert "like-for-like" not in text and "Cost of the switching term" not in text
    assert "**Some cases stopped early**" in text


def test_a_case_on_another_model_or_sampling_plays_no_part():
    for key, value in (("model", "other"), ("control", "continuous")):
        doc = _doc()
        doc["cases"]["m"][key] = value
        assert "like-for-like" not in report.render(doc), key


def test_without_a_reference_case_there_is_no_headline_decomposition():
    doc = _doc()
    del doc["cases"]["r"]
    text = report.render(doc)
    assert "like-for-like" in text and "Where the headline factor" not in text
    assert "Cost of the switching term" not in text
    assert "The conclusion of Yu (2006)" not in text


# ------------------------------------------------------------------ cost of switching, condition (31)
def test_cost_of_switching_states_the_torque_rise_and_the_sample_period():
    p = _para(report.render(_doc()), "Cost of the switching term")
    # rise 2.2 / 0.4 = 5.5, 1.5 / 0.2 = 7.5; peak 2 x rms; chattering of CT at two digits
    assert "Ks = (2, 8) N m" in p
    assert "rms torque rises from 0.4 / 0.2 N m (ref CT) to 2.2 / 1.5 N m (x5.5 / 7.5)" in p
    assert "peak torque to 4.4 / 3 N m" in p
    assert ("the torque changes by 0.00025 / 30 N m per 0.001 s sample on average "
            "(computed torque: 3.3e-05 / 4e-05)") in p


def test_ks_is_stated_as_times_the_uncertainty_it_dominates():
    p = _para(report.render(_doc()), "Is Ks large enough?")
    # 2 / 0.5 = 4, 8 / 0.3 = 26.67; margins 1.5 and 7.7 are both >= eta 0.4
    assert "peaks at 0.5 / 0.3 N m (7 points)" in p and "a margin of 1.5 / 7.7 N m" in p
    assert "with room for eta = (0.4, 0.4) N m: Ks is 4 / 26.7 times the uncertainty" in p


def test_an_exact_model_leaves_infinitely_many_times():
    doc = _doc()
    doc["condition_31"]["max_model_error_torque"] = [0.0, 0.3]
    doc["condition_31"]["Ks_minus_max_model_error"] = [2.0, 7.7]
    assert "Ks is infinitely many / 26.7 times" in report.render(doc)


@pytest.mark.parametrize("eta,covered", [([1.5, 0.4], True), ([1.5 + 1e-9, 0.4], False), ([0.4, 7.7], True),
                                         ([0.4, 8.0], False)])
def test_the_margin_must_reach_eta_on_every_joint(eta, covered):
    doc = _doc()
    doc["condition_31"]["eta"] = eta
    p = _para(report.render(doc), "Is Ks large enough?")
    assert ("with room for eta" in p) is covered and ("only partly" in p) is (not covered)


@pytest.mark.parametrize("margin,words", [([1.5, 7.7], "the gains cover"), ([0.0, 7.7], "the gains cover"),
                                          ([-0.1, 7.7], "the gains do not cover")])
def test_without_eta_only_the_sign_of_the_margin_is_judged(margin, words):
    doc = _doc()
    del doc["condition_31"]["eta"]
    doc["condition_31"]["Ks_minus_max_model_error"] = margin
    p = _para(report.render(doc), "Is Ks large enough?")
    assert f"so {words} the model's error; the scenario gives no eta" in p


def test_no_condition_31_paragraph_when_its_case_stopped():
    doc = _doc()
    doc["cases"]["s"]["complete"] = False
    assert "Is Ks large enough?" not in report.render(doc)


# ------------------------------------------------------------------ boundary-layer sweep
def _sweep_doc():
    doc = _doc()
    row = lambda phi, done=True: {"phi": phi, "rms_error": [1e-4, 2e-4], "max_error": [3e-4, 4e-4],  # noqa: E731
                                  "rms_torque": [2.0, 8.0], "chattering": [4.0, 16.0], "complete": done}
    doc["phi_sweep"] = [row(0.0), row(0.05), row(0.2, done=False)]
    doc["study"] = {"model": "est"}
    return doc


def test_the_sweep_states_the_discrete_stability_limit_of_the_in_layer_gain():
    # In the layer tau_s = -(Ks/phi) s and ds ~ -D^-1 tau_s: s[k+1] = (1 - dt Ks D^-1 / phi) s[k],
    # stable (|.| < 1) only for dt Ks D^-1 / phi < 2, i.e. phi above dt Ks D^-1 / 2.
    p = _para(report.render(_sweep_doc()), "Boundary-layer sweep")
    assert "dt Ks_i (D^-1)_ii / phi < 2" in p
    assert "(sampled sliding mode, the `est` model (t2.toml), whole horizon)" in p


def test_the_sweep_table_marks_sgn_and_incomplete_rows():
    text = report.render(_sweep_doc())
    rows = [ln for ln in text[text.index("| phi [rad/s]"):].splitlines() if ln.startswith("| ")][1:4]
    assert rows[0] == "| 0 (sgn) | 0.1 / 0.2 | 0.3 / 0.4 | 2 / 8 | 4 / 16 | yes |"
    assert rows[1].startswith("| 0.05 | ") and rows[1].endswith("| yes |")
    assert rows[2].startswith("| 0.2 | ") and rows[2].endswith("| **no** |")


def test_no_sweep_paragraph_without_a_sweep():
    assert "Boundary-layer sweep" not in report.render(_doc())


# ------------------------------------------------------------------ formatting of the main table
def test_main_table_rows_in_milliradians_and_newton_metres():
    text = report.render(_doc())
    row = next(ln for ln in text.splitlines() if ln.startswith("| ref CT | `r` |"))
    # rms e 0.6 / 0.09 rad = 600 / 90 mrad, max e 3x, torques 0.4 / 0.2 and 2x, chattering 3.3e-05 / 4e-05
    assert row == ("| ref CT | `r` | computed_torque | est | sampled | - | 600 / 90 | 1800 / 270 | 0.4 / 0.2 | "
                   "0.8 / 0.4 | 3.3e-05 / 4e-05 | yes |")


def test_an_incomplete_row_says_where_it_stopped():
    doc = _doc()
    doc["cases"]["r"]["complete"] = False
    doc["cases"]["r"]["stopped_at"] = 0.25
    assert "| **no** (stopped at 0.25 s) |" in report.render(doc)


def test_the_discretisation_line_reads_the_document():
    text = report.render(_doc())
    assert ("controller sampled every dt = 0.001 s" in text and "2 step(s) per period; horizon 2 s (2000 periods)"
            in text and "Pairs are per coordinate (q1 / q2)." in text)


def test_the_order_of_the_cases_does_not_change_the_comparison():
    doc = _doc()
    rev = copy.deepcopy(doc)
    rev["cases"] = dict(reversed(list(doc["cases"].items())))
    a, b = report.render(doc), report.render(rev)
    cut = lambda t: t[t.index("## A like-for-like"):]  # noqa: E731 - the main table follows case order
    assert cut(a) == cut(b)


def test_a_gains_factor_just_above_the_term_factor_still_counts_as_the_gains():
    doc = _doc()
    # q1: gains 0.0075 / 0.003 = 2.5 > term 0.003 / 0.0015 = 2; q2: gains 100 > term 0.5
    doc["cases"]["r"]["rms_error"] = [0.0075, 0.09]
    doc["cases"]["s"]["rms_error"] = [0.0015, 0.0018]
    p = _para(report.render(doc), "What this changes")
    assert "rests mostly on the sliding-mode controller's faster error dynamics" in p


def test_the_comparison_table_gives_phi_only_for_the_boundary_layer_law():
    text = report.render(_doc())
    block = text[text.index("## A like-for-like"):]
    rows = {r.split("(`")[1].split("`")[0]: r for r in block.splitlines() if r.startswith("| ") and "(`" in r}
    assert rows["m"].startswith("| matched CT (`m`) | Kp = (100, 400), Kv = (20, 40) | 3 / 0.9 | 9 / 2.7 |")
    assert rows["s"].startswith("| sgn SMC (`s`) | P = (10, 20), Ks = (2, 8) | 1 / 1.8 |")
    assert rows["l"].startswith("| layer SMC (`l`) | P = (10, 20), Ks = (2, 8), phi = 0.3 | 0.1 / 0.09 |")


def test_continuous_computed_torque_is_not_the_reference_of_the_sampled_law():
    doc = _doc()
    cont = _case("computed_torque", {"Kp": [1.0, 1.0], "Kv": [2.0, 2.0]}, rms=(1.0, 1.0), tau=(9.0, 9.0),
                 chat=(1.0, 1.0), control="continuous", label="continuous CT")
    doc["cases"] = {"c": cont, **doc["cases"]}
    text = report.render(doc)
    assert "continuous CT" not in text[text.index("## A like-for-like"):]
    assert "rms torque rises from 0.4 / 0.2 N m (ref CT)" in text


@pytest.mark.parametrize("model", ["aa", "zz"])   # sorting before and after "est"
def test_computed_torque_on_another_model_is_not_the_reference(model):
    doc = _doc()
    other = _case("computed_torque", {"Kp": [1.0, 1.0], "Kv": [2.0, 2.0]}, rms=(1.0, 1.0), tau=(9.0, 9.0),
                  chat=(1.0, 1.0), model=model, label="other-model CT")
    doc["cases"] = {"o": other, **doc["cases"]}   # first, so only its model can rule it out
    text = report.render(doc)
    assert "other-model CT" not in text[text.index("## A like-for-like"):]
    assert "rms torque rises from 0.4 / 0.2 N m (ref CT)" in text


@pytest.mark.parametrize("ratio,words", [(99999.5, "1.00e+05"), (1e5, "1e+05"), (40000.0, "4.00e+04")])
def test_a_ratio_keeps_three_significant_digits_up_to_a_hundred_thousand(ratio, words):
    doc = _doc()
    doc["cases"]["m"]["chattering"] = [1.0, 2e-4]
    doc["cases"]["s"]["chattering"] = [ratio, 30.0]   # ratio / 1 on q1, 30 / 2e-4 = 1.5e5 on q2
    p = _para(report.render(doc), "sgn(s) against matched")
    assert f"{words} / 1.5e+05 times the chattering" in p


def test_condition_31_of_a_case_not_in_the_document_is_still_stated():
    doc = _doc()
    doc["condition_31"]["case"] = "gone"
    assert "Is Ks large enough?" in report.render(doc)
    del doc["condition_31"]["case"]
    assert "Is Ks large enough?" in report.render(doc)


def test_a_term_factor_just_above_the_gains_factor_counts_against_the_gains():
    doc = _doc()
    # q1: gains 0.0075 / 0.003 = 2.5 < term 0.003 / 0.00111... = 2.7
    doc["cases"]["r"]["rms_error"] = [0.0075, 0.09]
    doc["cases"]["s"]["rms_error"] = [0.003 / 2.7, 0.0018]
    assert "holds even with the gains matched" in _para(report.render(doc), "What this changes")


def test_equal_errors_held_in_distinct_objects_compare_equal():
    doc = _doc()
    # the same values, parsed anew (as from JSON): equal, not identical
    doc["cases"]["s"]["rms_error"] = [float(repr(x)) for x in doc["cases"]["m"]["rms_error"]]
    assert "errors are equal on q1, equal on q2," in report.render(doc)
