"""The paper cross-check report (docs/paper_crosscheck.json) is complete, honest and current.

* every item the errata must cover has exactly one entry;
* every counterexample, re-evaluated from the transcription and the derived model (and, where the
  correct value is a library output, the compiled C library), shows what the report says;
* the statuses recomputed from ``crosscheck/paper.py`` (fast sampling) equal the committed ones,
  so a transcription silently "fixed" to match the model fails here;
* the verdict logic can fail: closed-form cases for the pure functions of ``crosscheck.verdict``,
  and transcriptions deliberately perturbed (or corrected) flip the verdict of the real checks.
"""

from __future__ import annotations

import ast
import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from hmgen.crosscheck import verdict as V

REPO = Path(__file__).resolve().parents[2]
REPORT = REPO / "docs" / "paper_crosscheck.json"

REQUIRED_IDS = ([f"({i})" for i in range(1, 32)] + ["(A1)", "(A2)"] + [
    "loop-velocity-x", "loop-velocity-y", "singularity-remark", "mass-centre-velocities", "A-matrices", "dy-list",
    "kinetic-energy-matrix-form", "Ddot", "Adot12", "Adot-s", "Adot-c", "Adot-s34", "Adot-c34", "Adot34",
    "Ddot-dq", "dK-dQ", "procedure"] + [f"property-{c}" for c in "abcdef"] + ["theorem-1", "proof-theorem-1",
                                                                            "motor-roles"])


