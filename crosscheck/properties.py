"""Checks of Sec. 2.3.2 (properties (a)-(f) of the model) and of the Appendix ((A1), (A2)).

Properties (a), (c), (d) are bounds the paper states without numbers; they
are estimated on the grid of :mod:`crosscheck.inertia` for Tables 1 and 2.
"""

from __future__ import annotations

import math

import numpy as np

from . import finite_diff as fd
from . import verdict as V
from .core import Check, Part, fmt, fmt_err, register
from .dynamics import skew_defect
from .inertia import grid_states, grid_words, table_bounds
from .kinematics import singular_parameters, stretched_configuration


def grids(ctx) -> dict:
    """{table label: its grid states}, built once per context."""
    return ctx.memo("grids", lambda: {label: grid_states(ctx, label) for label in ctx.tables})


class _Claim(Check):
    """A property verified on sampled states and on grids of Tables 1 and 2; it holds (with its condition).

    ``{grid}`` in :attr:`compared` is replaced by how the grid of :func:`grids` samples.
    """

    def evaluate(self, ctx, states) -> dict:
        raise NotImplementedError

    def run(self, ctx, states):
        res = {"status": V.AGREES, "compared": self.compared.format(grid=grid_words(ctx)), "method": "numeric",
               "worst_discrepancy": None,
               "states": len(states)}
        res.update(self.evaluate(ctx, states))
        return res


@register
class PropA(_Claim):
    id = "property-a"
    compared = ("symmetry and eigenvalues of the model's D at the sampled states; its eigenvalue bounds d_m, d_M "
                "for Tables 1 and 2 by the project's one definition, verify.inertia_bounds (bounds_on_grid says how "
                "it sampled); D near the stretched singularity of a parameter set that reaches it")
    condition = ("bounded only where the workspace avoids the singularities of A34 (true for Tables 1 and 2, see "
                 "singularity-remark); the Appendix's reason is wrong: D contains A34^-1, i.e. 1/sin(q4 - q3), "
                 "not only sines and cosines, and grows without bound near a singular configuration")
    finding_agree = "holds for the paper's machine; boundedness needs a singularity-free workspace"

    def evaluate(self, ctx, states):
        asym, lam_min = 0.0, math.inf
        for st in states:
            D = st.t["D"]
            asym = max(asym, abs(D[0, 1] - D[1, 0]))
            lam_min = min(lam_min, float(np.linalg.eigvalsh(D)[0]))
        bounds = {}
        for label in ctx.tables:
            b = table_bounds(ctx, label)
            bounds[label] = {"d_m": fmt(b["d_m"], 4), "d_M": fmt(b["d_M"], 4), "sampling": b["sampling"]}
        p_sing = singular_parameters(ctx)
        q1s = stretched_configuration(ctx, p_sing)[0]
        near = {}
        for eps in (1e-2, 1e-4, 1e-6):
            st = ctx.state(p_sing, 1, (q1s - eps, 0.0))
            near[f"q1* - {eps:g}"] = fmt(float(np.linalg.eigvalsh(st.t["D"])[1]), 4)
        return {"max_asymmetry": fmt_err(asym), "min_eigenvalue_sampled": fmt(lam_min, 4),
                "bounds_on_grid": bounds, "largest_eigenvalue_near_singularity": near}


@register
class PropB(_Claim):
    id = "property-b"
    compared = ("Qdot^T (Ddot - 2C) Qdot with the model's (Christoffel) C and with (26)'s C; x^T (Ddot - 2C) x for "
                "random x with both")
    condition = ("as printed (along Qdot12) it holds for any C with the right C Qdot12, (26)'s included; "
                 "skew-symmetry of Ddot - 2C for arbitrary vectors, which the proof of Theorem 1 uses with s, holds "
                 "only for the Christoffel C")
    finding_agree = "holds along Qdot12; skew-symmetry needs the Christoffel C, not (26)'s"
    SEED = 7

    def evaluate(self, ctx, states):
        rng = np.random.default_rng(self.SEED)
        w = {"model C, along qdot": 0.0, "(26) C, along qdot": 0.0, "model C, arbitrary x": 0.0,
             "(26) C, arbitrary x": 0.0}
        for st in states:
            dq = np.array(st.dq)
            x = rng.uniform(-1, 1, 2)
            C26 = ctx.ev(ctx.eq("(26)", "C"), st)
            sc = max(float(np.max(np.abs(st.t["Ddot"]))), V.TINY)
            for name, C in (("model C", st.t["C"]), ("(26) C", C26)):
                w[f"{name}, along qdot"] = max(w[f"{name}, along qdot"], abs(skew_defect(st.t["Ddot"], C, dq))
                                               / (sc * (dq @ dq)))
                w[f"{name}, arbitrary x"] = max(w[f"{name}, arbitrary x"], abs(skew_defect(st.t["Ddot"], C, x))
                                                / (sc * (x @ x)))
        return {"relative_defect": {k: fmt_err(v) for k, v in w.items()}}


