"""Generated inverse kinematics of the output point: round trips over the
workspace on every branch, the servo angle with the CV angle given, the
out-of-reach and singular statuses, and a clean skip (stated in meta) for
the mechanisms it does not apply to."""

from __future__ import annotations

import numpy as np
import pytest

from hmgen.codegen import cbuild
from hmgen.verify.gate import ik_geometry, servo_inputs
from hmgen.verify.library import Library, load_meta
from hmgen.verify.parameters import files_for, load
from hmgen.verify.reference import NotAssembled, Reference, Singular

MECHANISMS = list(cbuild.mechanisms())
DEFAULT = cbuild.default_mechanism()


def _wrap(a):
    return np.arctan2(np.sin(a), np.cos(a))


@pytest.fixture(scope="module")
def fivebar(verified):
    paths = cbuild.paths(DEFAULT)
    meta = load_meta(paths.meta)
    if not meta["inverse_kinematics"]["available"]:
        pytest.skip(f"{DEFAULT}: {meta['inverse_kinematics']['reason']}")
    lib = Library(verified(DEFAULT).lib, meta)
    p = load(files_for(cbuild.REPO / "params", DEFAULT)[0], meta)
    return lib, Reference(meta), p


def _grid_targets(ref, p, n=61):
    """A square grid around the ground pivots, out to just beyond the longest reach."""
    M = ref.machine(p)
    ground = np.array(list(M.ground.values()), float)
    c = ground.mean(axis=0)
    reach = 0.0
    for ch in ref.meta["inverse_kinematics"]["chains"]:
        crank = next(b for b in ref.meta["mechanism"]["bodies"] if b["coordinate"] == ch["coordinate"])
        coupler = next(b for b in ref.meta["mechanism"]["bodies"] if b["name"] == ch["coupler"])
        reach = max(reach, _length(ref, p, crank, ch["elbow"]) + _length(ref, p, coupler, coupler["points"][0]["name"]))
    R = 1.1 * (reach + float(np.max(np.hypot(*(ground - c).T))))
    xs = np.linspace(c[0] - R, c[0] + R, n)
    ys = np.linspace(c[1] - R, c[1] + R, n)
    return [np.array([x, y]) for x in xs for y in ys]


def test_fk_of_ik_is_the_target_on_every_branch_over_the_workspace(fivebar):
    """For every grid target and each of the 2^nq branches the C either
    refuses (UNREACHABLE / SINGULAR) or returns q whose forward kinematics
    (the reference's, at the returned assembly mode) is the target; and the
    C refuses exactly where the reference's circles do not meet."""
    lib, ref, p = fivebar
    codes = lib.status_codes
    nq = lib.nq
    M = ref.machine(p)
    chains = ref.meta["inverse_kinematics"]["chains"]
    solved = {b: 0 for b in range(2 ** nq)}
    worst = 0.0
    for X in _grid_targets(ref, p):
        # the reference's reach: each crank circle meets the coupler circle around X
        reach = True
        for c in chains:
            G = np.array(M.ground[c["ground"]])
            crank = next(b for b in ref.meta["mechanism"]["bodies"] if b["coordinate"] == c["coordinate"])
            coupler = next(b for b in ref.meta["mechanism"]["bodies"] if b["name"] == c["coupler"])
            lc = _length(ref, p, crank, c["elbow"])
            lk = _length(ref, p, coupler, coupler["points"][0]["name"])  # its one distal point
            r = np.hypot(*(X - G))
            margin = min(r - abs(lc - lk), lc + lk - r)
            reach &= margin > 0
        for bits in range(2 ** nq):
            b = np.array([-1.0 if (bits >> i) & 1 else 1.0 for i in range(nq)])
            st, out = lib.raw("inverse_kinematics", {"p": p, "branch": b, "target": X})
            if not reach:
                if abs(margin) > 1e-9:
                    assert st == codes["ERR_UNREACHABLE"], (X, b, lib.status_name(st))
                continue
            if st != codes["OK"]:
                assert st in (codes["ERR_SINGULAR"], codes["ERR_UNREACHABLE"]), (X, b, lib.status_name(st))
                continue
            try:
                xr = ref.output(p, int(out["mode_out"][0]), out["q"], np.zeros(nq), np.zeros(nq))[0]
            except (NotAssembled, Singular):
                continue
            err = float(np.max(np.abs(xr - X))) / M.length_scale
            worst = max(worst, err)
            assert err < 1e-12, (X, b, out, xr)
            solved[bits] += 1
    assert all(v > 50 for v in solved.values()), f"too few targets solved per branch: {solved}"
    print(f"FK(IK(P)) = P: worst relative error {worst:.2e}; targets solved per branch {solved}")


