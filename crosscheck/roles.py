"""Which motor drives which joint: Sec. 2.1's naming against Sec. 4's motion and Table 1.

The judgement rests on the printed motion alone (a CV motor's joint turns
at a constant speed, :func:`verdict.roles_verdict`); Table 1's figures are
reported beside it because they bear on the question (a flywheel makes a
crank heavy and balanced) without deciding it.
"""

from __future__ import annotations

import numpy as np
import sympy as sp

from . import paper as P
from . import verdict as V
from .core import Check, fmt, register

SAMPLES = 40001  # points over one period of the printed motion


def speeds(ctx):
    """{joint: prescribed speed on a grid over one period [rad/s]} from the transcription."""
    parts = ctx.equations["motor-roles"].parts
    t = np.linspace(0.0, float(parts["period"]), SAMPLES, endpoint=False)
    out = {}
    for joint, q in parts["motion"].items():
        f = sp.lambdify(P.t_sym, sp.diff(q, P.t_sym), modules="numpy")
        out[joint] = np.broadcast_to(np.asarray(f(t), dtype=float), t.shape)
    return t, out


def _reversals(v):
    s = np.sign(v[np.abs(v) > 1e-12])
    return int(np.count_nonzero(s[1:] != s[:-1]))


def table1_figures(ctx) -> dict:
    p = ctx.tables["Table 1"]
    out = {}
    for i in (1, 2):
        m, I, Lc, L = (ctx.param(p, f"{n}{i}") for n in ("m", "I", "Lc", "L"))
        out[f"link {i}"] = {"m [kg]": fmt(m, 4), "I [kg m^2]": fmt(I, 4), "Lc/L": fmt(Lc / L, 3),
                            "I + m Lc^2 (about its pivot) [kg m^2]": fmt(I + m * Lc ** 2, 4),
                            "m g Lc (largest gravity torque) [N m]": fmt(m * ctx.param(p, "g") * Lc, 3)}
    l1, l2 = out["link 1"], out["link 2"]
    out["link 1 / link 2"] = {
        "m": fmt(l1["m [kg]"] / l2["m [kg]"], 3), "I": fmt(l1["I [kg m^2]"] / l2["I [kg m^2]"], 3),
        "I + m Lc^2": fmt(l1["I + m Lc^2 (about its pivot) [kg m^2]"] / l2["I + m Lc^2 (about its pivot) [kg m^2]"],
                          3)}
    return out


@register
class MotorRoles(Check):
    id = "motor-roles"
    compared = ("the speed each joint is given in Sec. 4 (the derivative of the printed q_d1, q_d2 over one 4 s "
                "period) against the roles Sec. 2.1 names; Table 1's cranks reported beside it")
    method = "numeric"
    finding_agree = "the joint named the CV motor's turns at a constant speed"
    finding_disagree = ("self-contradictory: the joint Sec. 2.1 gives the CV motor is not turned at a constant speed "
                        "in Sec. 4 (figures below)")
    corrected = ("Q12 = [q1 q2]^T are the inputs from the CV motor and the servo respectively (q1 CV, as Sec. 4 "
                 "drives it); hmgen's scenarios say which joint is which (sim/scenarios/*.toml; "
                 "sim/scenarios/cv_motor.toml models the CV motor on q1)")

    def _ranges(self, ctx):
        _, v = speeds(ctx)
        top = max(float(np.max(np.abs(x))) for x in v.values())
        return v, {j: float(np.ptp(x)) / top for j, x in v.items()}

    def run(self, ctx, states):
        parts = ctx.equations["motor-roles"].parts
        v, rel = self._ranges(ctx)
        status = V.roles_verdict(parts["roles"], rel)
        res = {"status": status, "compared": self.compared, "method": self.method, "worst_discrepancy": None,
               "where": "paper markdown: Sec. 2.1 line 78; Sec. 4 motion line 364; Table 1 lines 366-374",
               "roles_as_named": dict(parts["roles"]),
               "speeds": {j: {"min [rad/s]": fmt(x.min(), 4), "max [rad/s]": fmt(x.max(), 4),
                              "mean [rad/s]": fmt(x.mean(), 4) if abs(x.mean()) > 1e-9 else 0.0,
                              "reversals per period": _reversals(x)} for j, x in v.items()},
               "table_1": table1_figures(ctx)}
        if status == V.DISAGREES:
            cv = next(j for j, r in parts["roles"].items() if r == "CV motor")
            const = [j for j, r in rel.items() if r <= V.TOL]
            tab = res["table_1"]
            res["finding"] = (
                f"self-contradictory: Sec. 2.1 names {cv} the CV motor's joint, but Sec. 4 gives it a speed from "
                f"{fmt(v[cv].min(), 3)} to {fmt(v[cv].max(), 3)} rad/s with mean 0 and "
                f"{_reversals(v[cv])} reversals per {parts['period']} s, while "
                + " and ".join(f"{j} turns at a constant {fmt(v[j][0], 4)} rad/s" for j in const)
                + f"; so {' and '.join(const) or 'no joint'} is the CV joint. Table 1's link 1 is the heavier crank "
                f"(m1/m2 = {tab['link 1 / link 2']['m']}, I1/I2 = {tab['link 1 / link 2']['I']}) and nearly "
                f"balanced (Lc1/L1 = {tab['link 1']['Lc/L']} against Lc2/L2 = {tab['link 2']['Lc/L']}), as a crank "
                f"carrying a flywheel would be, but about its pivot its inertia is only "
                f"{tab['link 1 / link 2']['I + m Lc^2']}x link 2's, so Table 1 does not decide it")
            res["counterexample"] = {
                "state": {"set": "Sec. 4 motion", "t": [0.0, float(parts["period"])], "samples": SAMPLES},
                "quantity": f"range of the speed of {cv}, the joint Sec. 2.1 gives the CV motor [rad/s]",
                "component": [0], "printed": 0.0, "correct": fmt(np.ptp(v[cv]), 5)}
        return res

    def recheck(self, ctx, cex, fb=None):
        parts = ctx.equations["motor-roles"].parts
        cv = next(j for j, r in parts["roles"].items() if r == "CV motor")
        _, v = speeds(ctx)
        return 0.0, float(np.ptp(v[cv]))
