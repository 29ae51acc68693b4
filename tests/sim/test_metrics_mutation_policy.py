"""The metrics tests can fail, and the mutation-testing policy of CI says what it claims.

The first test re-applies the two changes of issue 18 that the whole suite
once let through (rms as mean |e|, chattering doubled) to a copy of
sim/metrics.py and requires tests/sim/test_metrics.py to fail on each.  The rest
check mutation/policy.py, which decides whether `make mutate` fails CI.
"""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import hmgen

REPO = Path(__file__).resolve().parents[2]


def _load(name):
    spec = importlib.util.spec_from_file_location(f"_mutation_{name}", REPO / "mutation" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses resolve annotations through sys.modules
    spec.loader.exec_module(mod)
    return mod


P = _load("policy")


# --------------------------------------------------------------- the suite catches the issue's mutations
def _pytest_on_copy(tmp_path, patch):
    for d in ("hmgen", "sim", "tests"):
        shutil.copytree(REPO / d, tmp_path / d, ignore=shutil.ignore_patterns("__pycache__"))
    # The rest of the namespace, unmutated: hmgen.<pkg> resolves next to the copied hmgen/.
    for d in (d for d in hmgen.SUBPACKAGES if d != "sim" and (REPO / d).is_dir()):
        (tmp_path / d).symlink_to(REPO / d)
    src = tmp_path / "sim" / "metrics.py"
    text = src.read_text(encoding="utf-8")
    old, new = patch
    assert text.count(old) == 1, f"mutation target {old!r} not found once in sim/metrics.py: update this test"
    src.write_text(text.replace(old, new), encoding="utf-8")
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1", PYTHONPATH=str(tmp_path))
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-o", "addopts=",
                           "tests/sim/test_metrics.py"], cwd=tmp_path, env=env, capture_output=True, text=True)


@pytest.mark.parametrize("patch", [
    ("return scale * np.sqrt(np.mean((a / scale) ** 2, axis=0))", "return scale * np.mean(np.abs(a / scale), axis=0)"),
    ("return np.mean(np.abs(np.diff(tau, axis=0)), axis=0)", "return 2 * np.mean(np.abs(np.diff(tau, axis=0)), axis=0)"),
], ids=["rms_as_mean_abs", "chattering_doubled"])
def test_metrics_tests_fail_on_the_mutations_of_issue_18(tmp_path, patch):
    # The control below shows the copy itself passes, so this failure is the mutation's.
    r = _pytest_on_copy(tmp_path, patch)
    assert r.returncode == 1, r.stdout[-2000:] + r.stderr[-2000:]
    assert " failed" in r.stdout.splitlines()[-1], r.stdout[-2000:]


def test_metrics_tests_pass_on_an_unmutated_copy(tmp_path):
    r = _pytest_on_copy(tmp_path, ("DIGITS = 12", "DIGITS = 12"))
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]


# --------------------------------------------------------------- policy
def _spec(policy="zero", path="sim/metrics.py"):
    return P.ModuleSpec(path, ("tests/sim/test_metrics.py",), policy)


def _mutant(outcome, original="x = a + b", mutated="x = a - b", op="core/ReplaceBinaryOperator_Add_Sub"):
    return P.Mutant(op, 0, 3, "f", outcome, original, mutated)


def _result(outcomes, policy="zero", path="sim/metrics.py", equivalents=()):
    return P.classify(P.ModuleResult(_spec(policy, path), [_mutant(o) for o in outcomes]), list(equivalents))


def test_zero_policy_fails_on_one_survivor_and_passes_on_none():
    assert P.verdict(_result(["killed", "killed"]), {})[0] is True
    ok, why = P.verdict(_result(["killed", "survived"]), {})
    assert ok is False and "1 survivor" in why


def test_listed_equivalent_survivor_does_not_fail_zero_policy():
    eq = P.Equivalent("sim/metrics.py", "core/ReplaceBinaryOperator_Add_*", "x = a + b", "x = a / b", "why")
    res = _result(["killed", "survived"], equivalents=[eq])
    assert len(res.survivors) == 1 and res.equivalent == [] and res.stale == [eq]  # a / b is not a - b
    eq = P.Equivalent("sim/metrics.py", "core/ReplaceBinaryOperator_Add_*", "x = a + b", "x = a - b", "why")
    res = _result(["killed", "survived"], equivalents=[eq])
    assert res.survivors == [] and len(res.equivalent) == 1 and res.stale == []
    assert P.verdict(res, {})[0] is True


