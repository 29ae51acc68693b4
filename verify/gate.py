"""The verification gate: a compiled library against the independent reference.

    hmgen verify --mechanism NAME [--lib F] [--generated DIR] [--stamp F] [--params F ...]
    (also python -m hmgen.verify, python -m hmgen.verify.gate)

Paths default to ``codegen.cbuild.paths(NAME)``; parameter files to the
``params/*.toml`` that declare ``mechanism = "NAME"``.  The gate compares
every exported function with :mod:`verify.reference` at seeded random
consistent states (both assembly modes; the given parameter files, sets
drawn around the first, and sets whose loop does not close everywhere),
checks the structural identities on the C alone and the status codes of
the error paths, prints a table and, only if everything passes, writes the
stamp.  Any existing stamp is removed first, so a failing or crashing gate
never leaves one behind.  Exit status: 0 passed, 1 failed, 2 usage error.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

from . import batch as B
from . import forms as F
from . import parameters as P
from .inertia_bounds import DEFAULT_GRID, inertia_bounds
from .library import StatusError
from .machine import geometric_parameters
from .reference import RANK_GAP, NotAssembled, Reference, Singular, kinematics, solve
from .sampling import MIN_MEASURE, TOLERANCE_REL, base_parameter_count, sample_states, wrap

EPS = np.finfo(float).eps
SEED = 20060601


class Tally:
    """Results, in three kinds kept apart in the table (issue #12):

    * ``error``: normwise error of a C output against the reference or an
      identity, worst absolute and relative over the states;
    * ``check``: a pass/fail property or status code, counted;
    * ``figure``: a number worth printing that is not an error (a singular
      value, an eigenvalue bound, a residual in metres).
    """

    def __init__(self):
        self.rows: dict[str, dict] = {}
        self.failures: list[str] = []

    def _row(self, name, kind):
        return self.rows.setdefault(name, {"kind": kind, "states": 0, "failed": 0, "max_abs": 0.0, "max_rel": 0.0,
                                           "worst_at": ""})

    def add(self, name, actual, expected, scale, where, rtol=TOLERANCE_REL):
        a, e = np.asarray(actual, float), np.asarray(expected, float)
        err = float(np.max(np.abs(a - e))) if a.size and np.all(np.isfinite(a)) else (0.0 if not a.size else math.inf)
        rel = err / scale if scale > 0 else (0.0 if err == 0 else math.inf)
        r = self._row(name, "error")
        r["states"] += 1
        r["max_abs"] = max(r["max_abs"], err)
        if rel >= r["max_rel"]:
            r["max_rel"], r["worst_at"] = rel, where
        if not rel <= rtol:
            r["failed"] += 1
            self.fail(f"{name} at {where}: rel error {rel:.3e} > {rtol:g}\n"
                      f"    C   = {np.array2string(a.ravel(), precision=15)}\n"
                      f"    ref = {np.array2string(e.ravel(), precision=15)}")

    def ok(self, name, passed, where, message=""):
        r = self._row(name, "check")
        r["states"] += 1
        if not passed:
            r["failed"] += 1
            r["worst_at"] = r["worst_at"] or where
            self.fail(f"{name} at {where}: {message}")

    def figure(self, name, value, note="", worst=max):
        r = self.rows.get(name)
        if r is None or worst(value, r["value"]) != r["value"]:
            self.rows[name] = {"kind": "figure", "value": float(value), "note": note}

    def fail(self, msg):
        if len(self.failures) < 200:
            self.failures.append(msg)

    def table(self) -> str:
        rows = self.rows.items()
        L = [f"Errors of the C against the reference (normwise; relative = error / sum of term magnitudes; "
             f"tolerance {TOLERANCE_REL:g})",
             f"  {'check':40s} {'states':>7s} {'worst abs':>11s} {'worst rel':>11s}"]
        L += [f"  {n:40s} {r['states']:7d} {r['max_abs']:11.3e} {r['max_rel']:11.3e}"
              for n, r in rows if r["kind"] == "error"]
        L += ["Properties and error paths (pass/fail)", f"  {'check':40s} {'passed':>15s}"]
        L += [f"  {n:40s} {r['states'] - r['failed']:7d} of {r['states']:<5d}" + (f"  first failure: {r['worst_at']}"
                                                                                   if r["failed"] else "")
              for n, r in rows if r["kind"] == "check"]
        L += ["Figures (not errors)"]
        L += [f"  {n:40s} {r['value']:11.4e}  {r['note']}" for n, r in rows if r["kind"] == "figure"]
        return "\n".join(L)


def _where(s):
    f = lambda v: ",".join(f"{x:.6f}" for x in v)  # noqa: E731
    return f"{s.label} mode={s.mode:+d} q=({f(s.q)}) dq=({f(s.dq)})"


def _l1(x):
    return float(np.sum(np.abs(x)))


def _inertial_mask(meta):
    """True for parameters that only weight the dynamics (never positions)."""
    geo = geometric_parameters(meta)
    grav = meta["mechanism"]["gravity"]["parameter"]
    return np.array([s["name"] not in geo and s["name"] != grav for s in meta["parameters"]])


# ----------------------------------------------------------------------------- per-function checks
def _cross(a, b):
    return float(a[0] * b[1] - a[1] * b[0])


def ik_geometry(ref, p, mode, q):
    """From the reference's own positions at a consistent state: the output
    point X, and per IK chain (meta "inverse_kinematics") the branch sign
    (+1: the elbow left of ground pivot -> X), the |sin| at the elbow, the
    elbow and the coupler length."""
    M = ref.machine(p)
    qf, _, _ = solve(M, int(mode), np.asarray(q, float))
    pts = kinematics(M, qf).points
    X = pts[ref.meta["output"]["point"]][0]
    out = []
    for c in ref.meta["inverse_kinematics"]["chains"]:
        G, E = np.array(M.ground[c["ground"]]), pts[c["elbow"]][0]
        a, b = E - G, X - E
        out.append({"branch": 1.0 if _cross(X - G, a) > 0 else -1.0, "elbow": E, "coupler_length": float(np.hypot(*b)),
                    "measure": abs(_cross(a, b)) / (np.hypot(*a) * np.hypot(*b))})
    return X, out


def servo_inputs(meta, fname, branch, q) -> dict:
    """The servo form's branch and CV-angle inputs (named in meta's
    "servo_functions") from the full branch signs and q."""
    r = meta["inverse_kinematics"]["servo_functions"][fname]
    k, sv = meta["q_ind"].index(r["cv"]), meta["q_ind"].index(r["servo"])
    return {r["branch_arg"]: np.asarray(branch, float)[sv:sv + 1], r["cv_arg"]: np.asarray(q, float)[k:k + 1]}


def check_inverse_kinematics(lib, ref, s, tally, w, have, checked):
    """IK(FK(q)) = q on q's own branch, FK(IK(P)) = P on every branch (the
    reference's forward kinematics), and the servo angle with the CV angle
    given, with its gap, against the reference's geometry."""
    meta = ref.meta
    nq = ref.nq
    X, chains = ik_geometry(ref, s.p, s.mode, s.q)
    L = ref.machine(s.p).length_scale
    tol = float(meta["singularity_tol"])
    if min(c["measure"] for c in chains) < 100 * tol:
        return  # an elbow nearly straight: the C may rightly refuse (the status paths check that)
    br = np.array([c["branch"] for c in chains])
    q_ik, mode_out = lib.call("inverse_kinematics", p=s.p, branch=br, target=X)
    tally.add("inverse_kinematics: IK(FK(q)) = q", wrap(q_ik - s.q), np.zeros(nq), 1.0, w)
    tally.ok("inverse_kinematics: mode_out = the state's mode", mode_out[0] == s.mode, w, f"got {mode_out}")
    for bits in range(2 ** nq):
        b = np.array([-1.0 if (bits >> i) & 1 else 1.0 for i in range(nq)])
        st, outs = lib.raw("inverse_kinematics", {"p": s.p, "branch": b, "target": X})
        if st != lib.status_codes["OK"]:
            # every chain reaches X, so only a singular assembled configuration may be refused
            tally.ok("inverse_kinematics: other branches OK or singular", st == lib.status_codes["ERR_SINGULAR"], w,
                     f"branch {b}: {lib.status_name(st)}")
            continue
        try:
            xr = ref.output(s.p, int(outs["mode_out"][0]), outs["q"], np.zeros(nq), np.zeros(nq))[0]
        except (NotAssembled, Singular):
            continue
        tally.add("inverse_kinematics: FK(IK(P)) = P, every branch", xr - X, np.zeros(2), L, w)
    checked.add("inverse_kinematics")
    for fname, roles in meta["inverse_kinematics"]["servo_functions"].items():
        if not have(fname):
            continue
        k, sv = meta["q_ind"].index(roles["cv"]), meta["q_ind"].index(roles["servo"])
        si = servo_inputs(meta, fname, br, s.q)
        q_s, gap = lib.call(fname, p=s.p, target=X, **si)
        tally.add(f"{fname}: = q_{roles['servo']} at FK(q)", wrap(q_s - s.q[sv]), np.zeros(1), 1.0, w)
        tally.add(f"{fname}: gap = 0 at FK(q)", gap, np.zeros(1), L, w)
        # a target moved off the CV side's reach by delta along the coupler: the gap says delta
        E = chains[k]["elbow"]
        delta = 0.01 * L
        X2 = X + delta * (X - E) / chains[k]["coupler_length"]
        st, outs = lib.raw(fname, {"p": s.p, "target": X2, **si})
        if st == lib.status_codes["OK"]:
            tally.add(f"{fname}: gap of a target moved by delta", outs["gap"], np.array([delta]), L, w)
        checked.add(fname)


