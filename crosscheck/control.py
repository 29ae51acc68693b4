"""Checks of Sec. 3: computed torque ((28), (29)), sliding mode ((30), (31)), Theorem 1 and its proof.

The sliding-mode claims are judged on many plant states (Table 1 true,
Table 2 the controller's estimate), with Vdot computed from the true
forward dynamics - no skew-symmetry is assumed, so the proof's use of it is
tested, not presupposed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace

import numpy as np
import sympy as sp

from . import paper as P
from . import verdict as V
from .core import Check, Part, State, fmt, fmt_err, fmt_signed, register
from .sampling import rounded

SEED_CTRL = 31
# Gains of the sampled controllers (diagonal, as in Sec. 4) and the sliding-mode margin eta.
GAINS = {"Kv": (10.0, 40.0), "Kp": (50.0, 100.0), "P": (100.0, 200.0), "eta": (0.4, 0.4)}
PLANT, ESTIMATE = "Table 1", "Table 2"


@dataclass(frozen=True)
class CtrlState(State):
    """A state with a desired trajectory and gains (``control_sample``)."""

    control: dict = field(default_factory=dict, compare=False)


def with_control(st: State, control: dict) -> CtrlState:
    return CtrlState(**{f.name: getattr(st, f.name) for f in fields(State)}, control=control)


def control_sample(st, rng):
    """Desired trajectory near the state, and the gains (numbers rounded)."""
    r = lambda lo, hi: rounded(rng.uniform(lo, hi))  # noqa: E731
    c = {"qd": (st.q[0] + r(-0.05, 0.05), st.q[1] + r(-0.05, 0.05)),
         "dqd": (st.dq[0] + r(-1, 1), st.dq[1] + r(-1, 1)), "ddqd": (r(-10, 10), r(-10, 10)), **GAINS}
    c["qd"] = tuple(round(x, 6) for x in c["qd"])
    c["dqd"] = tuple(round(x, 6) for x in c["dqd"])
    return c


def control_placeholders(ctx, st, c, hat=None):
    """Placeholders of a control law: the model's D, C, G, the trajectory and gains, the estimate's D, C, G."""
    ph = ctx.placeholders(st)
    ph.update({P.qd1: c["qd"][0], P.qd2: c["qd"][1], P.dqd1: c["dqd"][0], P.dqd2: c["dqd"][1],
               P.ddqd1: c["ddqd"][0], P.ddqd2: c["ddqd"][1], P.Kv1: c["Kv"][0], P.Kv2: c["Kv"][1],
               P.Kp1: c["Kp"][0], P.Kp2: c["Kp"][1], P.Pg1: c["P"][0], P.Pg2: c["P"][1]})
    if hat is not None:
        for M, val in ((P.Dh, hat.t["D"]), (P.Ch, hat.t["C"]), (P.Gh, hat.t["G"])):
            for s, x in zip(M, np.asarray(val).ravel()):
                ph[s] = x
    return ph


def estimate(ctx, st):
    """The estimated model (Table 2) at the same joint angles: what the controller evaluates."""
    return ctx.state(ctx.tables[ESTIMATE], st.mode, st.q, st.dq, st.ddq, f"{ESTIMATE} (estimate)")


class _Ctrl(Check):
    """A control-law item judged at the sampled states, each with its own trajectory and gains."""

    def run(self, ctx, states):
        rng = np.random.default_rng(SEED_CTRL)
        return super().run(ctx, [with_control(st, control_sample(st, rng)) for st in states])

    def counterexample(self, ctx, st, pt, i):
        d = super().counterexample(ctx, st, pt, i)
        d["control"] = {k: list(v) for k, v in st.control.items()}
        return d


def _computed_torque(st, c):
    t = st.t
    e = np.array(st.q) - np.array(c["qd"])
    ed = np.array(st.dq) - np.array(c["dqd"])
    a = np.array(c["ddqd"]) - np.array(c["Kv"]) * ed - np.array(c["Kp"]) * e
    return t["D"] @ a + t["C"] @ np.array(st.dq) + t["G"].ravel(), e, ed


@register
class Eq28(_Ctrl):
    id = "(28)"
    compared = "printed tau12 (with the model's D, C, G) vs D (qddot_d - Kv edot - Kp e) + C qdot + G computed directly"
    finding_agree = "right; the text calls the velocity gain Kd once and Kv elsewhere"
    library = "computed_torque"

    def parts(self, ctx, st):
        c = st.control
        want, _, _ = _computed_torque(st, c)
        return [Part("tau", ctx.ev(ctx.eq(self.id, "tau"), st, control_placeholders(ctx, st, c)).ravel(), want)]


@register
class Eq29(_Ctrl):
    id = "(29)"
    compared = ("closed loop of the model with the control law (28): the printed error equation's residual, with "
                "qddot from the model's forward dynamics, relative to |Kp e| + |Kv edot| + |eddot|")
    finding_agree = "right (D is invertible, property (a))"

    def parts(self, ctx, st):
        c = st.control
        t = st.t
        tau, e, ed = _computed_torque(st, c)
        ddq = np.linalg.solve(t["D"], tau - t["C"] @ np.array(st.dq) - t["G"].ravel())
        res = ctx.ev(ctx.eq(self.id, "residual"), replace(st, ddq=tuple(ddq)), control_placeholders(ctx, st, c)).ravel()
        scale = float(np.sum(np.abs(np.array(c["Kp"]) * e) + np.abs(np.array(c["Kv"]) * ed)
                             + np.abs(ddq - np.array(c["ddqd"]))))
        return [Part("residual", res, np.zeros(2), scale=max(scale, V.TINY))]


def _sliding_model_part_fn(ctx):
    def build():
        m = ctx.model
        ctl = m.control
        return sp.lambdify(ctx.base_syms + ctl.q_des + ctl.dq_des + ctl.ddq_des + ctl.slope,
                           m.physical(ctl.sliding_model_part), modules="numpy", cse=True)
    return ctx.memo("sliding model part", build)


@register
class Eq30(_Ctrl):
    id = "(30)"
    compared = ("printed model part Dhat vdot + Chat v + Ghat (Table 2 as the estimate) vs the derived control "
                "law's model part, lambdified from derive.control_laws")
    finding_agree = "right (the Slotine-Li form, s = Qdot12 - v)"
    library = "sliding_mode"

    def parts(self, ctx, st):
        c = st.control
        if not ctx.closes(ctx.tables[ESTIMATE], st.mode, st.q):
            return []
        hat = estimate(ctx, st)
        vals = hat.values() + [*c["qd"], *c["dqd"], *c["ddqd"], *c["P"]]
        want = np.array(_sliding_model_part_fn(ctx)(*vals), dtype=float).ravel()
        return [Part("model part", ctx.ev(ctx.eq(self.id, "model_part"), st, control_placeholders(ctx, st, c, hat))
                     .ravel(), want)]


# ================================================================ sliding mode: Lyapunov
def lyapunov(st, c, hat, k):
    """(Vdot, -sum eta |s|, s, v, vdot): Vdot = s^T D sdot + 1/2 s^T Ddot s for the true plant under law (30).

    sdot = eddot + P edot with qddot from the true forward dynamics - no skew-symmetry is assumed.
    """
    t, th = st.t, hat.t
    dq = np.array(st.dq)
    Pm = np.array(c["P"])
    e = np.array(st.q) - np.array(c["qd"])
    ed = dq - np.array(c["dqd"])
    v = np.array(c["dqd"]) - Pm * e
    vd = np.array(c["ddqd"]) - Pm * ed
    s = ed + Pm * e
    tau = th["D"] @ vd + th["C"] @ v + th["G"].ravel() - np.array(k) * np.sign(s)
    ddq = np.linalg.solve(t["D"], tau - t["C"] @ dq - t["G"].ravel())
    sd = ddq - np.array(c["ddqd"]) + Pm * ed
    Vd = float(s @ t["D"] @ sd + 0.5 * s @ t["Ddot"] @ s)
    return Vd, -float(np.sum(np.array(c["eta"]) * np.abs(s))), s, v, vd


def gains_31(st, c, hat, printed=True):
    """k_i = |Dtilde vdot + Ctilde w + Gtilde|_i + eta_i, w = qdot (printed (31)) or v (corrected)."""
    t, th = st.t, hat.t
    _, _, s, v, vd = lyapunov(st, c, hat, (0.0, 0.0))
    w = np.array(st.dq) if printed else v
    b = (th["D"] - t["D"]) @ vd + (th["C"] - t["C"]) @ w + (th["G"] - t["G"]).ravel()
    return np.abs(b) + np.array(c["eta"])


def _build_sm_states(ctx, n):
    rng = np.random.default_rng(SEED_CTRL + 1)
    plant, est = ctx.tables[PLANT], ctx.tables[ESTIMATE]
    out = []
    for _ in range(5000):
        if len(out) == n:
            break
        mode = 1
        q = (rounded(rng.uniform(-math.pi, math.pi)), rounded(rng.uniform(-math.pi, math.pi)))
        if not ctx.closes(plant, mode, q):
            continue
        st = ctx.state(plant, mode, q, (rounded(rng.uniform(-4, 4)), rounded(rng.uniform(-4, 4))), (0.0, 0.0), PLANT)
        if not ctx.closes(est, mode, q):
            continue
        hat = estimate(ctx, st)
        out.append((st, control_sample(st, rng), hat))
    return out


def sm_states(ctx):
    """[(plant state, control, estimate state)] for the sliding-mode claims (built once per context)."""
    return ctx.memo("sliding-mode states", lambda: _build_sm_states(ctx, ctx.sizes.sm))


def _sm_cex(st, c, k, Vd, bound, key):
    return {"state": st.as_json(), "control": {kk: list(vv) for kk, vv in c.items()},
            "estimate": ESTIMATE, "gains_k": [fmt(x) for x in k], "quantity": key,
            "Vdot": fmt(Vd), "-sum eta|s|": fmt(bound)}


def _recheck_sm(ctx, cex, printed):
    st = ctx.state_from_json(cex["state"])
    c = {k: tuple(v) for k, v in cex["control"].items()}
    hat = estimate(ctx, st)
    Vd, bound, _, _, _ = lyapunov(st, c, hat, gains_31(st, c, hat, printed=printed))
    return Vd, bound


def result_31(ctx):
    """The (31) result, shared with Theorem 1 (computed once per context)."""
    def build():
        worst, cex, worst_fixed = -math.inf, None, -math.inf
        for st, c, hat in sm_states(ctx):
            k = gains_31(st, c, hat, printed=True)
            Vd, bound, _, _, _ = lyapunov(st, c, hat, k)
            viol = V.lyapunov_violation(Vd, bound)
            if viol > worst:
                worst, cex = viol, _sm_cex(st, c, k, Vd, bound, "Vdot <= -sum eta|s| ?")
            Vf, bf, _, _, _ = lyapunov(st, c, hat, gains_31(st, c, hat, printed=False))
            worst_fixed = max(worst_fixed, V.lyapunov_violation(Vf, bf))
        chk = Eq31
        status = V.decrease_verdict(worst)
        res = {"status": status, "compared": chk.compared, "method": "numeric", "states": len(sm_states(ctx)),
               "worst_discrepancy": f"{fmt_signed(worst)} (largest (Vdot + sum eta|s|)/sum eta|s|; > 0 violates "
                                    "the claim)",
               "corrected_check": f"{fmt_signed(worst_fixed)} (largest (Vdot + sum eta|s|)/sum eta|s| with C~ v: "
                                  "<= 0, the corrected condition works)"}
        if status == V.DISAGREES:
            cex["printed"] = "Vdot <= -sum eta|s| (what (31) is meant to ensure)"
            cex["correct"] = fmt(cex["Vdot"])
            res["counterexample"] = cex
        return res
    return ctx.memo("(31) result", build)


@register
class Eq31(Check):
    id = "(31)"
    compared = ("with k_i set to the smallest value (31) allows (true plant Table 1, estimate Table 2, P12 = "
                "diag(100, 200), eta = 0.4), Vdot from the true forward dynamics vs -sum eta_i |s_i|; the same with C~ v "
                "in place of C~ Qdot12")
    corrected = "k_i >= |Dtilde vdot + Ctilde v + Gtilde|_i + eta_i (Ctilde v, as in the proof's last line)"
    finding_disagree = ("C~ Qdot12 where the proof needs C~ v: gains satisfying (31) as printed do not give "
                        "Vdot <= -sum eta_i |s_i|")
    library = "forward_dynamics"

    def run(self, ctx, states):
        return dict(result_31(ctx))

    def recheck(self, ctx, cex, fb=None):
        return _recheck_sm(ctx, cex, printed=True)


@register
class Theorem1(Check):
    id = "theorem-1"
    compared = ("the statement's references and hypothesis: the cited control law, and whether (31) as printed "
                "implies the decrease of V used to conclude (see (31))")
    corrected = ("'if combined control law (30) is applied and k_i >= |D~ vdot + C~ v + G~|_i + eta_i', with C the "
                 "Christoffel C (so that Ddot - 2C is skew-symmetric), then s -> 0 and e12 -> 0")
    finding_disagree = ("cites (29) (the error equation) for the control law, which is (30); with (31) as printed "
                        "the hypothesis does not give Vdot <= -sum eta_i |s_i|; corrected, it holds")
    CONTROL_LAW = "(30)"

    def run(self, ctx, states):
        r31 = result_31(ctx)
        cited = ctx.eq(self.id, "control_law")
        status = V.citation_verdict(cited, self.CONTROL_LAW, r31["status"])
        res = {"status": status, "compared": self.compared, "method": "numeric",
               "worst_discrepancy": r31["worst_discrepancy"], "cited_control_law": cited,
               "control_law_is": self.CONTROL_LAW, "corrected_check": r31["corrected_check"]}
        if status == V.DISAGREES:
            res["counterexample"] = dict(r31.get("counterexample", {}))
            res["counterexample"]["cited"] = cited
        return res

    def recheck(self, ctx, cex, fb=None):
        return _recheck_sm(ctx, cex, printed=True)


@register
class Proof1(Check):
    id = "proof-theorem-1"
    compared = ("each line of the chain for Vdot under law (30) with gains from the corrected (31) "
                "(Vdot from the true forward dynamics), and the direction of the final inequality")
    corrected = "... - sum K_si |s_i| <= -sum eta_i |s_i| (the inequality runs the other way)"
    finding_disagree = ("the chain of equalities is right (the last step needs the Christoffel C); the final "
                        "inequality is printed '>=' but the argument gives '<=' (Vdot <= -sum eta|s|), which is what "
                        "'hence s -> 0' needs")

    def run(self, ctx, states):
        worst_chain, cex = 0.0, None
        worst_gap = -math.inf
        for st, c, hat in sm_states(ctx):
            k = gains_31(st, c, hat, printed=False)
            Vd, bound, s, v, vd = lyapunov(st, c, hat, k)
            t, th = st.t, hat.t
            last = float(s @ ((th["D"] - t["D"]) @ vd + (th["C"] - t["C"]) @ v + (th["G"] - t["G"]).ravel())
                         - np.sum(k * np.abs(s)))
            worst_chain = max(worst_chain, abs(last - Vd) / max(abs(Vd), V.TINY))
            gap = Vd - bound   # printed claim: Vdot >= bound, i.e. gap >= 0
            if cex is None and gap < 0:
                cex = _sm_cex(st, c, k, Vd, bound, "Vdot >= -sum eta|s| ?")
            worst_gap = max(worst_gap, gap)
        direction = ctx.eq(self.id, "direction")
        status = V.inequality_verdict(direction, worst_gap)
        res = {"status": status, "compared": self.compared, "method": "numeric", "states": len(sm_states(ctx)),
               "worst_discrepancy": fmt_err(worst_chain) + " (last line of the chain vs Vdot)",
               "printed_direction": direction, "max_Vdot_plus_sum_eta_s": fmt_signed(worst_gap)}
        if status == V.DISAGREES and cex is not None:
            cex["printed"] = "Vdot >= -sum eta|s|"
            cex["correct"] = fmt(cex["Vdot"])
            res["counterexample"] = cex
        return res

    def recheck(self, ctx, cex, fb=None):
        return _recheck_sm(ctx, cex, printed=False)
