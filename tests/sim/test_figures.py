"""Figures for any scenario: envelopes that do not alias, a mark where a case
stopped, the mechanism drawn from the meta's geometry, and non-empty axes for a
scenario whose only case has a name no code knows."""

from __future__ import annotations

import json
import math

import matplotlib
import numpy as np
import pytest

import hmgen.sim.figures as figures
from hmgen.sim.cloop import Run
from hmgen.sim.run import run
from hmgen.sim.scenario import load_scenario
from tests.scenario_text import PARAMS, SCENARIO


def test_envelope_shows_a_sign_switching_signal_that_decimation_aliases():
    """+-1 every sample: every 10th sample is always +1 (a flat line), but the
    min/max of every bin is -1 / +1."""
    t = np.arange(10_000) * 1e-4
    y = np.where(np.arange(10_000) % 2 == 0, 1.0, -1.0)
    assert np.all(y[::10] == 1.0)
    tb, lo, hi, k = figures.envelope(t, y, bins=100)
    assert k == 100 and len(tb) == 100
    assert np.all(lo == -1.0) and np.all(hi == 1.0)
    np.testing.assert_array_equal(tb, t[::100])


def test_envelope_of_a_ramp_brackets_each_bin():
    t = np.arange(1001.0)
    tb, lo, hi, k = figures.envelope(t, 2.0 * t, bins=100)
    assert k == 11  # ceil(1001 / 100)
    np.testing.assert_array_equal(lo, 2.0 * t[::11])
    np.testing.assert_array_equal(hi[:-1], 2.0 * (t[::11][:-1] + 10))
    assert hi[-1] == 2000.0  # the last, shorter bin


def _run(name, n, complete=True):
    t = np.arange(n) * 1e-3
    x = np.column_stack([np.sin(t), np.cos(t), np.zeros(n), np.zeros(n)])
    xdes = np.zeros((n, 6))
    return Run(name, t, x, xdes, np.column_stack([t, -t]), np.zeros((n, 2)), complete)


def test_a_case_that_stopped_is_marked_where_it_stopped(tmp_path, monkeypatch):
    sc = load_scenario(SCENARIO)
    case = sc.cases[0]
    stopped = _run(case.name, 700, complete=False)
    seen = {}

    def keep(fig, path, tight=False):
        seen["fig"] = fig

    monkeypatch.setattr(figures, "_save", keep)
    figures.tracking_errors(tmp_path / "f.png", [(case, stopped)], case.controller)
    ax = seen["fig"].axes[0]
    xs = [line.get_xdata() for line in ax.lines if line.get_linestyle() == "--"]
    assert xs and all(np.allclose(x, stopped.t[-1]) for x in xs)
    assert any("stopped at t = 0.699 s" in txt.get_text() for txt in ax.texts)
    matplotlib.pyplot.close("all")


def _loop_points(meta, p, q):
    """P3 from link 3 and P3b from link 4, with q3, q4 solved here by intersecting two circles."""
    L1, L2, L3, L4, L5 = p[:5]
    P1 = L1 * np.array([math.cos(q[0]), math.sin(q[0])])
    P2 = np.array([L5, 0.0]) + L2 * np.array([math.cos(q[1]), math.sin(q[1])])
    d = np.linalg.norm(P2 - P1)
    a = (L3**2 - L4**2 + d**2) / (2 * d)
    h = math.sqrt(L3**2 - a**2)
    u = (P2 - P1) / d
    P3 = P1 + a * u + h * np.array([-u[1], u[0]])  # left of P1 -> P2: mode +1
    q3 = math.atan2(*(P3 - P1)[::-1])
    q4 = math.atan2(*(P3 - P2)[::-1])
    return P3, q3, q4