@register
class PropC(_Claim):
    id = "property-c"
    compared = "max ||C qdot|| / ||qdot||^2 over {grid}, for Tables 1 and 2 (unit qdot in 16 directions)"
    condition = "same as property (a): finite where the workspace avoids the singularities of A34"
    finding_agree = "holds for the paper's machine (C qdot is quadratic in qdot with bounded coefficients)"
    DIRECTIONS = 16

    def evaluate(self, ctx, states):
        fn = ctx.lambdify_model("coriolis", lambda m: m.physical(m.dynamics.coriolis_matrix))
        out = {}
        dirs = [(math.cos(a), math.sin(a)) for a in (2 * math.pi * k / self.DIRECTIONS for k in range(self.DIRECTIONS))]
        for label, gs in grids(ctx).items():
            d = 0.0
            for s in gs:
                for u in dirs:
                    vals = list(s.p) + [*s.q, *s.q34, *u, 0.0, 0.0, 0.0, 0.0]
                    Cu = np.array(fn(*vals), dtype=float) @ np.array(u)
                    d = max(d, float(np.linalg.norm(Cu)))
            out[label] = fmt(d, 4)
        return {"d_estimate": out}


@register
class PropD(_Claim):
    id = "property-d"
    compared = "max ||G|| over {grid}, for Tables 1 and 2"
    condition = "same as property (a): G contains A34^-1"
    finding_agree = "holds for the paper's machine"

    def evaluate(self, ctx, states):
        return {"d_g_estimate": {label: fmt(max(float(np.linalg.norm(s.t["G"])) for s in gs), 4)
                                 for label, gs in grids(ctx).items()}}


# ================================================================ property (e): passivity
PASSIVITY = dict(set="Table 1", mode=1, q0=(math.pi / 8, 0.0), damping=0.05, T=0.5, dt=1e-3)


