"""Geometry warnings for any mechanism, checked against closed forms of the
five-bar and the slider-crank that the library and sim/ do not use."""

from __future__ import annotations

import math
import tomllib
import warnings

import numpy as np
import pytest

from hmgen.codegen import cbuild
from hmgen.runtime.binding import Library, unverified_library
from hmgen.runtime.errors import InvalidParametersError
from hmgen.runtime.geometry import Geometry, evaluate
from hmgen.runtime.params import GeometryWarning, parse_params
from hmgen.runtime.workspace import WARN_MARGIN, analyse, workspace_warnings

PARAMS = cbuild.REPO / "params"


def current_library(name, scratch):
    """build/lib<p>.so if it is newer than its generated sources, else the
    double-precision translation unit compiled into ``scratch``."""
    p = cbuild.paths(name)
    if not p.meta.exists():
        pytest.skip(f"{p.meta} missing: run `make derive`")
    newest = max(f.stat().st_mtime for f in p.generated.iterdir() if f.is_file())
    if p.lib.exists() and p.lib.stat().st_mtime >= newest:
        return Library(p.lib, p.meta)
    lib = cbuild.compile_shared([p.generated / f"{name}.c", p.generated / f"{name}_ws.c"], scratch / f"lib{name}.so")
    return unverified_library(lib, p.meta, who="tests/c/test_workspace.py: a scratch build of the committed sources")


@pytest.fixture(scope="module")
def libs(tmp_path_factory):
    d = tmp_path_factory.mktemp("wslibs")
    return {name: current_library(name, d) for name in ("fivebar", "slidercrank")}


def _p(file, **change):
    with open(PARAMS / file, "rb") as fh:
        doc = tomllib.load(fh)
    doc.update(change)
    return doc


def _sin_gamma(L3, L4, r):
    """|sin| of the angle between two links of lengths L3, L4 whose far ends are r apart."""
    c = (L3 * L3 + L4 * L4 - r * r) / (2 * L3 * L4)
    return math.sqrt(max(0.0, 1 - c * c))


def test_five_bar_measure_is_sin_of_the_coupler_angle(libs):
    lib = libs["fivebar"]
    p = parse_params(_p("table1.toml"), lib=lib, check_geometry=False)
    geo = Geometry(lib.meta, p)
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, 2)
        q34 = lib.dependent_angles(p, 1, q)
        qa = np.concatenate([q, q34])
        assert np.max(np.abs(geo.loop_residual(qa))) < 1e-15
        assert geo.singularity_measure(qa) == pytest.approx(abs(math.sin(q34[1] - q34[0])), abs=1e-14)


def test_slider_crank_closes_on_the_closed_form_slider_position(libs):
    lib = libs["slidercrank"]
    p = parse_params(_p("slidercrank.toml"), lib=lib, check_geometry=False)
    v = dict(zip(lib.param_names, p))
    r, ell = v["r"], v["ell"]
    geo = Geometry(lib.meta, p)
    for u1 in np.linspace(-np.pi, np.pi, 13):
        u2, xs = lib.dependent_angles(p, 1, [u1])
        # In-line slider-crank: x = r cos u1 + sqrt(ell^2 - r^2 sin^2 u1) on the +x branch.
        assert xs == pytest.approx(r * math.cos(u1) + math.sqrt(ell**2 - (r * math.sin(u1)) ** 2), abs=1e-15)
        assert geo.singularity_measure(np.array([u1, u2, xs])) == pytest.approx(abs(math.cos(u2)), abs=1e-14)


def test_table1_minimum_measure_is_at_the_shortest_crank_distance(libs):
    lib = libs["fivebar"]
    p = parse_params(_p("table1.toml"), lib=lib, check_geometry=False)
    L1, L2, L3, L4, L5 = p[:5]
    ws = analyse(lib, p)
    assert ws.assembled.all()
    m, where = ws.min_measure()
    # |P1P2| is smallest at q1 = 0, q2 = pi: r = L5 - L2 - L1 (both on the grid).
    assert m == pytest.approx(_sin_gamma(L3, L4, L5 - L1 - L2), abs=1e-12)
    assert where[0] == 0.0 and abs(where[1]) == pytest.approx(math.pi)
    assert workspace_warnings(lib, p) == []


