"""sim.workspace: closed-form/grid workspace analysis, cross-checked against
the compiled library's own verdicts (NOT_ASSEMBLED, SINGULAR, OK)."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from pathlib import Path

from sim import errors
from sim.workspace import analyse, assembles_everywhere, crank_distance_range, singularity_tol, workspace_warnings
from tests.reference import numeric as R

REPO = Path(__file__).resolve().parent.parent

SHORT = R.TABLE1.copy()
SHORT[2] = SHORT[3] = 0.2            # L3 + L4 = 0.4 < max|P1P2| = 0.43: outer boundary
BOTH = R.TABLE1.copy()
BOTH[2], BOTH[3] = 0.3, 0.12         # also |L3 - L4| = 0.18 > min|P1P2| = 0.07: inner boundary


def _status(fb, p, mode, q):
    try:
        fb.dependent_angles(p, mode, q)
        return 0
    except errors.LibraryStatusError as exc:
        return exc.status


def test_table1_assembles_everywhere_without_warnings():
    assert assembles_everywhere(R.TABLE1)
    assert workspace_warnings(R.TABLE1) == []
    assert crank_distance_range(R.TABLE1) == pytest.approx((0.07, 0.43))


def test_short_couplers_warn_where_the_loop_cannot_close():
    assert not assembles_everywhere(SHORT)
    w = workspace_warnings(SHORT)
    assert len(w) == 1, w
    # P1P2 is longest at q1 = pi, q2 = 0: the region wraps through q1 = +-pi
    m = re.search(r"q1 in \[(-?[\d.]+), (-?[\d.]+)\] rad \(through \+-pi\), q2 in \[(-?[\d.]+), (-?[\d.]+)\]", w[0])
    assert m, w[0]
    lo1, hi1, lo2, hi2 = map(float, m.groups())
    assert lo1 < math.pi < hi1 and lo2 < 0.0 < hi2
    assert "L3 + L4 = 0.4 m" in w[0] and "NOT_ASSEMBLED" in w[0] and "SINGULAR" in w[0]


def test_inner_and_outer_boundaries_are_separate_warnings():
    w = workspace_warnings(BOTH)
    assert len(w) == 2, w
    assert any("L3 + L4" in x for x in w) and any("|L3 - L4|" in x for x in w)


def test_grid_verdicts_match_the_library(fb):
    """Every sampled grid point: not closing -> NOT_ASSEMBLED, closing and
    clear of the threshold -> OK, on both branches."""
    rng = np.random.default_rng(5)
    for p in (SHORT, BOTH):
        ws = analyse(p, n=90)
        for _ in range(150):
            i, j = rng.integers(0, 90, 2)
            q = np.array([ws.q1[i], ws.q2[j]])
            mode = int(rng.choice([1, -1]))
            st = _status(fb, p, mode, q)
            if not ws.assembled[i, j]:
                assert st == fb.status_codes["ERR_NOT_ASSEMBLED"], (p[:5], q)
            elif ws.sin34[i, j] > 10 * ws.tol:
                assert st == 0, (p[:5], q, ws.sin34[i, j])


def test_sin34_matches_the_library_dependent_angles(fb):
    ws = analyse(SHORT, n=36)
    for i, j in [(3, 4), (10, 30), (20, 2), (33, 17)]:
        if not ws.assembled[i, j]:
            continue
        q34 = fb.dependent_angles(SHORT, 1, [ws.q1[i], ws.q2[j]])
        assert abs(math.sin(q34[1] - q34[0])) == pytest.approx(ws.sin34[i, j], rel=1e-9, abs=1e-12)


def test_tangent_geometry_warns_of_the_singularity(fb):
    """L3 + L4 just above max|P1P2|: assembles everywhere, yet at q = (pi, 0)
    links 3 and 4 are within the threshold and the library refuses."""
    p = SHORT.copy()
    r_max = crank_distance_range(p)[1]
    p[2] = p[3] = 0.5 * r_max * (1 + 1e-14)
    assert assembles_everywhere(p)
    w = workspace_warnings(p)
    assert len(w) == 1 and "singularity threshold" in w[0], w
    assert _status(fb, p, 1, np.array([math.pi, 0.0])) == fb.status_codes["ERR_SINGULAR"]


def test_threshold_comes_from_the_generated_metadata(fb):
    assert singularity_tol() == fb.meta["singularity_tol"]


@pytest.mark.parametrize("i,bad", [(2, 0.0), (0, -0.1), (4, float("nan"))])
def test_invalid_lengths_raise_naming_the_length(i, bad):
    p = R.TABLE1.copy()
    p[i] = bad
    with pytest.raises(errors.InvalidParametersError, match=f"L{i + 1}"):
        workspace_warnings(p)
    with pytest.raises(errors.InvalidParametersError, match=f"L{i + 1}"):
        assembles_everywhere(p)


def test_parameter_file_with_partial_workspace_warns_where(tmp_path):
    """Loading a legal geometry that cannot assemble everywhere warns, naming
    the file and the region; Table 1 (assembles everywhere) stays silent."""
    import warnings as _w

    from sim.params import GeometryWarning, load_params

    src = (REPO / "params" / "table1.toml").read_text(encoding="utf-8")
    with _w.catch_warnings():
        _w.simplefilter("error", GeometryWarning)
        load_params(REPO / "params" / "table1.toml")
    short = tmp_path / "short.toml"
    # Couplers of 0.2 m cannot reach when |P1P2| > 0.4 m (q1 near pi).
    short.write_text(src.replace("L = 0.25", "L = 0.20", 2), encoding="utf-8")  # links 3 and 4
    lines = short.read_text(encoding="utf-8")
    with pytest.warns(GeometryWarning) as rec:
        load_params(short)
    msg = " ".join(str(r.message) for r in rec)
    assert "short.toml" in msg and "q1" in msg, msg
    assert "L = 0.20" in lines