def difference_jacobian(f, z0, rel_step=1e-5):
    """Jacobian of ``f`` at ``z0`` by central differences at two steps,
    Richardson-combined, and an estimate of its error (the spread between
    the combined and the finer difference).  The error grows where ``f``
    is strongly curved (near the assembly boundary), so callers bound the
    comparison by 1e-8 of the entries' size plus ten times the estimate; a
    wrong derivative misses by O(1)."""
    z0 = np.asarray(z0, float)
    h = rel_step * np.maximum(1.0, np.abs(z0))

    def central(c, hc):
        z1, z2 = z0.copy(), z0.copy()
        z1[c] += hc
        z2[c] -= hc
        return (np.asarray(f(z1), float) - np.asarray(f(z2), float)) / (2 * hc)

    cols, est = [], 0.0
    for c in range(z0.size):
        coarse, fine = central(c, h[c]), central(c, h[c] / 2)
        col = (4 * fine - coarse) / 3
        est = max(est, float(np.max(np.abs(col - fine))))
        cols.append(col)
    return np.column_stack(cols), est


def rk4_reference(S_at, x0, tau, h, nq):
    """One classical RK4 step of x = [q, dq] with tau held, on the
    reference's forward dynamics ``S_at(q, dq).forward_dynamics``; also the
    sum of the stage derivatives' magnitudes (for the error scale)."""
    def f(x):
        return np.concatenate([x[nq:], S_at(x[:nq], x[nq:]).forward_dynamics(tau)])

    k1 = f(x0)
    k2 = f(x0 + h / 2 * k1)
    k3 = f(x0 + h / 2 * k2)
    k4 = f(x0 + h * k3)
    return x0 + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4), sum(_l1(k) for k in (k1, k2, k3, k4))


