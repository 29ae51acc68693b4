"""Verification gate: the compiled library against the independent reference.

    python -m tests.reference.gate --lib build/libfivebar.so --generated generated --stamp build/verified.json

Compares every exported model function with :mod:`tests.reference.numeric`
at seeded random consistent states (both assembly modes; Table 1, Table 2,
random parameter sets, and random sets whose loop does not close everywhere;
q1 over two full turns, |q2| <= pi), checks the structural identities on the
C alone, checks the status codes of the error paths, prints a table and, only
if everything passes, writes the verification stamp.  Any existing stamp is
removed first, so a failing or crashing gate never leaves one behind.
"""

from __future__ import annotations

import argparse
import ctypes
import math
import sys
import time
from pathlib import Path

import numpy as np

from . import numeric as R
from .sampling import TOLERANCE_REL, parameter_sets, sample_states, wrap

EPS = np.finfo(float).eps
SEED = 20060601


class Tally:
    """Worst errors per checked function or property."""

    def __init__(self):
        self.rows: dict[str, dict] = {}
        self.failures: list[str] = []

    def add(self, name, actual, expected, scale, where, rtol=TOLERANCE_REL):
        a, e = np.asarray(actual, float), np.asarray(expected, float)
        err = float(np.max(np.abs(a - e))) if np.all(np.isfinite(a)) else math.inf
        rel = err / scale if scale > 0 else (0.0 if err == 0 else math.inf)
        self._record(name, err, rel, where, "compare")
        if not rel <= rtol:
            self.fail(f"{name} at {where}: rel error {rel:.3e} > {rtol:g}\n"
                      f"    C   = {np.array2string(a.ravel(), precision=15)}\n"
                      f"    ref = {np.array2string(e.ravel(), precision=15)}")

    def ok(self, name, passed, where, value=0.0, message=""):
        self._record(name, value, value, where, "flag")
        if not passed:
            self.fail(f"{name} at {where}: {message}")

    def _record(self, name, err, rel, where, kind):
        r = self.rows.setdefault(name, {"states": 0, "max_abs": 0.0, "max_rel": 0.0, "worst_at": "", "kind": kind})
        r["states"] += 1
        r["max_abs"] = max(r["max_abs"], err)
        if rel >= r["max_rel"]:
            r["max_rel"], r["worst_at"] = rel, where

    def fail(self, msg):
        if len(self.failures) < 200:
            self.failures.append(msg)

    def table(self) -> str:
        lines = [f"{'check':34s} {'states':>7s} {'worst abs':>11s} {'worst rel':>11s}"]
        for name, r in self.rows.items():
            lines.append(f"{name:34s} {r['states']:7d} {r['max_abs']:11.3e} {r['max_rel']:11.3e}")
        return "\n".join(lines)


def _where(s):
    return f"{s.label} mode={s.mode:+d} q=({s.q[0]:.6f},{s.q[1]:.6f}) dq=({s.dq[0]:.4f},{s.dq[1]:.4f})"


def _sum_abs(x):
    return float(np.sum(np.abs(x)))