def _length(ref, p, body, point):
    from hmgen.verify.expressions import evaluate

    vals = {prm["name"]: float(v) for prm, v in zip(ref.meta["parameters"], p)}
    pt = next(x for x in body["points"] if x["name"] == point)
    return float(np.hypot(evaluate(pt["along"], vals), evaluate(pt["across"], vals)))


def test_ik_of_fk_is_q_on_its_own_branch_over_the_workspace(fivebar):
    """On a grid of independent angles, both assembly modes: IK of the
    output point, on the branch the reference reads off q's geometry,
    returns q (mod 2 pi) and q's assembly mode; the servo form, given the
    CV angle, returns the servo angle with zero gap."""
    lib, ref, p = fivebar
    nq = lib.nq
    servo = ref.meta["inverse_kinematics"]["servo_functions"]
    tol = ref.meta["singularity_tol"]
    n, worst = 0, 0.0
    for mode in ref.mode_values:
        for q1 in np.linspace(-np.pi, np.pi, 37):
            for q2 in np.linspace(-np.pi, np.pi, 37):
                q = np.array([q1, q2])
                try:
                    if ref.singularity_measure(p, mode, q) < 1e-3:
                        continue
                    X, chains = ik_geometry(ref, p, mode, q)
                except (NotAssembled, Singular):
                    continue
                if min(c["measure"] for c in chains) < 100 * tol:
                    continue
                br = np.array([c["branch"] for c in chains])
                qi, m = lib.call("inverse_kinematics", p=p, branch=br, target=X)
                err = float(np.max(np.abs(_wrap(qi - q))))
                worst = max(worst, err)
                assert err < 1e-10 and m[0] == mode, (q, mode, qi, m)
                for fname, r in servo.items():
                    k, sv = ref.meta["q_ind"].index(r["cv"]), ref.meta["q_ind"].index(r["servo"])
                    qs, gap = lib.call(fname, p=p, target=X, **servo_inputs(ref.meta, fname, br, q))
                    assert abs(_wrap(qs[0] - q[sv])) < 1e-10 and abs(gap[0]) < 1e-12, (fname, q, qs, gap)
                n += 1
    assert n > 500, n
    print(f"IK(FK(q)) = q at {n} states: worst {worst:.2e} rad")


def test_ik_refuses_a_target_on_the_reach_circle_as_singular_or_unreachable(fivebar):
    """A target at exactly crank + coupler from a pivot: the elbow is
    straight (measure 0), refused as singular or, by round-off, out of reach."""
    lib, ref, p = fivebar
    M = ref.machine(p)
    c = ref.meta["inverse_kinematics"]["chains"][0]
    crank = next(b for b in ref.meta["mechanism"]["bodies"] if b["coordinate"] == c["coordinate"])
    coupler = next(b for b in ref.meta["mechanism"]["bodies"] if b["name"] == c["coupler"])
    R = _length(ref, p, crank, c["elbow"]) + _length(ref, p, coupler, coupler["points"][0]["name"])
    G = np.array(M.ground[c["ground"]])
    X = G + R * np.array([np.cos(1.3), np.sin(1.3)])
    st, _ = lib.raw("inverse_kinematics", {"p": p, "branch": np.ones(lib.nq), "target": X})
    assert st in (lib.status_codes["ERR_SINGULAR"], lib.status_codes["ERR_UNREACHABLE"]), lib.status_name(st)


@pytest.mark.parametrize("name", MECHANISMS)
def test_meta_states_whether_generated_ik_applies(name):
    """Every meta says whether the library has generated IK; where it does
    not, it gives the reason and exports no IK function."""
    meta = load_meta(cbuild.paths(name).meta)
    ik = meta["inverse_kinematics"]
    names = {f["name"] for f in meta["functions"]}
    if ik["available"]:
        assert f"{name}_inverse_kinematics" in names
        assert all(f"{name}_{f}" in names for f in ik["servo_functions"])
    else:
        assert ik["reason"], ik
        assert not any("inverse_kinematics" in n or "servo_angle" in n for n in names)