def check_rk4(lib, ref, s, S, kw, tally, rng, w, have, checked):
    """The library's RK4 step against an RK4 on the reference's forward
    dynamics, and its Jacobian against differences of the library's step."""
    nq = ref.nq
    h = float(rng.choice([1e-3, 4e-3]))
    x0 = np.concatenate([s.q, s.dq])
    try:
        x_ref, ksum = rk4_reference(lambda q, dq: ref.state(s.p, s.mode, q, dq), x0, s.tau, h, nq)
    except (NotAssembled, Singular):
        return  # a stage left the workspace: the C refuses it too (checked in the status paths)
    Dinv = np.linalg.inv(S.D)
    scale = _l1(x0) + h * (ksum + float(np.max(np.sum(np.abs(Dinv), axis=1))) * _l1(s.tau))
    xn = lib.call("rk4_step", **kw, x=x0, h=h)
    tally.add("rk4_step vs reference RK4", xn, x_ref, scale, w)
    checked.add("rk4_step")
    if have("rk4_step_jacobian"):
        xj, J = lib.call("rk4_step_jacobian", **kw, x=x0, h=h)
        tally.add("prop: rk4_step_jacobian's x_next = rk4_step", xj, xn, scale, w)
        z0 = np.concatenate([x0, s.tau])
        Jn, est = difference_jacobian(lambda z: lib.call("rk4_step", **{**kw, "x": z[:2 * nq], "tau": z[2 * nq:]},
                                                         h=h), z0)
        jscale = float(np.max(np.abs(Jn))) or 1.0
        tally.add("rk4_step_jacobian vs central differences", J, Jn, jscale, w, rtol=1e-8 + 10 * est / jscale)
        checked.add("rk4_step_jacobian")
    check_control_steps(lib, ref, s, S, kw, tally, rng, w, have, checked, h)


# A control step is its law and the RK4 step in one call, with the law and the
# first stage in one body: the same numbers as the two calls up to round-off.
CONTROL_STEP_RTOL = 1e-14


def _law_gains(law, rng, nq, ntheta):
    if law == "computed_torque":
        return {"Kp": rng.uniform(10, 400, nq), "Kv": rng.uniform(2, 40, nq)}
    if law == "sliding_mode":
        return {"P": rng.uniform(1, 30, nq), "Ks": rng.uniform(0.01, 1.0, nq), "phi": float(rng.choice([0.0, 0.05]))}
    return {"P": rng.uniform(1, 30, nq), "KD": rng.uniform(0.1, 5.0, nq), "Gamma": rng.uniform(0.1, 2.0, ntheta)}


def check_control_steps(lib, ref, s, S, kw, tally, rng, w, have, checked, h):
    """Each <p>_control_step_<law> against <p>_<law> followed by
    <p>_rk4_step with that torque (statuses too), and its state against the
    reference's RK4 with the same torque."""
    nq = ref.nq
    x0 = np.concatenate([s.q, s.dq])
    for law in ("computed_torque", "sliding_mode", "adaptive"):
        name = f"control_step_{law}"
        if not have(name, law, "rk4_step"):
            continue
        theta = lib.call("base_parameters", **kw) if law == "adaptive" else None
        gains = _law_gains(law, rng, nq, 0 if theta is None else theta.size)
        des = {"q_des": s.q + rng.normal(0, 0.05, nq), "dq_des": s.dq + rng.normal(0, 0.5, nq),
               "ddq_des": rng.uniform(-40, 40, nq)}
        if law == "adaptive":
            des["theta_hat"] = theta * rng.uniform(0.5, 1.5, theta.size)
        if law == "sliding_mode" and gains["phi"] == 0.0:
            sv = s.dq - des["dq_des"] + gains["P"] * (s.q - des["q_des"])
            if np.min(np.abs(sv)) <= 1e-6:
                gains["phi"] = 0.05  # sgn(s) is discontinuous at s = 0
        args = {**kw, **gains, **des}
        got = _outcome(lambda: lib.call(name, **args, h=h))
        sep = _outcome(lambda: lib.call(law, **args))
        if not isinstance(sep, Exception):
            tau_sep = sep[0] if law == "adaptive" else sep
            step = _outcome(lambda: lib.call("rk4_step", **{**kw, "tau": tau_sep}, x=x0, h=h))
            sep = step if isinstance(step, Exception) else (sep, step)
        tally.ok(f"prop: {name} status = {law} then rk4_step", type(got) is type(sep), w,
                 f"{type(got).__name__} vs {type(sep).__name__}")
        checked.add(name)
        if isinstance(got, Exception) or isinstance(sep, Exception):
            continue
        (law_out, xn_sep), outs = sep, list(got)
        law_out = list(law_out) if law == "adaptive" else [law_out]
        for k, (a, b) in enumerate(zip(outs[:-1], law_out)):
            tally.add(f"prop: {name} output {k} = {law}", a, b, float(np.max(np.abs(b))) or 1.0, w,
                      rtol=CONTROL_STEP_RTOL)
        tau_sep = law_out[0]
        try:
            x_ref, ksum = rk4_reference(lambda q, dq: ref.state(s.p, s.mode, q, dq), x0, tau_sep, h, nq)
        except (NotAssembled, Singular):
            continue
        scale = _l1(x0) + h * (ksum + float(np.max(np.sum(np.abs(np.linalg.inv(S.D)), axis=1))) * _l1(tau_sep))
        tally.add(f"prop: {name} x_next = rk4_step", outs[-1], xn_sep, scale, w, rtol=CONTROL_STEP_RTOL)
        tally.add(f"{name} x_next vs reference RK4", outs[-1], x_ref, scale, w)


def _outcome(call):
    """The call's result, or the StatusError it raised."""
    try:
        return call()
    except StatusError as e:
        return e