def passivity_run(ctx, fb=None):
    """Table 1, mode +1, from rest at q = (pi/8, 0), tau = -b qdot (a damper).

    RK4 on the model's forward dynamics (or the C library's, if ``fb`` is given); returns
    (int_0^T qdot^T tau du, H(T) - H(0), H(0)).
    """
    c = PASSIVITY
    p, mode, b, dt = ctx.tables[c["set"]], c["mode"], c["damping"], c["dt"]

    def f(x):
        q, dq = x[:2], x[2:4]
        tau = -b * dq
        if fb is not None:
            ddq = fb.forward_dynamics(np.array(p), mode, q, dq, tau)
        else:
            st = ctx.state(p, mode, q, dq)
            ddq = np.linalg.solve(st.t["D"], tau - st.t["C"] @ dq - st.t["G"].ravel())
        return np.concatenate([dq, ddq, [dq @ tau]])

    def H(x):
        if fb is not None:
            e = fb.energy(np.array(p), mode, x[:2], x[2:4])
            return float(e[0] + e[1])
        st = ctx.state(p, mode, x[:2], x[2:4])
        return float(st.t["K"][0, 0] + st.t["P"][0, 0])

    x = np.array([*c["q0"], 0.0, 0.0, 0.0])
    H0 = H(x)
    for _ in range(int(round(c["T"] / dt))):
        k1 = f(x)
        k2 = f(x + dt / 2 * k1)
        k3 = f(x + dt / 2 * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return float(x[4]), H(x) - H0, H0


@register
class PropE(Check):
    id = "property-e"
    compared = ("int_0^t qdot^T tau du along a simulated motion: Table 1, mode +1, from rest at q = (pi/8, 0) "
                "under a damper tau = -0.05 qdot, t = 0.5 s (RK4, dt = 1 ms)")
    corrected = ("int_0^t qdot^T tau du = H(t) - H(0) >= -H(0) with H = K + P and P offset so that H >= 0 "
                 "(passive with the storage function H, bias beta = H(0) - min H), as the Appendix derives")
    finding_disagree = ("'>= 0' is false: a damper does negative work while gravity moves the machine from rest; "
                        "the bound is -H(0) (with the potential offset so that H >= 0), as the Appendix itself shows")
    library = "forward_dynamics"

    def run(self, ctx, states):
        work, dH, H0 = ctx.memo("passivity", lambda: passivity_run(ctx))
        c = PASSIVITY
        return {"status": V.passivity_verdict(work), "compared": self.compared, "method": "simulation",
                "worst_discrepancy": None,
                "energy_balance_error": fmt_err(abs(work - dH) / max(abs(dH), V.TINY)),
                "counterexample": {"state": {"set": c["set"], "mode": c["mode"], "q0": [fmt(c["q0"][0]), c["q0"][1]],
                                             "dq0": [0.0, 0.0], "tau": f"-{c['damping']:g} qdot", "t": c["T"],
                                             "dt": c["dt"]},
                                   "quantity": "int_0^t qdot^T tau du", "printed": ">= 0", "correct": fmt(work, 5),
                                   "H(t) - H(0)": fmt(dH, 5), "-H(0)": fmt(-H0, 5)}}

    def recheck(self, ctx, cex, fb=None):
        work, dH, _ = passivity_run(ctx, fb)
        return work, dH


@register
class PropF(_Claim):
    id = "property-f"
    compared = ("the model's regressor Y(q, qdot, qddot) (independent of masses and inertias) times the base "
                "parameters theta(p) vs D qddot + C qdot + G at every sampled state")
    condition = ("linear in the base inertial parameters (J_i = I_i + m_i Lc_i^2, m_i Lc_i, m_i, regrouped) with "
                 "the lengths known, not in the physical m_i, Lc_i, I_i; Theta, W, W0 are not defined in the paper")
    finding_agree = "holds (linearity in the 7 base parameters)"

    def evaluate(self, ctx, states):
        w = 0.0
        for st in states:
            tau = st.t["Y"] @ st.t["theta"].ravel()
            w = max(w, float(np.max(np.abs(tau - st.t["tau"].ravel()))) / max(float(np.max(np.abs(st.t["tau"]))),
                                                                               V.TINY))
        m = ctx.model
        inertial = set(ctx.meta.with_role("offset", "mass", "inertia"))
        free = {s for s in m.base.regressor.free_symbols if str(s) in inertial}
        return {"worst_discrepancy": fmt_err(w), "regressor_depends_on_inertial_parameters": bool(free),
                "n_base_parameters": int(m.base.theta_std.shape[0])}


# ================================================================ Appendix
@register
class A1(Check):
    id = "(A1)"
    compared = "Qd^T (D Qdd + 1/2 Ddot Qd + dP/dQ) vs dH/dt by central differences along q(t) = q + qd t + qdd t^2/2"
    tol = V.TOL_FD
    finding_agree = "right"

    def parts(self, ctx, st):
        t = st.t
        dq, ddq = np.array(st.dq), np.array(st.ddq)
        val = float(dq @ (t["D"] @ ddq + 0.5 * t["Ddot"] @ dq + t["G"].ravel()))
        return [Part("dH/dt", val, fd.dH_dt(ctx, st))]


@register
class A2(Check):
    id = "(A2)"
    compared = "Qd^T (D Qdd + C Qd + dP/dQ) vs Qd^T tau with tau the model's inverse dynamics"
    finding_agree = "right; together with (A1) and property (b) it gives dH/dt = Qd^T tau"
    library = "inverse_dynamics"

    def parts(self, ctx, st):
        t = st.t
        dq, ddq = np.array(st.dq), np.array(st.ddq)
        return [Part("Qd^T tau", float(dq @ (t["D"] @ ddq + t["C"] @ dq + t["G"].ravel())),
                     float(dq @ t["tau"].ravel()))]