def test_equivalent_entry_of_another_module_does_not_excuse_a_survivor():
    eq = P.Equivalent("sim/report.py", "core/ReplaceBinaryOperator_Add_Sub", "x = a + b", "x = a - b", "why")
    assert len(_result(["survived"], equivalents=[eq]).survivors) == 1


def test_baseline_policy_fails_only_above_the_baseline():
    base = {"sim/report.py": {"mutants": 10, "survivors": 2}}
    for outcomes, ok in ((["survived"] * 3, False), (["survived"] * 2, True), (["survived", "killed"], True)):
        assert P.verdict(_result(outcomes, "baseline", "sim/report.py"), base)[0] is ok, outcomes
    assert P.verdict(_result(["killed"], "baseline", "sim/report.py"), {})[0] is False  # no baseline yet


def test_unrunnable_module_or_unjudged_mutant_fails_any_policy():
    res = _result(["killed"])
    res.error = "the test selection fails on the unmutated code"
    assert P.verdict(res, {})[0] is False
    assert P.verdict(_result(["killed", "error"]), {})[0] is False
    assert P.verdict(_result(["skipped"]), {})[0] is False  # nothing tested proves nothing


def test_updated_baseline_records_baseline_modules_only():
    res = [_result(["survived", "killed"], "baseline", "sim/report.py"), _result(["survived"], "zero")]
    assert P.updated_baseline({}, res) == {"sim/report.py": {"mutants": 2, "survivors": 1}}


def test_changed_lines_reads_a_cosmic_ray_diff():
    diff = ("--- mutation diff ---\n--- asim/metrics.py\n+++ bsim/metrics.py\n@@ -40,3 +40,3 @@\n"
            "     tau = 1\n-    if len(tau) < 2:\n+    if len(tau) <= 2:\n     return 0")
    assert P.changed_lines(diff) == ("if len(tau) < 2:", "if len(tau) <= 2:")


def test_outcome_of_maps_cosmic_ray_results():
    assert P.outcome_of(None) == "error"
    assert P.outcome_of({"worker_outcome": "normal", "test_outcome": "killed"}) == "killed"
    assert P.outcome_of({"worker_outcome": "normal", "test_outcome": "survived"}) == "survived"
    assert P.outcome_of({"worker_outcome": "skipped", "test_outcome": None}) == "skipped"
    assert P.outcome_of({"worker_outcome": "exception", "test_outcome": "incompetent"}) == "error"


def test_tested_count_excludes_skipped_mutants():
    res = _result(["killed", "survived", "skipped", "incompetent"])
    assert res.tested == 3 and res.count("skipped") == 1


@pytest.mark.parametrize("doc, key", [
    ({}, "module"),
    ({"module": [{"path": "sim/metrics", "tests": ["t.py"], "policy": "zero"}]}, "module[0].path"),
    ({"module": [{"path": "a.py", "policy": "zero"}]}, "module[0].tests"),
    ({"module": [{"path": "a.py", "tests": [], "policy": "zero"}]}, "module[0].tests"),
    ({"module": [{"path": "a.py", "tests": ["t.py"], "policy": "some"}]}, "module[0].policy"),
    ({"module": [{"path": "a.py", "tests": ["t.py"], "policy": "zero", "scop": ["f"]}]}, "module[0].scop"),
    ({"module": [{"path": "a.py", "tests": ["t.py"], "policy": "zero"}] * 2}, "module[1].path"),
])
def test_bad_module_config_names_the_key(doc, key):
    with pytest.raises(P.ConfigError, match=key.replace("[", r"\[").replace("]", r"\]")):
        P.parse_modules(doc)


def test_bad_equivalent_entry_names_the_key():
    with pytest.raises(P.ConfigError, match=r"equivalent\[0\]\.reason"):
        P.parse_equivalents({"equivalent": [{"module": "m.py", "operator": "o", "original": "a", "mutated": "b"}]})


def test_committed_config_parses_and_gates_metrics_at_zero():
    specs = P.load_modules(REPO / "mutation" / "modules.toml")
    P.load_equivalents(REPO / "mutation" / "equivalent.toml")
    P.load_baseline(REPO / "mutation" / "baseline.json")
    metrics = next(s for s in specs if s.path == "sim/metrics.py")
    assert metrics.policy == "zero" and all((REPO / t).exists() for t in metrics.tests if t.endswith(".py"))


def test_scope_lines_cover_named_functions_and_methods():
    run = _load("run")
    src = "def f():\n    return 1\n\n\nclass C:\n    @staticmethod\n    def g():\n        return 2\n"
    assert run.scope_lines(src, ("f", "C.g"), "m.py") == ["1-2", "6-8"]
    with pytest.raises(run.P.ConfigError, match="'h'"):
        run.scope_lines(src, ("h",), "m.py")