def compare_functions(lib, ref: Reference, samples, tally: Tally, rng):
    """Every exported model function vs the reference at every sample.
    Returns the suffixes it checked."""
    fns = set(lib.functions)
    nq = ref.nq
    inertial = _inertial_mask(ref.meta)
    checked = set()
    have = lambda *names: all(n in fns for n in names)  # noqa: E731
    for s in samples:
        S = ref.state(s.p, s.mode, s.q, s.dq)
        w = _where(s)
        kw = dict(p=s.p, p_hat=s.p, mode=s.mode, q=s.q, dq=s.dq, ddq=s.ddq, tau=s.tau)
        ndq, nddq = _l1(s.dq), _l1(s.ddq)
        cdq_scale = S.dD_scale * ndq ** 2
        id_scale = S.D_scale * nddq + cdq_scale + S.G_scale
        tau_ref = S.inverse_dynamics(s.ddq)
        Lscale = S.M.length_scale

        for dep in [f for f in fns if f.startswith("dependent_")]:
            qd = lib.call(dep, **kw)
            kinds = ref.dependent_kinds(s.p)
            # angles are equal modulo 2 pi; displacements are compared in units of the length scale
            diff = np.array([wrap(c - r) if k == "angle" else (c - r) / Lscale
                             for c, r, k in zip(qd, S.q_dep, kinds)])
            tally.add(dep, diff, np.zeros_like(diff), 1.0, w)
            res = ref.closure_residual(s.p, s.q, qd)
            # q_dep carries ~eps/measure relative error; the residual sums terms of size <= length scale
            bound = 64 * EPS * Lscale / S.measure
            tally.ok("prop: C's q_dep closes the loop", res <= bound, w, f"residual {res:.3e} m > {bound:.3e} m")
            tally.figure("worst loop-closure residual [m]", res, "of the C's q_dep (bound 64 eps L / measure)")
            checked.add(dep)

        D = C = G = Dd = None
        if have("mass_matrix"):
            D = lib.call("mass_matrix", **kw)
            tally.add("mass_matrix", D, S.D, S.D_scale, w)
            tally.add("prop: D symmetric", D - D.T, np.zeros((nq, nq)), S.D_scale, w)
            ev = np.linalg.eigvalsh(0.5 * (D + D.T))
            tally.ok("prop: D positive definite", ev[0] > 0, w, f"eigenvalues {ev}")
            checked.add("mass_matrix")
        if have("coriolis_matrix"):
            C = lib.call("coriolis_matrix", **kw)
            tally.add("coriolis_matrix", C, S.C, S.dD_scale * ndq, w)
            C0 = lib.call("coriolis_matrix", **{**kw, "dq": np.zeros(nq)})
            tally.add("prop: C(q, 0) = 0", C0, np.zeros((nq, nq)), S.dD_scale, w)
            checked.add("coriolis_matrix")
        if have("gravity_vector"):
            G = lib.call("gravity_vector", **kw)
            tally.add("gravity_vector", G, S.G, S.G_scale, w)
            checked.add("gravity_vector")
        if have("mass_matrix_dot"):
            Dd = lib.call("mass_matrix_dot", **kw)
            tally.add("mass_matrix_dot", Dd, S.Ddot, S.dD_scale * ndq, w)
            checked.add("mass_matrix_dot")
        if Dd is not None and C is not None:
            x = rng.normal(size=nq)
            tally.add("prop: x'(Ddot - 2C)x = 0", float(x @ (Dd - 2 * C) @ x), 0.0,
                      3 * S.dD_scale * ndq * _l1(x) ** 2, w)
        if have("inverse_dynamics"):
            tau = lib.call("inverse_dynamics", **kw)
            tally.add("inverse_dynamics", tau, tau_ref, id_scale, w)
            if C is not None and G is not None:
                # the projected tree form at ddq = 0 against the Christoffel form
                tau0 = lib.call("inverse_dynamics", **{**kw, "ddq": np.zeros(nq)})
                tally.add("prop: C dq + G = ID(ddq = 0)", C @ s.dq + G, tau0, cdq_scale + S.G_scale, w)
            checked.add("inverse_dynamics")
        if have("forward_dynamics"):
            Dinv = np.linalg.inv(S.D)
            dinv = float(np.max(np.sum(np.abs(Dinv), axis=1)))
            ddq = lib.call("forward_dynamics", **kw)
            tally.add("forward_dynamics", ddq, S.forward_dynamics(s.tau), dinv * (_l1(s.tau) + cdq_scale + S.G_scale), w)
            if have("inverse_dynamics"):
                back = lib.call("forward_dynamics", **{**kw, "tau": tau})
                tally.add("prop: FD(ID(ddq)) = ddq", back, s.ddq, dinv * id_scale, w)
            checked.add("forward_dynamics")
        if have("energy"):
            E = lib.call("energy", **kw)
            tally.add("energy", E, [S.K, S.V], S.D_scale * ndq ** 2 + S.V_scale, w)
            checked.add("energy")
        if have("base_parameters", "regressor"):
            theta = lib.call("base_parameters", **kw)
            Y = lib.call("regressor", **kw)
            tally.add("regressor: Y theta = tau_ref", Y @ theta, tau_ref, id_scale, w)
            # Y depends on geometry and g only, never on what only weights the dynamics
            p2 = s.p.copy()
            p2[inertial] *= rng.uniform(0.3, 2.0, int(inertial.sum()))
            Y2 = lib.call("regressor", **{**kw, "p": p2})
            tally.add("prop: Y independent of inertia", Y2, Y, float(np.max(np.abs(Y))) or 1.0, w)
            checked |= {"base_parameters", "regressor"}
        if have("computed_torque"):
            Kp, Kv = rng.uniform(10, 400, nq), rng.uniform(2, 40, nq)
            q_des = s.q + rng.normal(0, 0.05, nq)
            dq_des, ddq_des = s.dq + rng.normal(0, 0.5, nq), rng.uniform(-40, 40, nq)
            a = ddq_des - Kv * (s.dq - dq_des) - Kp * (s.q - q_des)
            ct = lib.call("computed_torque", **kw, Kp=Kp, Kv=Kv, q_des=q_des, dq_des=dq_des, ddq_des=ddq_des)
            tally.add("computed_torque", ct, S.computed_torque(Kp, Kv, q_des, dq_des, ddq_des),
                      S.D_scale * _l1(a) + cdq_scale + S.G_scale, w)
            checked.add("computed_torque")
        if have("sliding_mode"):
            Pg, Ks = rng.uniform(1, 30, nq), rng.uniform(0.01, 1.0, nq)
            q_des = s.q + rng.normal(0, 0.05, nq)
            dq_des, ddq_des = s.dq + rng.normal(0, 0.5, nq), rng.uniform(-40, 40, nq)
            e, de = s.q - q_des, s.dq - dq_des
            v, dv, sv = dq_des - Pg * e, ddq_des - Pg * de, de + Pg * e
            sm_scale = S.D_scale * _l1(dv) + S.dD_scale * ndq * _l1(v) + S.G_scale + _l1(Ks)
            if np.min(np.abs(sv)) > 1e-6:  # sgn(s) is discontinuous at s = 0
                for phi in (0.0, 0.05):
                    sm = lib.call("sliding_mode", **kw, P=Pg, Ks=Ks, phi=phi, q_des=q_des, dq_des=dq_des,
                                  ddq_des=ddq_des)
                    tally.add(f"sliding_mode(phi={phi:g})", sm, S.sliding_mode(Pg, Ks, phi, q_des, dq_des, ddq_des),
                              sm_scale, w)
            checked.add("sliding_mode")
        if have("regressor_sl", "base_parameters"):
            v, dv = s.dq + rng.normal(0, 1.0, nq), rng.uniform(-40, 40, nq)
            theta = lib.call("base_parameters", **kw)
            Ysl = lib.call("regressor_sl", **kw, v=v, dv=dv)
            sl_scale = S.D_scale * _l1(dv) + S.dD_scale * ndq * _l1(v) + S.G_scale
            tally.add("regressor_sl: Y theta = D dv + C v + G", Ysl @ theta, S.D @ dv + S.C @ v + S.G, sl_scale, w)
            if have("regressor"):
                Y = lib.call("regressor", **kw)
                tally.add("prop: regressor_sl(v = dq, dv = ddq) = regressor",
                          lib.call("regressor_sl", **kw, v=s.dq, dv=s.ddq), Y, float(np.max(np.abs(Y))) or 1.0, w)
            checked.add("regressor_sl")
            if have("adaptive"):
                Pg, KD = rng.uniform(1, 30, nq), rng.uniform(0.1, 5.0, nq)
                Gam = rng.uniform(0.1, 2.0, theta.size)
                th_hat = theta * rng.uniform(0.5, 1.5, theta.size)
                q_des = s.q + rng.normal(0, 0.05, nq)
                dq_des, ddq_des = s.dq + rng.normal(0, 0.5, nq), rng.uniform(-40, 40, nq)
                e, de = s.q - q_des, s.dq - dq_des
                v, dv, sv = dq_des - Pg * e, ddq_des - Pg * de, de + Pg * e
                Yr = lib.call("regressor_sl", **kw, v=v, dv=dv)
                tau_a, thd = lib.call("adaptive", **kw, P=Pg, KD=KD, Gamma=Gam, theta_hat=th_hat, q_des=q_des,
                                      dq_des=dq_des, ddq_des=ddq_des)
                ysc = float(np.max(np.abs(Yr))) or 1.0
                tally.add("adaptive: tau = Y theta_hat - KD s", tau_a, Yr @ th_hat - KD * sv,
                          ysc * _l1(th_hat) + _l1(KD * sv), w)
                tally.add("adaptive: theta_hat' = -Gamma Y^T s", thd, -Gam * (Yr.T @ sv),
                          ysc * _l1(Gam) * _l1(sv), w)
                # with the true theta the adaptive law is the reference's D dv + C v + G - KD s
                tau_true, _ = lib.call("adaptive", **kw, P=Pg, KD=KD, Gamma=Gam, theta_hat=theta, q_des=q_des,
                                       dq_des=dq_des, ddq_des=ddq_des)
                tally.add("adaptive(theta) vs reference", tau_true, S.D @ dv + S.C @ v + S.G - KD * sv,
                          S.D_scale * _l1(dv) + S.dD_scale * ndq * _l1(v) + S.G_scale + _l1(KD * sv), w)
                checked.add("adaptive")
        for jname, base_fn, third in (("inverse_dynamics_jacobian", "inverse_dynamics", "ddq"),
                                      ("forward_dynamics_jacobian", "forward_dynamics", "tau")):
            if have(jname, base_fn):
                J = lib.call(jname, **kw)
                z0 = np.concatenate([s.q, s.dq, kw[third]])
                def base(z):
                    return lib.call(base_fn, **{**kw, "q": z[:nq], "dq": z[nq:2 * nq], third: z[2 * nq:]})

                Jn, est = difference_jacobian(base, z0)
                jscale = float(np.max(np.abs(Jn))) or 1.0
                tally.add(f"{jname} vs central differences", J, Jn, jscale, w, rtol=1e-8 + 10 * est / jscale)
                # The velocity block is exact: C(q, dq) dq is quadratic in dq with the symmetric
                # Christoffel symbols, so d(C dq)/d dq = 2 C (and FD's block is -D^-1 2 C).
                twoC = 2 * S.C if base_fn == "inverse_dynamics" else -np.linalg.solve(S.D, 2 * S.C)
                tally.add(f"prop: {jname}'s velocity block = " + ("2C" if base_fn == "inverse_dynamics" else "-D^-1 2C"),
                          J[:, nq:2 * nq], twoC, max(float(np.max(np.abs(twoC))), 1e-300), w)
                blk = S.D if base_fn == "inverse_dynamics" else np.linalg.inv(S.D)
                tally.add(f"prop: {jname}'s last block = " + ("D" if base_fn == "inverse_dynamics" else "D^-1"),
                          J[:, 2 * nq:], blk, float(np.max(np.abs(blk))), w)
                checked.add(jname)
        if have("rk4_step"):
            check_rk4(lib, ref, s, S, kw, tally, rng, w, have, checked)
        if have("inverse_kinematics"):
            check_inverse_kinematics(lib, ref, s, tally, w, have, checked)
        if have("output_kinematics"):
            x, v, a, J = lib.call("output_kinematics", **kw)
            xr, vr, ar, Jr = ref.output(s.p, s.mode, s.q, s.dq, s.ddq)
            L = ref.machine(s.p).length_scale
            jscale = max(float(np.max(np.abs(Jr))), 1e-300)
            tally.add("output_kinematics: position", x, xr, L, w)
            tally.add("output_kinematics: velocity", v, vr, jscale * ndq, w)
            tally.add("output_kinematics: acceleration", a, ar, jscale * nddq + L * ndq ** 2, w)
            tally.add("output_kinematics: Jacobian", J, Jr, jscale, w)
            checked.add("output_kinematics")
            if have("output_force"):
                F = rng.uniform(-100.0, 100.0, 2)
                te = lib.call("output_force", **kw, F=F)
                tally.add("output_force: J^T F", te, Jr.T @ F, jscale * _l1(F), w)
                # power: the generalized force does the work of F on the output's velocity
                tally.add("prop: tau_ext . dq = F . v", te @ s.dq, F @ vr, jscale * _l1(F) * ndq, w)
                checked.add("output_force")
    return checked