def test_mechanism_geometry_from_the_meta_closes_the_loop():
    with open(SCENARIO.parents[2] / "generated" / "fivebar" / "fivebar_meta.json") as fh:
        meta = json.load(fh)
    if "mechanism" not in meta:
        pytest.skip("meta.json has no geometry yet")
    sc = load_scenario(SCENARIO)
    values = dict(zip([s["name"] for s in meta["parameters"]], sc.p_plant))
    p = sc.p_plant
    for q in ([0.39, 0.0], [2.0, -0.7], [-1.2, 1.1]):
        P3, q3, q4 = _loop_points(meta, p, q)
        pts, segs = figures.geometry_points(meta["mechanism"], values, {"q1": q[0], "q2": q[1], "q3": q3, "q4": q4})
        np.testing.assert_allclose(pts["P3"], P3, atol=1e-15)
        np.testing.assert_allclose(pts["P3b"], P3, atol=1e-15)
        assert len(segs) == 4


def test_geometry_expressions_allow_only_arithmetic_on_names():
    assert figures.evaluate_expression("(L1 + 2) * -L2 / 4", {"L1": 1.0, "L2": 2.0}) == -1.5
    for bad in ("__import__('os')", "L1.real", "L1 ** 2", "[L1]"):
        with pytest.raises(ValueError):
            figures.evaluate_expression(bad, {"L1": 1.0})
    with pytest.raises(ValueError, match="unknown name"):
        figures.evaluate_expression("L9", {"L1": 1.0})


CUSTOM = """
mechanism = "fivebar"
[simulation]
horizon = 0.3
dt = 1.0e-3
output_every = 7
[models]
plant = "{params}/table1.toml"
guess = "{params}/table2.toml"
[trajectory.q1]
offset = 0.4
rate = 1.0
[trajectory.q2]
offset = 0.0
rate = 0.0
amplitude = [0.2]
omega = [3.0]
[controller.computed_torque]
Kp = [400.0, 400.0]
Kv = [40.0, 40.0]
[[case]]
name = "my_ct"
label = "My controller"
controller = "computed_torque"
model = "guess"
"""


def test_custom_scenario_with_one_custom_named_case_has_data_in_every_axis(env, tmp_path, monkeypatch):
    scn = tmp_path / "custom.toml"
    scn.write_text(CUSTOM.format(params=PARAMS))
    drawn = {}
    real = figures._save

    def inspect(fig, path, tight=False):
        drawn[path.name] = [(ax.get_title(), ax.has_data()) for ax in fig.axes]
        drawn[path.name + ":labels"] = " ".join(ax.get_ylabel() for ax in fig.axes) + " ".join(
            h for ax in fig.axes for h in ax.get_legend_handles_labels()[1])
        real(fig, path, tight)

    monkeypatch.setattr(figures, "_save", inspect)
    with _no_user_warnings():
        res = run(scn, tmp_path / "out", env.paths, figs=True, log=lambda *a: None)
    assert res.complete
    pngs = sorted(p.name for p in (tmp_path / "out").glob("*.png"))
    # no sliding-mode case: no sliding-mode figure, rather than empty axes
    assert pngs == ["fig3_desired_joints.png", "fig4_computed_torque.png", "fig_mechanism.png", "fig_output.png",
                    "fig_torques.png"]
    for name in pngs:
        axes = drawn[name]
        assert axes and all(has for _, has in axes), (name, axes)
    assert "My controller" in drawn["fig4_computed_torque.png:labels"]
    assert "My controller" in drawn["fig_mechanism.png:labels"]
    assert "My controller" in drawn["fig_output.png:labels"]
    report = (tmp_path / "out" / "report.md").read_text()
    assert "My controller" in report and "Yu" not in report and "Table 2" not in report


class _no_user_warnings:
    """Fail on a UserWarning (matplotlib's 'No artists with labels' among them)."""

    def __enter__(self):
        import warnings

        self._cm = warnings.catch_warnings()
        self._cm.__enter__()
        warnings.simplefilter("error", UserWarning)

    def __exit__(self, *exc):
        return self._cm.__exit__(*exc)