@pytest.fixture(scope="module")
def report():
    return json.loads(REPORT.read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def items(report):
    return {it["id"]: it for it in report["items"]}


@pytest.fixture(scope="module")
def ctx():
    from hmgen.crosscheck import context

    return context.build(context.FAST)


@pytest.fixture(scope="module")
def recomputed(ctx):
    from hmgen.crosscheck import compare

    return {r["id"]: r for r in compare.run(ctx)}


# ------------------------------------------------------------ the committed report
def test_every_required_id_has_exactly_one_entry(report):
    ids = [it["id"] for it in report["items"]]
    assert len(ids) == len(set(ids)), "duplicate ids"
    assert sorted(ids) == sorted(REQUIRED_IDS)


def test_statuses_are_known_and_explained(items):
    for id_, it in items.items():
        assert it["status"] in V.STATUSES, id_
        assert it.get("finding"), f"{id_}: no finding"
        assert it.get("compared"), f"{id_}: does not say what was compared"
        if it["status"] == V.NOT_CHECKABLE:
            assert it.get("why") or it.get("condition"), f"{id_}: not-checkable without a reason"
        if it["status"] == V.DISAGREES:
            assert it.get("counterexample"), f"{id_}: disagrees without a counterexample"
            assert it.get("corrected"), f"{id_}: disagrees without a corrected form"


def test_counts_match_items(report):
    counts = {}
    for it in report["items"]:
        counts[it["status"]] = counts.get(it["status"], 0) + 1
    assert counts == report["counts"]


def test_statuses_recomputed_from_transcriptions_equal_the_report(report, items, recomputed):
    got = {id_: r["status"] for id_, r in recomputed.items()}
    want = {id_: it["status"] for id_, it in items.items()}
    assert got == want
    counts = {}
    for s in got.values():
        counts[s] = counts.get(s, 0) + 1
    assert counts == report["counts"]


def _close(a, b, rtol=1e-5, atol=1e-9):
    return abs(float(a) - float(b)) <= atol + rtol * abs(float(b))


def test_every_counterexample_reproduces(ctx, items):
    from hmgen.crosscheck import compare

    for id_, it in items.items():
        if it["status"] != V.DISAGREES:
            continue
        cex = it["counterexample"]
        if id_ == "singularity-remark":
            det, resid = compare.recheck(ctx, id_, cex)
            q = cex["state"]["q1234"]
            assert abs(det) < 1e-12 and resid < 1e-12 and not math.isclose(q[2], q[3])
            continue
        if id_ == "property-e":
            work, dH = compare.recheck(ctx, id_, cex)
            assert work < 0 and _close(work, cex["correct"], rtol=1e-4) and _close(work, dH, rtol=1e-4)
            continue
        if id_ in ("(31)", "theorem-1", "proof-theorem-1"):
            Vd, bound = compare.recheck(ctx, id_, cex)
            assert _close(Vd, cex["Vdot"]) and _close(bound, cex["-sum eta|s|"])
            assert (Vd > bound) if id_ != "proof-theorem-1" else (Vd < bound), id_
            continue
        printed, correct = compare.recheck(ctx, id_, cex)
        if cex.get("component") is None:            # a shape mismatch
            assert printed == cex["printed_shape"] and correct == cex["correct_shape"] and printed != correct
            continue
        assert _close(printed, cex["printed"]), (id_, printed, cex["printed"])
        assert _close(correct, cex["correct"]), (id_, correct, cex["correct"])
        assert not _close(printed, correct, rtol=1e-6), (id_, printed, correct)


# id -> (library call, how to pick the reported component from its output)
LIBRARY = {
    "(7)": lambda fb, s: fb.dependent_angles(s["p"], s["mode"], s["q"])[0],
    "(8)": lambda fb, s: fb.dependent_angles(s["p"], s["mode"], s["q"])[1],
    "(21)": lambda fb, s: fb.energy(s["p"], s["mode"], s["q"], s["dq"])[0],
    "(22)": lambda fb, s: fb.energy(s["p"], s["mode"], s["q"], s["dq"])[0],
    "(24)": lambda fb, s: fb.mass_matrix(s["p"], s["mode"], s["q"]),
    "Ddot": lambda fb, s: fb.mass_matrix_dot(s["p"], s["mode"], s["q"], s["dq"]),
    "(26)": lambda fb, s: fb.coriolis_matrix(s["p"], s["mode"], s["q"], s["dq"]),
    "procedure": lambda fb, s: fb.inverse_dynamics(s["p"], s["mode"], s["q"], s["dq"], s["ddq"]),
}


def test_counterexample_correct_values_match_the_c_library(items, fb):
    for id_, get in LIBRARY.items():
        cex = items[id_]["counterexample"]
        s = {k: (np.array(v, dtype=float) if isinstance(v, list) else v) for k, v in cex["state"].items()}
        val = np.atleast_1d(np.asarray(get(fb, s), dtype=float))
        comp = tuple(cex["component"]) if val.ndim > 1 else (cex["component"][0] if val.size > 1 else 0,)
        if val.ndim == 1 and val.size == 1:
            comp = (0,)
        got = val[comp]
        if id_ in ("(7)", "(8)"):
            got = (got - cex["correct"] + math.pi) % (2 * math.pi) - math.pi + cex["correct"]
        assert _close(got, cex["correct"]), (id_, got, cex["correct"])


def test_passivity_counterexample_with_the_c_library(ctx, items, fb):
    from hmgen.crosscheck import compare

    work, dH = compare.recheck(ctx, "property-e", items["property-e"]["counterexample"], fb=fb)
    assert work < 0 and _close(work, dH, rtol=1e-4)


# ------------------------------------------------------------ the verdict functions, closed-form cases
def test_discrepancy_is_relative_to_the_largest_correct_entry():
    e, i = V.discrepancy([1.0, 2.5], [1.0, 2.0])
    assert e == pytest.approx(0.25) and i == 1
    e, i = V.discrepancy([1.0, 2.5], [1.0, 2.0], scale=10.0)
    assert e == pytest.approx(0.05)


def test_discrepancy_of_angles_is_taken_mod_two_pi():
    assert V.discrepancy(0.3 + 2 * math.pi, 0.3, scale=1.0, angle=True)[0] < 1e-12
    assert V.discrepancy(0.3 + math.pi, 0.3, scale=1.0, angle=True)[0] == pytest.approx(math.pi)
    assert V.discrepancy(0.3 + 2 * math.pi, 0.3, scale=1.0)[0] == pytest.approx(2 * math.pi)


def test_discrepancy_of_a_shape_mismatch_or_a_nan_is_infinite():
    assert V.discrepancy(np.zeros((2, 2)), np.zeros(2)) == (math.inf, None)
    assert V.discrepancy([0.0, math.nan], [0.0, 1.0]) == (math.inf, 1)


def test_numeric_verdict_disagrees_only_above_the_tolerance():
    assert V.numeric_verdict(V.TOL, V.TOL) == V.AGREES
    assert V.numeric_verdict(V.TOL * 1.01, V.TOL) == V.DISAGREES
    assert V.numeric_verdict(math.inf, V.TOL) == V.DISAGREES


def test_aggregate_takes_the_first_wrong_state_and_prefers_the_named_part():
    errors = [[(0.0, 0), (1e-13, 0)],          # state 0: right
              [(1e-3, 1), (5e-2, 0)],          # state 1: both parts wrong, "b" worse
              [(1.0, 0), (0.0, 0)]]            # state 2: worst overall, but not the first
    labels = ["Table 1", "Table 2", "Table 2"]
    names = [["a", "b"]] * 3
    agg = V.aggregate(errors, labels, names, tol=1e-9)
    assert agg["status"] == V.DISAGREES and agg["worst"] == 1.0
    assert agg["by_set"] == {"Table 1": 1e-13, "Table 2": 1.0}
    assert agg["by_part"] == {"a": 1.0, "b": 5e-2}
    assert agg["counterexample"] == (1, 1, 0)
    assert V.aggregate(errors, labels, names, tol=1e-9, preferred="a")["counterexample"] == (1, 0, 1)
    assert V.aggregate(errors[:1], labels[:1], names[:1], tol=1e-9)["counterexample"] is None


def test_lyapunov_verdicts():
    assert V.lyapunov_violation(-1.0, -2.0) == pytest.approx(0.5)    # Vdot above the bound: violated
    assert V.decrease_verdict(0.5) == V.DISAGREES and V.decrease_verdict(-0.1) == V.AGREES
    assert V.inequality_verdict(">=", -1.0) == V.DISAGREES
    assert V.inequality_verdict("<=", -1.0) == V.AGREES and V.inequality_verdict("<=", 1e-6) == V.DISAGREES
    assert V.citation_verdict("(29)", "(30)", V.AGREES) == V.DISAGREES
    assert V.citation_verdict("(30)", "(30)", V.DISAGREES) == V.DISAGREES
    assert V.citation_verdict("(30)", "(30)", V.AGREES) == V.AGREES
    assert V.passivity_verdict(-1e-6) == V.DISAGREES and V.passivity_verdict(0.0) == V.AGREES


def test_the_mass_matrix_given_to_inertia_bounds_is_the_models_and_refuses_open_loops(ctx):
    from hmgen.crosscheck.inertia import NotAssembled, mass_matrix_of

    p = ctx.tables["Table 1"]
    D = mass_matrix_of(ctx, p)(1, np.array([0.4, 0.3]))
    np.testing.assert_allclose(D, ctx.state(p, 1, (0.4, 0.3)).t["D"], rtol=1e-12, atol=0)
    # L3 + L4 = 0.2 m cannot span |P1 P2| = L1 + L5 + L2 = 0.43 m at q1 = pi, q2 = 0
    short = ctx.params_with(p, L3=0.1, L4=0.1)
    with pytest.raises(NotAssembled):
        mass_matrix_of(ctx, short)(1, np.array([math.pi, 0.0]))


# ------------------------------------------------------------ the real checks can fail
def _perturbed(ctx, id_, **parts):
    from hmgen.crosscheck import paper as P

    eqs = dict(P.EQUATIONS)
    eqs[id_] = replace(eqs[id_], parts={**eqs[id_].parts, **parts})
    return ctx.with_equations(eqs)


def _few_states(ctx):
    from hmgen.crosscheck.sampling import run_states

    states = run_states(ctx)
    return [states[0]] + [s for s in states if s.set.startswith("random")][:3]


def _status(ctx, id_, states):
    from hmgen.crosscheck.compare import checks

    return checks([id_])[id_].run(ctx, states)["status"]


# Items that agree, and a relative error of 1e-6 in one part of each: far below print precision,
# far above the tolerance.  (Items judged against finite differences have a looser tolerance.)
AGREEING = {"(3)": "P", "(5)": "lhs", "(9)": "rhs", "(10)": "rhs", "(11)": "rhs", "(13)": "rhs", "(14)": "rhs",
            "(17)": "rhs", "dy-list": "dy", "kinetic-energy-matrix-form": "K", "Adot-c": "Adot", "(25)": "Ddot",
            "(27)": "final", "(28)": "tau", "(30)": "model_part"}


@pytest.mark.parametrize("id_,part", sorted(AGREEING.items()))
def test_a_slightly_perturbed_transcription_disagrees(ctx, id_, part):
    from hmgen.crosscheck import paper as P

    states = _few_states(ctx)
    assert _status(ctx, id_, states) == V.AGREES
    expr = P.EQUATIONS[id_].parts[part]
    bad = expr + 1e-6 * P.L5 if id_ == "(5)" else expr * (1 + sp.Rational(1, 10**6))
    assert _status(_perturbed(ctx, id_, **{part: bad}), id_, states) == V.DISAGREES


def test_an_index_typo_hidden_by_table_1_is_found_by_the_other_sets(ctx):
    from hmgen.crosscheck.sampling import run_states

    # x4dot is printed with Lc3 where Lc4 belongs, and Table 1 has Lc3 = Lc4.
    table1 = [s for s in run_states(ctx) if s.set == "Table 1"]
    assert table1 and _status(ctx, "mass-centre-velocities", table1) == V.AGREES
    assert _status(ctx, "mass-centre-velocities", _few_states(ctx)) == V.DISAGREES


def test_a_corrected_transcription_agrees(ctx):
    from hmgen.crosscheck import paper as P
    from hmgen.crosscheck.dynamics import K22_FIXED

    states = _few_states(ctx)
    assert _status(ctx, "(22)", states) == V.DISAGREES
    assert _status(_perturbed(ctx, "(22)", K=K22_FIXED), "(22)", states) == V.AGREES
    x = P.EQUATIONS["mass-centre-velocities"].parts["xdot"]
    assert _status(ctx, "mass-centre-velocities", states) == V.DISAGREES
    x = sp.Matrix(x)
    x[3] = -P.Lc4 * P.S4 * P.dq4 - P.L2 * P.S2 * P.dq2      # the report's corrected x4dot
    assert _status(_perturbed(ctx, "mass-centre-velocities", xdot=x), "mass-centre-velocities", states) == V.AGREES


def test_the_proof_verdict_follows_the_printed_direction(ctx):
    assert _status(ctx, "proof-theorem-1", []) == V.DISAGREES
    assert _status(_perturbed(ctx, "proof-theorem-1", direction="<="), "proof-theorem-1", []) == V.AGREES


def test_theorem_1_stays_wrong_with_the_right_citation(ctx):
    # The citation is one error; the hypothesis (31) as printed is the other.
    assert _status(_perturbed(ctx, "theorem-1", control_law="(30)"), "theorem-1", []) == V.DISAGREES


# ------------------------------------------------------------ where the names and sizes come from
def test_parameter_order_comes_from_the_generated_meta(ctx):
    meta = json.loads(ctx.meta.path.read_text(encoding="utf-8"))
    names = tuple(r["name"] for r in sorted(meta["parameters"], key=lambda r: r["index"]))
    assert ctx.meta.names == names
    assert all(len(p) == len(names) for p in ctx.tables.values())


def test_no_crosscheck_module_types_the_parameter_list():
    """No string or tuple literal in crosscheck/ lists the 18 names (they come from the meta)."""
    meta = json.loads((REPO / "generated" / "fivebar" / "fivebar_meta.json").read_text(encoding="utf-8"))
    names = {r["name"] for r in meta["parameters"]}
    for path in sorted((REPO / "crosscheck").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, (ast.Tuple, ast.List)):
                lits = {e.value for e in node.elts if isinstance(e, ast.Constant) and isinstance(e.value, str)}
                assert len(lits & names) <= len(names) // 2, f"{path.name}:{node.lineno}: a typed parameter list"
            if isinstance(node, (ast.Tuple, ast.List)) and len(node.elts) == len(names):
                nums = [e for e in node.elts if isinstance(e, ast.Constant) and isinstance(e.value, float)]
                assert len(nums) < len(names), f"{path.name}:{node.lineno}: a typed parameter table"


def test_a_broken_meta_is_a_typed_error_naming_the_key(tmp_path):
    from hmgen.crosscheck.meta import MetaError, load_meta

    bad = tmp_path / "meta.json"
    bad.write_text(json.dumps({"parameters": [{"index": 0, "name": "L1", "role": "length"},
                                              {"index": 0, "name": "L2", "role": "length"}],
                               "singularity_tol": 1e-4}))
    with pytest.raises(MetaError, match="index 0 given twice"):
        load_meta(bad)
    bad.write_text(json.dumps({"parameters": [{"index": 0, "name": "L1", "role": "length"}]}))
    with pytest.raises(MetaError, match="singularity_tol"):
        load_meta(bad)
    with pytest.raises(MetaError, match="cannot read"):
        load_meta(tmp_path / "absent.json")


def test_cli_reports_a_missing_meta_on_stderr_with_exit_2(tmp_path, capsys):
    from hmgen.crosscheck.__main__ import main

    assert main(["--out", str(tmp_path), "--meta", str(tmp_path / "absent.json"), "--quiet"]) == 2
    assert "absent.json" in capsys.readouterr().err
    assert not (tmp_path / "paper_crosscheck.json").exists()


def test_crosscheck_core_imports_no_check_module():
    from hmgen.crosscheck import core

    src = Path(core.__file__).read_text(encoding="utf-8")
    imported = {n.module for n in ast.walk(ast.parse(src)) if isinstance(n, ast.ImportFrom) and n.module}
    assert not imported & {"kinematics", "dynamics", "properties", "control", "compare", "context"}


@pytest.mark.slow
def test_report_is_byte_identical_to_a_fresh_run(tmp_path):
    from hmgen.crosscheck.__main__ import main

    main(["--out", str(tmp_path), "--quiet"])
    for name in ("paper_crosscheck.json", "paper_crosscheck.md"):
        assert (tmp_path / name).read_bytes() == (REPO / "docs" / name).read_bytes(), name
