"""report.md is computed from the metrics document: roles found from gains and
models (not names), models named from their files, the paper only when the
document says so, eta from the scenario."""

from __future__ import annotations

import copy

import pytest

from hmgen.sim import report

P = [100.0, 200.0]


def _case(controller, model="est", control="sampled", switching=None, gains=None, rms=(1e-3, 1e-3),
          tau=(0.3, 0.4), chat=(4e-5, 4e-5), label=None):
    return {"controller": controller, "model": model, "control": control, "switching": switching,
            "gains": gains, "complete": True, "rms_error": list(rms), "max_error": [2 * x for x in rms],
            "rms_torque": list(tau), "max_torque": [2 * x for x in tau], "chattering": list(chat),
            "label": label or f"{controller} {switching or ''}".strip()}


def _doc(paper=None, notes=None, eta=None, est_file="table2.toml"):
    cases = {
        # names chosen so that nothing can be inferred from them
        "a": _case("computed_torque", gains={"Kp": [50.0, 100.0], "Kv": [10.0, 40.0]}, rms=(0.08, 0.016),
                   label="slow CT"),
        "b": _case("sliding_mode", switching="sgn(s)", gains={"P": P, "Ks": [2.0, 8.0], "phi": 0.0},
                   rms=(1e-4, 4e-4), tau=(2.0, 8.0), chat=(4.0, 16.0), label="switching SMC"),
        "c": _case("sliding_mode", switching="sat(s/phi)", gains={"P": P, "Ks": [2.0, 8.0], "phi": 0.2},
                   rms=(1e-5, 2e-6), label="layered SMC"),
        "d": _case("computed_torque", gains={"Kp": [p * p for p in P], "Kv": [2 * p for p in P]}, rms=(4e-4, 2e-4),
                   label="matched CT"),
    }
    return {
        "scenario": "s.toml", "library_sha256": "0" * 64, "plant": {"model_file": "table1.toml", "mode": 1},
        "discretisation": {"dt": 1e-4, "substeps": 1, "horizon": 1.0, "nsteps": 10000},
        "complete": True, "cases": cases, "mechanism": {"name": "fivebar", "nq": 2, "q": ["q1", "q2"]},
        "parameter_files": {"plant": {"path": "/x/table1.toml", "sha256": "1" * 64},
                            "est": {"path": f"/x/{est_file}", "sha256": "2" * 64}},
        "report": {"paper": paper, "models": notes or {}, "eta": eta},
        "condition_31": {"model": "est", "case": "b", "points": 11, "max_model_error_torque": [0.5, 0.5],
                         "Ks": [2.0, 8.0], "Ks_minus_max_model_error": [1.5, 7.5],
                         **({"eta": eta} if eta is not None else {})},
    }


def test_three_way_comparison_picks_cases_by_gains_and_compares_joint_by_joint():
    text = report.render(_doc())
    assert "## A like-for-like comparison" in text
    block = text[text.index("## A like-for-like"):]
    rows = [line for line in block.splitlines() if line.startswith("| ") and "`" in line]
    assert [r.split("(`")[1].split("`")[0] for r in rows[:3]] == ["d", "b", "c"]
    # sgn: 1e-4 vs 4e-4 on q1 (4x smaller), 4e-4 vs 2e-4 on q2 (2x larger)
    assert "4x smaller on q1, 2x larger on q2" in text
    assert "tracks better than matched computed torque on q1 but worse on q2" in text
    # gains decomposition: 0.08/4e-4 = 200 and 0.016/2e-4 = 80 from the gains; 4 and 0.5 from the term
    assert "200 / 80 come from the faster error dynamics alone" in text
    assert "4 / 0.5 from the sliding-mode term" in text


def test_no_three_way_section_without_a_matched_case():
    doc = _doc()
    doc["cases"]["d"]["gains"]["Kv"] = [200.0, 401.0]  # Kv != 2 P on joint 2
    text = report.render(doc)
    assert "like-for-like" not in text and "matched computed torque" not in text


def test_paper_sentences_only_when_the_document_says_it_is_the_paper():
    plain = report.render(_doc())
    assert "Yu" not in plain and "Figs." not in plain and "paper" not in plain.lower()
    paper = report.render(_doc(paper="yu2006"))
    assert "Yu (2006)" in paper and "Figs. 4-5" in paper


def test_models_are_named_from_their_files_and_notes():
    text = report.render(_doc(est_file="heavy.toml"))
    assert "the `est` model (heavy.toml)" in text and "Table 2" not in text
    text = report.render(_doc(notes={"est": "Table 2"}))
    assert "the `est` model (table2.toml, Table 2)" in text


@pytest.mark.parametrize("eta,words", [
    ([0.4, 0.4], "with room for eta = (0.4, 0.4) N m"),
    ([2.0, 0.4], "only partly"),   # margin 1.5 < eta 2 on joint 1
    (None, "gives no eta"),
])
def test_eta_comes_from_the_scenario(eta, words):
    text = report.render(_doc(eta=eta))
    assert words in text, text
    assert "eta = 0.4" not in text.replace("eta = (0.4", "")


def test_render_does_not_depend_on_case_order():
    doc = _doc(paper="yu2006")
    rev = copy.deepcopy(doc)
    rev["cases"] = dict(reversed(list(doc["cases"].items())))
    a, b = report.render(doc), report.render(rev)
    cut = lambda t: t[t.index("## A like-for-like"):]  # noqa: E731 - the main table follows case order
    assert cut(a) == cut(b)
