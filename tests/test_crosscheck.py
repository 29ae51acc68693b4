"""The paper cross-check report (docs/paper_crosscheck.json) is complete, honest and current.

* every item the errata must cover has exactly one entry;
* every counterexample, re-evaluated from the transcription and the derived model (and, where the
  correct value is a library output, the compiled C library), shows what the report says;
* the statuses recomputed from ``crosscheck/paper.py`` (fast sampling) equal the committed ones,
  so a transcription silently "fixed" to match the model fails here.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parent.parent
REPORT = REPO / "docs" / "paper_crosscheck.json"

REQUIRED_IDS = ([f"({i})" for i in range(1, 32)] + ["(A1)", "(A2)"] + [
    "loop-velocity-x", "loop-velocity-y", "singularity-remark", "mass-centre-velocities", "A-matrices", "dy-list",
    "kinetic-energy-matrix-form", "Ddot", "Adot12", "Adot-s", "Adot-c", "Adot-s34", "Adot-c34", "Adot34",
    "Ddot-dq", "dK-dQ", "procedure"] + [f"property-{c}" for c in "abcdef"] + ["theorem-1", "proof-theorem-1"])


@pytest.fixture(scope="module")
def report():
    return json.loads(REPORT.read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def items(report):
    return {it["id"]: it for it in report["items"]}


@pytest.fixture(scope="module")
def recomputed():
    from crosscheck import compare

    return {r["id"]: r for r in compare.run(fast=True)}


def test_every_required_id_has_exactly_one_entry(report):
    ids = [it["id"] for it in report["items"]]
    assert len(ids) == len(set(ids)), "duplicate ids"
    assert sorted(ids) == sorted(REQUIRED_IDS)


def test_statuses_are_known_and_explained(items):
    for id_, it in items.items():
        assert it["status"] in ("agrees", "disagrees", "not-checkable"), id_
        assert it.get("finding"), f"{id_}: no finding"
        assert it.get("compared"), f"{id_}: does not say what was compared"
        if it["status"] == "not-checkable":
            assert it.get("why") or it.get("condition"), f"{id_}: not-checkable without a reason"
        if it["status"] == "disagrees":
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


def test_every_counterexample_reproduces(items):
    from crosscheck import compare

    for id_, it in items.items():
        if it["status"] != "disagrees":
            continue
        cex = it["counterexample"]
        if id_ == "singularity-remark":
            det, resid = compare.recheck(id_, cex)
            q = cex["state"]["q1234"]
            assert abs(det) < 1e-12 and resid < 1e-12 and not math.isclose(q[2], q[3])
            continue
        if id_ == "property-e":
            work, dH = compare.recheck(id_, cex)
            assert work < 0 and _close(work, cex["correct"], rtol=1e-4) and _close(work, dH, rtol=1e-4)
            continue
        if id_ in ("(31)", "theorem-1", "proof-theorem-1"):
            Vd, bound = compare.recheck(id_, cex)
            assert _close(Vd, cex["Vdot"]) and _close(bound, cex["-sum eta|s|"])
            assert (Vd > bound) if id_ != "proof-theorem-1" else (Vd < bound), id_
            continue
        printed, correct = compare.recheck(id_, cex)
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


def test_passivity_counterexample_with_the_c_library(items, fb):
    from crosscheck import compare

    work, dH = compare.recheck("property-e", items["property-e"]["counterexample"], fb=fb)
    assert work < 0 and _close(work, dH, rtol=1e-4)


@pytest.mark.slow
def test_report_is_byte_identical_to_a_fresh_run(tmp_path):
    from crosscheck.__main__ import main

    main(["--out", str(tmp_path), "--quiet"])
    for name in ("paper_crosscheck.json", "paper_crosscheck.md"):
        assert (tmp_path / name).read_bytes() == (REPO / "docs" / name).read_bytes(), name
