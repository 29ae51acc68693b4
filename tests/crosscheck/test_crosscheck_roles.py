"""crosscheck's motor-roles finding: Sec. 2.1's naming (q1 servo, q2 CV)
disagrees with Sec. 4's motion; the same check agrees once the roles are
swapped, and the verdict function judges speeds, not names."""

from __future__ import annotations

import dataclasses
import math

import pytest

from hmgen.crosscheck import verdict as V


def test_roles_verdict_needs_the_cv_joint_at_constant_speed():
    assert V.roles_verdict({"a": "servo", "b": "CV motor"}, {"a": 0.0, "b": 1.0}) == V.DISAGREES
    assert V.roles_verdict({"a": "CV motor", "b": "servo"}, {"a": 0.0, "b": 1.0}) == V.AGREES
    assert V.roles_verdict({"a": "servo", "b": "servo"}, {"a": 0.0, "b": 0.0}) == V.DISAGREES
    assert V.roles_verdict({"a": "CV motor"}, {"a": 2 * V.TOL}) == V.DISAGREES


@pytest.fixture(scope="module")
def ctx():
    from hmgen.crosscheck import context

    return context.build(context.FAST)


def _run(ctx):
    from hmgen.crosscheck import compare

    return compare.run(ctx, ["motor-roles"])[0]


def test_papers_naming_disagrees_with_its_motion(ctx):
    r = _run(ctx)
    assert r["status"] == V.DISAGREES
    s = r["speeds"]
    assert s["q1"]["min [rad/s]"] == s["q1"]["max [rad/s]"] == 1.5
    # the printed q_d2 differentiated by hand: its speed at t = 0 is
    # 0.6 (pi/2) + 0.3 (3 pi/2) + 0.1 (3 pi) = 1.05 pi, its largest
    assert s["q2"]["max [rad/s]"] == pytest.approx(1.05 * math.pi, rel=1e-3)
    assert s["q2"]["mean [rad/s]"] == pytest.approx(0.0, abs=1e-9)
    assert s["q2"]["reversals per period"] > 0
    assert "q1 is the CV joint" in r["finding"]
    # Table 1's figures, recomputed from the paper's table as printed
    assert r["table_1"]["link 1 / link 2"]["m"] == pytest.approx(0.91 / 0.28, rel=1e-3)
    assert r["table_1"]["link 1 / link 2"]["I + m Lc^2"] == pytest.approx(
        (0.000847 + 0.91 * 0.006 ** 2) / (0.00063 + 0.28 * 0.028 ** 2), rel=5e-3)  # 3 digits


def test_swapped_roles_agree(ctx):
    eq = dict(ctx.equations)
    pr = eq["motor-roles"]
    eq["motor-roles"] = dataclasses.replace(pr, parts=dict(pr.parts, roles={"q1": "CV motor", "q2": "servo"}))
    assert _run(ctx.with_equations(eq))["status"] == V.AGREES