def check_regressor_rank(lib, ref: Reference, rng, tally: Tally, p, n=30):
    """The library's regressor stacked over many states has full column
    rank, and NTHETA equals the reference's count of identifiable
    combinations of the standard parameters."""
    samples = sample_states(ref, rng, p, (n + 1) // 2, "rank", min_measure=0.2)
    Y = np.vstack([lib.call("regressor", p=s.p, mode=s.mode, q=s.q, dq=s.dq, ddq=s.ddq) for s in samples])
    nrm = np.linalg.norm(Y, axis=0)
    zero_cols = int(np.sum(nrm == 0))
    sv = np.linalg.svd(Y / np.where(nrm > 0, nrm, 1.0), compute_uv=False)
    sv = sv / sv[0]
    rank = int(np.sum(sv > RANK_GAP))
    ref_rank, ref_sv = base_parameter_count(ref, p, rng, nstates=n)
    tally.ok("prop: regressor full column rank", rank == lib.ntheta and zero_cols == 0, f"{len(samples)} states",
             f"rank {rank} of {lib.ntheta} columns ({zero_cols} zero), s/s0 = {sv}")
    tally.ok("prop: NTHETA minimal (= reference rank)", lib.ntheta == ref_rank, "standard regressor",
             f"NTHETA = {lib.ntheta} but the reference finds {ref_rank} identifiable combinations, s/s0 = {ref_sv}")
    tally.figure("regressor smallest scaled singular value", float(sv[-1]),
                 f"of the C's Y over {len(samples)} states (rank threshold {RANK_GAP:g})")
    nphi = len(ref.standard_parameters(p))
    gap = float(ref_sv[ref_rank]) if ref_rank < nphi else 0.0
    tally.figure("reference rank gap s[NTHETA]/s0", gap,
                 f"first dropped singular value of the standard regressor ({nphi} standard parameters)")
    return rank, ref_rank, float(sv[-1])


# ----------------------------------------------------------------------------- status codes
def _not_assembled_q(ref, p, mode, n=73):
    """A grid q where the loop cannot close, and a q on the assembled side
    within round-off of the boundary (a singular configuration), or None."""
    half = np.array([math.pi] * ref.nq)
    rng = np.random.default_rng(1)
    good = bad = None
    for _ in range(4000):
        q = rng.uniform(-half, half)
        ok = ref.assembles(p, mode, q)
        if ok and good is None:
            good = q
        if not ok and bad is None:
            bad = q
        if good is not None and bad is not None:
            break
    if bad is None or good is None:
        return bad, None
    a, b = good, bad  # bisect the segment to the assembly boundary
    for _ in range(200):
        m = 0.5 * (a + b)
        if ref.assembles(p, mode, m):
            a = m
        else:
            b = m
        try:
            meas = ref.singularity_measure(p, mode, a)
        except (NotAssembled, Singular):
            meas = 1.0
        if meas < 1e-6 or np.max(np.abs(b - a)) < 4 * EPS:
            break
    try:
        meas = ref.singularity_measure(p, mode, a)
    except (NotAssembled, Singular):
        return bad, None
    return bad, (a if meas < 1e-2 * float(ref.meta.get("singularity_tol", 1e-4)) else None)


def check_status_codes(lib, ref: Reference, tally: Tally, p_ok, q_ok, boundary_p):
    """Error paths return the documented status, never crash."""
    codes = lib.status_codes
    nq = lib.nq
    meta = lib.meta
    roles = P.roles(meta)
    q_bad = q_sing = None
    if boundary_p is not None:
        q_bad, q_sing = _not_assembled_q(ref, boundary_p, ref.mode_values[0])
    first = lambda role: next((i for i, r in enumerate(roles) if r == role), None)  # noqa: E731
    good = {"mode": ref.mode_values[0], "phi": 0.1}
    valid_modes = set(ref.mode_values)
    # Values just outside the encoding (sign: +-1; bit mask: 0 .. 2^k - 1).
    bad_modes = [m for m in (0, 2, -3, -1, max(valid_modes) + 1) if m not in valid_modes]
    ik_at = None
    if meta.get("inverse_kinematics", {}).get("available"):
        X, chains = ik_geometry(ref, p_ok, good["mode"], q_ok)
        br = np.array([c["branch"] for c in chains])
        servo = meta["inverse_kinematics"]["servo_functions"]
        ik_at = {"target": X, "branch": br, **{f: servo_inputs(meta, f, br, q_ok) for f in servo}}
    for suffix, fn in lib.functions.items():
        args = {a["name"]: a for a in fn["args"]}
        inputs = {}
        for nm, a in args.items():
            if a["role"] == "params":
                inputs[nm] = p_ok
            elif a["role"] == "mode":
                inputs[nm] = good["mode"]
            elif a["role"] == "phi":
                inputs[nm] = good["phi"]
            elif a["role"] == "gain":
                inputs[nm] = np.full(int(a["length"]), 10.0)
            elif nm in ("q", "q_des"):
                inputs[nm] = q_ok
            elif nm == "x" and a["role"] == "state":  # [q, dq] of the RK4 step
                inputs[nm] = np.concatenate([q_ok, np.full(nq, 0.3)])
            elif ik_at is not None and nm in ik_at.get(suffix, {}):  # the servo form at q_ok's output point
                inputs[nm] = ik_at[suffix][nm]
            elif ik_at is not None and nm in ("target", "branch"):  # IK at q_ok's own output point
                inputs[nm] = ik_at[nm]
            elif a["role"] != "out":
                inputs[nm] = np.full(int(a["length"]), 0.3)
        name = fn["name"]

        def status(**over):
            null = tuple(k for k, v in over.items() if v is None)
            return lib.raw(suffix, {**inputs, **{k: v for k, v in over.items() if v is not None}}, null=null)[0]

        def expect(check, want, where, **over):
            st = status(**over)
            tally.ok(check, st in want, where, f"got {st} ({lib.status_name(st)}), want "
                     + " or ".join(lib.status_name(x) for x in want))

        expect("status: OK at valid input", (codes["OK"],), name)
        if "target" in args and "ERR_UNREACHABLE" in codes:
            far = np.array([1e3, 0.0]) * ref.machine(p_ok).length_scale
            expect("status: target out of reach", (codes["ERR_UNREACHABLE"],), name, target=far)
        outs = [nm for nm, a in args.items() if a["role"] == "out"]
        ins = [nm for nm, a in args.items() if a["ctype"] == "const double *"]
        if "ERR_NULL_POINTER" in codes:
            for nm in outs[:1] + ins[:1]:
                expect("status: NULL pointer", (codes["ERR_NULL_POINTER"],), f"{name} {nm}", **{nm: None})
        pn = next((nm for nm, a in args.items() if a["role"] == "params"), None)
        if pn and "ERR_INVALID_PARAMETERS" in codes:
            bad = p_ok.copy()
            bad[0] = math.nan
            expect("status: NaN parameter", tuple(codes[k] for k in ("ERR_NONFINITE_INPUT", "ERR_INVALID_PARAMETERS")
                                                  if k in codes), name, **{pn: bad})
            for role, sign in (("length", -1.0), ("mass", -1.0), ("inertia", -1.0)):
                i = first(role)
                if i is not None:
                    bad = p_ok.copy()
                    bad[i] = sign * (abs(bad[i]) or 1.0)
                    expect(f"status: negative {role}", (codes["ERR_INVALID_PARAMETERS"],),
                           f"{name} {meta['parameters'][i]['name']}", **{pn: bad})
        if "mode" in args and "ERR_INVALID_MODE" in codes:
            for m in bad_modes:
                expect("status: invalid mode", (codes["ERR_INVALID_MODE"],), f"{name} mode={m}", mode=m)
        if "ERR_INVALID_GAIN" in codes:
            for nm, a in args.items():
                if a["role"] == "gain":
                    g = np.full(int(a["length"]), 1.0)
                    g[0] = -1.0
                    expect("status: negative gain", (codes["ERR_INVALID_GAIN"],), f"{name} {nm}", **{nm: g})
                elif a["role"] == "phi":
                    expect("status: negative gain", (codes["ERR_INVALID_GAIN"],), f"{name} {nm}", **{nm: -0.1})
        if "ERR_NONFINITE_INPUT" in codes:
            for nm, a in args.items():
                if a["role"] == "state":
                    v = np.array(inputs[nm], float)
                    v[-1] = math.inf if nm != "q" else math.nan
                    expect("status: non-finite state", (codes["ERR_NONFINITE_INPUT"],), f"{name} {nm}", **{nm: v})
        # the configuration comes in as q, or as the first half of the RK4 state x
        cfg = next((nm for nm in ("q", "x") if nm in args and args[nm]["role"] == "state"), None)
        if cfg and pn:
            at = (lambda q: q) if cfg == "q" else (lambda q: np.concatenate([q, np.zeros(nq)]))  # noqa: E731
            if q_bad is not None and "ERR_NOT_ASSEMBLED" in codes:
                expect("status: not assembled", (codes["ERR_NOT_ASSEMBLED"],), name, **{pn: boundary_p, cfg: at(q_bad)})
            if q_sing is not None and "ERR_SINGULAR" in codes:
                # h = 0 keeps every RK4 stage at the singular configuration
                expect("status: singular configuration", (codes["ERR_SINGULAR"],), name,
                       **{pn: boundary_p, cfg: at(q_sing), **({"h": 0.0} if cfg == "x" else {})})
    return q_bad is not None, q_sing is not None


# ----------------------------------------------------------------------------- driver
def parameter_sets(ref: Reference, rng, given, n_random=4, n_boundary=2):
    """[(label, p)]: the given sets, sets drawn around the first, and sets
    whose loop does not close everywhere."""
    sets = list(given)
    return sets + P.random_sets(ref, rng, sets[0][1], n_random, n_boundary)


def run(lib, given, seed=SEED, n_per_mode=25, status=True, out=print, n_random=4, n_boundary=2,
        inertia_grid=DEFAULT_GRID):
    """Run every check on ``lib`` (a :class:`verify.library.Library` or a
    stand-in with ``meta``, ``functions``, ``call``, ``nq``, ``ntheta``).

    ``given`` is [(label, p)], at least one set.  Returns (passed, report, tally).
    """
    rng = np.random.default_rng(seed)
    ref = Reference(lib.meta)
    tally = Tally()
    report_extra: dict = {}
    sets = []
    # a compiled library: its other forms (model, bounded-stack, f32) ride along on every checked call
    forms = F.Forms(lib, tally).install() if hasattr(lib, "lib_path") else None
    try:
        sets = parameter_sets(ref, rng, given, n_random=n_random, n_boundary=n_boundary)
        samples = []
        for label, p in sets:
            samples += sample_states(ref, rng, p, n_per_mode, label)
        checked = compare_functions(lib, ref, samples, tally, rng)
        for f in sorted(set(lib.functions) - checked):
            tally.ok("every exported function checked", False, f, f"no reference check for {f}")
        tally.ok("every exported function checked", not (set(lib.functions) - checked), "all",
                 "see the failures above")
        p0 = sets[0][1]
        if "regressor" in lib.functions:
            report_extra["regressor_rank"] = check_regressor_rank(lib, ref, rng, tally, p0)[0]
        boundary = next((p for label, p in sets if label.startswith("boundary")), None)
        if boundary is None:
            report_extra["note"] = "no parameter set with an assembly boundary found: not-assembled status unchecked"
        if status and hasattr(lib, "raw"):
            s0 = sample_states(ref, rng, p0, 1, "status", min_measure=0.2)[0]
            na, sg = check_status_codes(lib, ref, tally, p0, s0.q, boundary)
            report_extra["status_not_assembled_checked"], report_extra["status_singular_checked"] = na, sg
        if hasattr(lib, "lib_path"):
            edge = None
            if boundary is not None:
                edge = (boundary, ref.mode_values[0], *_not_assembled_q(ref, boundary, ref.mode_values[0]))
            report_extra["batch_functions_checked"] = sorted(B.check(lib, tally, samples, rng, edge))
        if "mass_matrix" in lib.functions and inertia_grid:
            kinds = {b["coordinate"]: b["type"] for b in lib.meta["mechanism"]["bodies"]}
            if all(kinds[n] == "link" for n in lib.meta["q_ind"]):
                grid = inertia_grid if lib.nq <= 2 else max(8, int(round(20000 ** (1 / lib.nq))))
                mm = lambda mode, q: lib.call("mass_matrix", p=p0, mode=mode, q=q)  # noqa: E731
                b = inertia_bounds(mm, lib.nq, grid=grid, skip=(StatusError, NotAssembled, Singular),
                                   modes=ref.mode_values)
                tally.figure("d_m (smallest eigenvalue of D)", b["d_m"], f"{sets[0][0]}; {b['sampling']}")
                tally.figure("d_M (largest eigenvalue of D)", b["d_M"], f"{sets[0][0]}; same grid")
                report_extra["inertia_bounds"] = {"parameters": sets[0][0], **b}
        if forms is not None:
            report_extra["forms_checked"] = forms.report_coverage()
    except Exception as exc:  # noqa: BLE001 - any library or reference error fails the gate, with its message
        tally.fail(f"exception: {type(exc).__name__}: {exc}")
    if forms is not None:
        forms.uninstall()
    out(tally.table())
    report = {
        "gate": {
            "mechanism": lib.meta.get("prefix"),
            "seed": seed,
            "tolerance_rel": TOLERANCE_REL,
            "min_measure": MIN_MEASURE,
            "states_per_mode_per_set": n_per_mode,
            "parameter_sets": [label for label, _ in sets],
            "checks": {k: dict(v) for k, v in tally.rows.items()},
            "worst_rel": max((v["max_rel"] for v in tally.rows.values() if v["kind"] == "error"), default=0.0),
            **report_extra,
        }
    }
    return (not tally.failures), report, tally


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="hmgen verify", description=__doc__.splitlines()[0])
    ap.add_argument("--mechanism", help="registered mechanism name (default: the registry's first)")
    ap.add_argument("--lib", help="shared library (default: codegen.cbuild.paths(NAME).lib)")
    ap.add_argument("--generated", help="folder with the generated sources and meta.json")
    ap.add_argument("--stamp", help="stamp to write on success")
    ap.add_argument("--params", nargs="+", metavar="FILE",
                    help="parameter files (default: params/*.toml with mechanism = NAME)")
    ap.add_argument("--seed", type=int, default=SEED)
    ap.add_argument("--states", type=int, default=25, help="states per mode per parameter set (default %(default)s)")
    args = ap.parse_args(argv)

    from hmgen.codegen import cbuild

    from .library import Library, load_meta
    from .stamp import write_stamp

    try:
        name = args.mechanism or cbuild.default_mechanism()
        paths = cbuild.paths(name, generated=args.generated)
    except KeyError as exc:
        print(f"verify: {exc.args[0]}", file=sys.stderr)
        return 2
    lib_path = Path(args.lib) if args.lib else paths.lib
    stamp = Path(args.stamp) if args.stamp else paths.stamp
    if stamp.exists():
        stamp.unlink()  # never leave a stale stamp behind, whatever happens next
    try:
        meta = load_meta(paths.meta)
    except (OSError, ValueError) as exc:
        print(f"verify: cannot read {paths.meta}: {exc}", file=sys.stderr)
        return 2
    files = [Path(f) for f in args.params] if args.params else P.files_for(cbuild.REPO / "params", name)
    if not files:
        print(f"verify: no parameter file for {name}: none of {cbuild.REPO / 'params'}/*.toml declares "
              f'mechanism = "{name}"; give --params FILE', file=sys.stderr)
        return 2
    try:
        given = [(f.stem, P.load(f, meta)) for f in files]
    except P.ParameterFileError as exc:
        print(f"verify: {exc}", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    try:
        lib = Library(lib_path, meta)
    except (OSError, AttributeError, ValueError) as exc:
        print(f"verify: cannot load {lib_path}: {exc}", file=sys.stderr)
        return 2
    print(f"verify {name}: {lib_path} against the reference; parameter files {', '.join(map(str, files))}")
    passed, report, tally = run(lib, given, seed=args.seed, n_per_mode=args.states)
    dt = time.perf_counter() - t0
    if not passed:
        print(f"\nGATE FAILED for {name} ({len(tally.failures)} failing checks, {dt:.1f} s); first ones:",
              file=sys.stderr)
        for f in tally.failures[:15]:
            print("  " + f, file=sys.stderr)
        print(f"no stamp written; {stamp} removed if it existed", file=sys.stderr)
        return 1
    report["gate"]["seconds"] = round(dt, 2)
    report["gate"]["parameter_files"] = [str(f) for f in files]
    write_stamp(report, paths.generated, stamp)
    print(f"\ngate passed for {name} in {dt:.1f} s; stamp written to {stamp}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