def compare_functions(fb, samples, tally, rng):
    """Every model function vs the reference at every sample."""
    stats = {"d_m": math.inf, "d_M": 0.0}
    for s in samples:
        S = R.State(s.p, s.mode, s.q, s.dq)
        w = _where(s)
        ndq, nddq = _sum_abs(s.dq), _sum_abs(s.ddq)
        cdq_scale = S.dD_scale * ndq ** 2
        id_scale = S.D_scale * nddq + cdq_scale + S.G_scale

        q34 = fb.dependent_angles(s.p, s.mode, s.q)
        # angles are equal modulo 2 pi: compare with the reference moved to C's branch cut
        tally.add("dependent_angles", q34, q34 - wrap(q34 - S.q34), 1.0, w)
        res = float(np.max(np.abs(R.closure_residual(s.p, s.q[0], s.q[1], q34[0], q34[1]))))
        # Round-off bound of the residual itself: q34 good to ~eps/sin, each
        # of the 8 terms L_i e(q_i) to ~eps L_i; 64 ulp of sum(L) over sin.
        bound = 64 * EPS * float(np.sum(s.p[:5])) / S.sin34
        tally.ok("closure_residual[m]", res <= bound, w, res, f"residual {res:.3e} m > {bound:.3e} m")

        D = fb.mass_matrix(s.p, s.mode, s.q)
        tally.add("mass_matrix", D, S.D, S.D_scale, w)
        tally.add("prop: D symmetric", D - D.T, np.zeros((2, 2)), S.D_scale, w)
        ev = np.linalg.eigvalsh(0.5 * (D + D.T))
        tally.ok("prop: D positive definite", ev[0] > 0, w, 0.0, f"eigenvalues {ev}")
        stats["d_m"] = min(stats["d_m"], ev[0]) if s.label == "table1" else stats["d_m"]
        stats["d_M"] = max(stats["d_M"], ev[1]) if s.label == "table1" else stats["d_M"]

        C = fb.coriolis_matrix(s.p, s.mode, s.q, s.dq)
        tally.add("coriolis_matrix", C, S.C, S.dD_scale * ndq, w)
        C0 = fb.coriolis_matrix(s.p, s.mode, s.q, np.zeros(2))
        tally.add("prop: C(q,0) = 0", C0, np.zeros((2, 2)), S.dD_scale, w)

        G = fb.gravity_vector(s.p, s.mode, s.q)
        tally.add("gravity_vector", G, S.G, S.G_scale, w)

        Dd = fb.mass_matrix_dot(s.p, s.mode, s.q, s.dq)
        tally.add("mass_matrix_dot", Dd, S.Ddot, S.dD_scale * ndq, w)
        x = rng.normal(size=2)
        sk = float(x @ (Dd - 2 * C) @ x)
        tally.add("prop: x'(Ddot-2C)x = 0", sk, 0.0, 3 * S.dD_scale * ndq * _sum_abs(x) ** 2, w)

        tau = fb.inverse_dynamics(s.p, s.mode, s.q, s.dq, s.ddq)
        tally.add("inverse_dynamics", tau, S.inverse_dynamics(s.ddq), id_scale, w)
        tau0 = fb.inverse_dynamics(s.p, s.mode, s.q, s.dq, np.zeros(2))
        tally.add("prop: C dq + G = ID(ddq=0)", C @ s.dq + G, tau0, cdq_scale + S.G_scale, w)

        Dinv = np.linalg.inv(S.D)
        fd_scale = float(np.max(np.sum(np.abs(Dinv), axis=1))) * (_sum_abs(s.tau) + cdq_scale + S.G_scale)
        ddq = fb.forward_dynamics(s.p, s.mode, s.q, s.dq, s.tau)
        tally.add("forward_dynamics", ddq, S.forward_dynamics(s.tau), fd_scale, w)
        ddq_back = fb.forward_dynamics(s.p, s.mode, s.q, s.dq, tau)
        tally.add("prop: FD(ID(ddq)) = ddq", ddq_back, s.ddq,
                  float(np.max(np.sum(np.abs(Dinv), axis=1))) * id_scale, w)

        E = fb.energy(s.p, s.mode, s.q, s.dq)
        tally.add("energy", E, [S.K, S.V], S.D_scale * ndq ** 2 + S.V_scale, w)

        theta = fb.base_parameters(s.p)
        Y = fb.regressor(s.p, s.mode, s.q, s.dq, s.ddq)
        tally.add("regressor: Y theta = tau_ref", Y @ theta, S.inverse_dynamics(s.ddq), id_scale, w)
        # Y depends on geometry and g only, never on masses/inertias/Lc.
        p2 = s.p.copy()
        p2[5:9] = s.p[5:9] * rng.uniform(0.2, 1.0, 4)
        p2[9:17] = s.p[9:17] * rng.uniform(0.5, 2.0, 8)
        Y2 = fb.regressor(p2, s.mode, s.q, s.dq, s.ddq)
        tally.add("prop: Y independent of inertia", Y2, Y, float(np.max(np.abs(Y))) or 1.0, w)

        Kp, Kv = rng.uniform(10, 400, 2), rng.uniform(2, 40, 2)
        q_des = s.q + rng.normal(0, 0.05, 2)
        dq_des, ddq_des = s.dq + rng.normal(0, 0.5, 2), rng.uniform(-40, 40, 2)
        e, de = s.q - q_des, s.dq - dq_des
        a = ddq_des - Kv * de - Kp * e
        ct = fb.computed_torque(s.p, s.mode, Kp, Kv, s.q, s.dq, q_des, dq_des, ddq_des)
        tally.add("computed_torque", ct, S.computed_torque(Kp, Kv, q_des, dq_des, ddq_des),
                  S.D_scale * _sum_abs(a) + cdq_scale + S.G_scale, w)

        P, Ks = rng.uniform(1, 30, 2), rng.uniform(0.01, 1.0, 2)
        v, dv, sv = dq_des - P * e, ddq_des - P * de, de + P * e
        sm_scale = S.D_scale * _sum_abs(dv) + S.dD_scale * ndq * _sum_abs(v) + S.G_scale + _sum_abs(Ks)
        if np.min(np.abs(sv)) > 1e-6:  # sgn(s) is discontinuous at s = 0
            for phi in (0.0, 0.05):
                sm = fb.sliding_mode(s.p, s.mode, P, Ks, phi, s.q, s.dq, q_des, dq_des, ddq_des)
                tally.add(f"sliding_mode(phi={phi:g})", sm,
                          S.sliding_mode(P, Ks, phi, q_des, dq_des, ddq_des), sm_scale, w)
    return stats