def test_short_couplers_give_one_region_of_the_closed_form_size(libs):
    lib = libs["fivebar"]
    p = parse_params(_p("table1.toml", L3=0.2, L4=0.2), lib=lib, check_geometry=False)
    L1, L2, L3, L4, L5 = p[:5]
    ws = analyse(lib, p)
    q = ws.grid
    r = np.hypot(L1 * np.cos(q)[:, None] - L5 - L2 * np.cos(q)[None, :],
                 L1 * np.sin(q)[:, None] - L2 * np.sin(q)[None, :])
    too_far = r >= L3 + L4
    # The library refuses the same points (plus a SINGULAR rim of a few points).
    refused = ws.not_assembled | ws.singular
    assert np.all(refused[too_far])
    assert abs(refused.sum() - too_far.sum()) <= 0.02 * too_far.sum() + 4
    (w,) = workspace_warnings(lib, p)
    assert "cannot close" in w and f"{100 * refused.sum() / refused.size:.1f}% of the torus" in w
    assert "\n" not in w


def test_slider_crank_with_a_short_rod_names_the_closed_form_crank_ranges(libs):
    lib = libs["slidercrank"]
    p = parse_params(_p("slidercrank.toml", ell=0.04), lib=lib, check_geometry=False)
    r, ell = 0.05, 0.04
    ws = workspace_warnings(lib, p)
    assert len(ws) == 2  # u1 around +pi/2 and around -pi/2
    a = math.asin(ell / r)  # the rod reaches the line iff |sin u1| <= ell / r
    step = 2 * math.pi / analyse(lib, p).grid.size
    for w, (lo, hi) in zip(sorted(ws), sorted([(-math.pi + a, -a), (a, math.pi - a)])):
        got = [float(x) for x in w.split("u1 in [")[1].split("]")[0].split(",")]
        assert got[0] == pytest.approx(lo, abs=1.5 * step) and got[1] == pytest.approx(hi, abs=1.5 * step), w


@pytest.mark.parametrize("L34, warned", [(0.2151, True), (0.25, False)])
def test_five_bar_near_full_stretch_is_warned_within_the_margin(libs, L34, warned):
    lib = libs["fivebar"]
    p = parse_params(_p("table1.toml", L3=L34, L4=L34), lib=lib, check_geometry=False)
    L1, L2, L3, L4, L5 = p[:5]
    # Smallest measure: full stretch r = L5 + L1 + L2, or shortest distance.
    s_min = min(_sin_gamma(L3, L4, L5 + L1 + L2), _sin_gamma(L3, L4, L5 - L1 - L2))
    assert (s_min < WARN_MARGIN) == warned
    ws = workspace_warnings(lib, p)
    assert bool(ws) == warned
    if warned:
        assert f"within {s_min:.3g} of singular" in ws[0]
        assert workspace_warnings(lib, p, margin=s_min / 2) == []


def test_slider_crank_near_perpendicular_rod_is_warned(libs):
    lib = libs["slidercrank"]
    p = parse_params(_p("slidercrank.toml", ell=0.0501), lib=lib, check_geometry=False)
    (w,) = workspace_warnings(lib, p)
    # Rod perpendicular to the line is singular; the closest is cos = sqrt(1 - (r/ell)^2).
    assert f"within {math.sqrt(1 - (0.05 / 0.0501) ** 2):.3g} of singular" in w
    assert "perpendicular" in w


def test_parameter_file_warning_prints_as_one_line(libs, tmp_path):
    lib = libs["fivebar"]
    with warnings.catch_warnings(record=True) as got:
        warnings.simplefilter("always")
        parse_params(_p("table1.toml", L3=0.2, L4=0.2), "short.toml", lib=lib)
    (w,) = [x for x in got if issubclass(x.category, GeometryWarning)]
    text = warnings.formatwarning(w.message, w.category, w.filename, w.lineno, None)
    assert text.count("\n") == 1 and text.startswith("short.toml:0: GeometryWarning: the loop cannot close")


def test_workspace_refuses_parameters_that_break_a_rule(libs):
    lib = libs["fivebar"]
    p = parse_params(_p("table1.toml"), lib=lib, check_geometry=False)
    p[0] = -1.0
    with pytest.raises(InvalidParametersError, match="L1"):
        analyse(lib, p)


def test_geometry_expressions_allow_only_arithmetic():
    assert evaluate("(L1 + 2) * L2 / -4", {"L1": 1.0, "L2": 3.0}) == -2.25
    for bad in ("__import__('os')", "L1 ** 2", "sin(L1)", "L1.real", "Lx"):
        with pytest.raises(ValueError):
            evaluate(bad, {"L1": 1.0})