def check_regressor_rank(fb, rng, tally, p, n=30):
    """The regressor stacked over many states has full column rank, and
    NTHETA equals the reference's own count of identifiable combinations."""
    samples = sample_states(rng, p, n // 2, "rank", min_sin=0.2)
    Y = np.vstack([fb.regressor(s.p, s.mode, s.q, s.dq, s.ddq) for s in samples])
    nrm = np.linalg.norm(Y, axis=0)
    zero_cols = int(np.sum(nrm == 0))
    sv = np.linalg.svd(Y / np.where(nrm > 0, nrm, 1.0), compute_uv=False)
    sv = sv / sv[0]
    # Complex-free double evaluation: a dependent column would show up at
    # ~1e-15; genuine directions of this mechanism are >= 1e-3 (the reference
    # gap is 1e-16 vs 0.3).  1e-8 splits the two.
    rank = int(np.sum(sv > 1e-8))
    ref_rank, ref_sv = R.base_parameter_count(p, rng, nstates=20)
    tally.ok("prop: regressor full column rank", rank == fb.ntheta and zero_cols == 0, f"{len(samples)} states",
             float(sv[-1]), f"rank {rank} of {fb.ntheta} columns ({zero_cols} zero), s/s0 = {sv}")
    tally.ok("prop: NTHETA minimal (= ref rank)", fb.ntheta == ref_rank, "reference standard regressor",
             0.0, f"NTHETA = {fb.ntheta} but the reference finds {ref_rank} identifiable combinations")
    return rank, ref_rank, float(sv[-1])


# ----------------------------------------------------------------------------- status codes
_GOOD_INPUTS = {"mode": 1, "phi": 0.1}


def _arg_value(name, p, q, n=32):
    if name in ("p", "p_hat"):
        return np.array(p, float)
    if name in ("q", "q_des"):
        return np.array(q, float)
    if name in ("Kp", "Kv", "P", "Ks"):
        return np.array([10.0, 10.0] + [0.0] * (n - 2))
    a = np.zeros(n)
    a[:2] = 0.3
    return a


def _call_raw(fb, fn, p, q, mode=1, override=None):
    """Call ``fn`` (meta entry) by ctypes; ``override`` maps arg name -> value
    (None = NULL pointer).  Returns the status."""
    override = override or {}
    args, keep = [], []
    for a in fn["args"]:
        nm, ct = a["name"], a["ctype"]
        if nm in override:
            v = override[nm]
            if v is None:
                args.append(None)
                continue
        elif ct == "int":
            v = mode
        elif ct == "double":
            v = _GOOD_INPUTS.get(nm, 0.1)
        else:
            v = _arg_value(nm, p, q)
        if ct == "int":
            args.append(int(v))
        elif ct == "double":
            args.append(ctypes.c_double(v))
        else:
            buf = np.zeros(64)
            vv = np.asarray(v, float).ravel()
            buf[:vv.size] = vv
            keep.append(buf)
            args.append(buf.ctypes.data_as(ctypes.POINTER(ctypes.c_double)))
    return int(getattr(fb.lib, fn["name"])(*args))


def check_status_codes(fb, tally, boundary_p):
    """Error paths return the documented status, never crash."""
    codes = fb.status_codes
    q_ok = np.array([math.pi / 8, 0.0])
    # a configuration of the boundary set where the loop cannot close
    q_bad = None
    for a in np.linspace(-math.pi, math.pi, 73):
        for b in np.linspace(-math.pi, math.pi, 73):
            if not R.assembles(boundary_p, a, b):
                q_bad = np.array([a, b])
                break
        if q_bad is not None:
            break
    for fn in fb.meta["functions"]:
        names = [a["name"] for a in fn["args"]]
        name = fn["name"]
        p = R.TABLE1
        st = _call_raw(fb, fn, p, q_ok)
        tally.ok("status: OK at valid input", st == 0, name, 0.0, f"status {st} ({fb.status_message(st)})")
        out = [a["name"] for a in fn["args"] if a["ctype"] == "double *"]
        if out and "ERR_NULL_POINTER" in codes:
            st = _call_raw(fb, fn, p, q_ok, override={out[0]: None})
            tally.ok("status: NULL output", st == codes["ERR_NULL_POINTER"], name, 0.0, f"got {st}")
        if "p" in names or "p_hat" in names:
            pn = "p" if "p" in names else "p_hat"
            bad = p.copy()
            bad[0] = math.nan
            if "ERR_NONFINITE_INPUT" in codes or "ERR_INVALID_PARAMETERS" in codes:
                st = _call_raw(fb, fn, p, q_ok, override={pn: bad})
                tally.ok("status: NaN parameter", st in (codes.get("ERR_NONFINITE_INPUT"),
                                                         codes.get("ERR_INVALID_PARAMETERS")), name, 0.0, f"got {st}")
            neg = p.copy()
            neg[2] = -0.25
            if "ERR_INVALID_PARAMETERS" in codes:
                st = _call_raw(fb, fn, p, q_ok, override={pn: neg})
                tally.ok("status: negative length", st == codes["ERR_INVALID_PARAMETERS"], name, 0.0, f"got {st}")
        if "mode" in names and "ERR_INVALID_MODE" in codes:
            for m in (0, 2, -3):
                st = _call_raw(fb, fn, p, q_ok, override={"mode": m})
                tally.ok("status: invalid mode", st == codes["ERR_INVALID_MODE"], f"{name} mode={m}", 0.0,
                         f"got {st}")
        if "ERR_INVALID_GAIN" in codes:
            for g in ("Kp", "Kv", "P", "Ks"):
                if g in names:
                    st = _call_raw(fb, fn, p, q_ok, override={g: [-1.0, 1.0]})
                    tally.ok("status: negative gain", st == codes["ERR_INVALID_GAIN"], f"{name} {g}", 0.0,
                             f"got {st}")
            if "phi" in names:
                st = _call_raw(fb, fn, p, q_ok, override={"phi": -0.1})
                tally.ok("status: negative gain", st == codes["ERR_INVALID_GAIN"], f"{name} phi", 0.0, f"got {st}")
        if "dq" in names and "ERR_NONFINITE_INPUT" in codes:
            st = _call_raw(fb, fn, p, q_ok, override={"dq": [0.0, math.inf]})
            tally.ok("status: non-finite dq", st == codes["ERR_NONFINITE_INPUT"], name, 0.0, f"got {st}")
        if "q" in names:
            if "ERR_NONFINITE_INPUT" in codes:
                st = _call_raw(fb, fn, p, [math.nan, 0.0])
                tally.ok("status: NaN q", st == codes["ERR_NONFINITE_INPUT"], name, 0.0, f"got {st}")
            if q_bad is not None and "ERR_NOT_ASSEMBLED" in codes:
                st = _call_raw(fb, fn, boundary_p, q_bad)
                tally.ok("status: not assembled", st == codes["ERR_NOT_ASSEMBLED"], name, 0.0, f"got {st}")


# ----------------------------------------------------------------------------- driver
def run(fb, seed=SEED, n_per_mode=50, status=True, out=print, n_random=4, n_boundary=2):
    """Run every check on ``fb`` (a :class:`sim.binding.FiveBar`).

    Returns (passed, report) where report holds the worst errors.
    """
    rng = np.random.default_rng(seed)
    tally = Tally()
    sets = parameter_sets(rng, n_random=n_random, n_boundary=max(1, n_boundary))
    samples = []
    for label, p in sets:
        samples += sample_states(rng, p, n_per_mode, label)
    stats = {}
    try:
        stats = compare_functions(fb, samples, tally, rng)
        rank = check_regressor_rank(fb, rng, tally, R.TABLE1)
        if status and hasattr(fb, "lib"):
            check_status_codes(fb, tally, dict(sets)["boundary0"])
    except Exception as exc:  # noqa: BLE001 - any library error fails the gate, with its message
        tally.fail(f"exception: {type(exc).__name__}: {exc}")
        rank = None
    out(tally.table())
    if stats:
        out(f"Table 1 mass-matrix eigenvalue bounds over the sampled states: "
            f"d_m = {stats['d_m']:.6e}, d_M = {stats['d_M']:.6e} kg m^2")
    report = {
        "gate": {
            "seed": seed,
            "tolerance_rel": TOLERANCE_REL,
            "states": len(samples),
            "parameter_sets": [label for label, _ in sets],
            "checks": {k: {kk: vv for kk, vv in v.items()} for k, v in tally.rows.items()},
            "worst_rel": max((v["max_rel"] for v in tally.rows.values() if v["kind"] == "compare"), default=0.0),
            "regressor_rank": rank,
            "table1_d_m": stats.get("d_m"),
            "table1_d_M": stats.get("d_M"),
        }
    }
    return (not tally.failures), report, tally


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lib", required=True)
    ap.add_argument("--generated", required=True)
    ap.add_argument("--stamp", required=True)
    ap.add_argument("--seed", type=int, default=SEED)
    ap.add_argument("--states", type=int, default=50, help="states per mode per parameter set")
    args = ap.parse_args(argv)

    stamp = Path(args.stamp)
    if stamp.exists():
        stamp.unlink()  # never leave a stale stamp behind, whatever happens next

    from sim.binding import FiveBar
    from sim.stamp import write_stamp

    t0 = time.perf_counter()
    try:
        fb = FiveBar(args.lib, Path(args.generated) / "fivebar_meta.json")
    except Exception as exc:  # noqa: BLE001
        print(f"gate: cannot load {args.lib}: {exc}", file=sys.stderr)
        return 2
    passed, report, tally = run(fb, seed=args.seed, n_per_mode=args.states)
    dt = time.perf_counter() - t0
    if not passed:
        print(f"\nGATE FAILED ({len(tally.failures)} failing checks, {dt:.1f} s); first ones:", file=sys.stderr)
        for f in tally.failures[:15]:
            print("  " + f, file=sys.stderr)
        print(f"no stamp written; {stamp} removed if it existed", file=sys.stderr)
        return 1
    report["gate"]["seconds"] = round(dt, 2)
    write_stamp(report, args.generated, stamp)
    print(f"\ngate passed in {dt:.1f} s; stamp written to {stamp}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
