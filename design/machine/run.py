"""The whole co-design: HM, direct-drive baselines, Pareto front, proof, outputs."""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from .errors import NoFeasibleStartError
from .model import load_model
from .multistart import dense_check, refresh_aux, run_starts, servo_coefficients, start_points
from .problem import build, load_force, violations
from .spec import Spec, load_spec
from .variables import Layout

CYCLE_SAMPLES = 2048


def start_params(spec: Spec, model) -> np.ndarray:
    import hmgen

    p0 = hmgen.load_params(spec.params, spec.mechanism)
    names = [p["name"] for p in sorted(model.meta["parameters"], key=lambda p: p["index"])]
    for k, v in spec.start.items():
        if k not in names:
            from .errors import SpecError
            raise SpecError(f"{spec.path}: [start] {k}: {spec.mechanism} has no parameter {k!r}")
        p0[names.index(k)] = v
    return p0


def evaluate(layout: Layout, x, n: int = CYCLE_SAMPLES) -> dict:
    """Signals of design ``x`` on ``n`` uniform samples (task constraints, no margin)."""
    prob = build(layout, n, task_only=True)
    xa = refresh_aux(prob, x)
    s = {k: np.array(v).ravel() for k, v in prob.signals(x=xa).items()}
    m, cv = layout.motor, layout.spec.cv_joint
    u, dq = s[f"u{m}"], s[f"dq{m}"]
    h = layout.spec.period / n
    res = {"theta": prob.theta, "t": prob.theta / layout.spec.rate, "x": xa, "signals": s,
           "peak": float(np.max(np.abs(u))), "rms": float(np.sqrt(np.mean(u ** 2))),
           "energy": float(np.sum(np.abs(u * dq)) * h), "net": float(np.sum(u * dq) * h),
           "violations": violations(prob, xa)}
    if layout.drive == "hm":
        ucv = s[f"u{cv}"]
        work = np.cumsum((ucv - ucv.mean()) * 2 * math.pi / n)
        jt = (xa[layout.block("flywheel").offset] if layout.has("flywheel") else 0.0) + float(np.mean(s["d_cv"]))
        res.update(cv_peak=float(np.max(np.abs(ucv))), cv_rms=float(np.sqrt(np.mean(ucv ** 2))),
                   cv_energy=float(np.sum(np.abs(ucv * s[f"dq{cv}"])) * h), cv_mean=float(ucv.mean()),
                   cv_ripple_estimate=float(np.ptp(work) / (jt * layout.spec.rate ** 2)), j_total=jt)
    return res


def _solve(layout, label, stream, servo0=None, x_starts=None, **kw):
    best, attempts, _ = run_starts(layout, label, servo0=servo0, x_starts=x_starts, stream=stream, **kw)
    return best, attempts


def fixed_baseline(spec, model, p0, fixed, what, stream):
    """The direct drive of a given linkage (geometry and counterweights fixed): its motion optimised with the
    crank turning and swinging (a fixed linkage's natural stroke seldom is the task's, so the swing, the servo
    press's pendulum mode, is often the only feasible one); the better feasible one."""
    import dataclasses

    runs = []
    for crank in ("rotate", "swing"):
        sp = dataclasses.replace(spec, direct_crank=crank)
        lay = Layout(sp, model, p0, "direct", fixed=fixed)
        x0 = start_points(lay, 2)
        best, att = _solve(lay, f"direct ({what}, {crank})", stream, x_starts=x0)
        for a in att:
            a.status = f"{crank}: {a.status}"
        runs.append((lay, best, att))
    ok = [r for r in runs if r[1] is not None]
    lay, best, _ = min(ok, key=lambda r: r[1].objective) if ok else runs[0]
    return lay, best, [a for r in runs for a in r[2]]


def fixed_linkage(layout_from: Layout, x) -> dict:
    """The geometry and counterweights of ``x`` as fixed values for another drive's layout."""
    vals = layout_from.unpack(x)
    return {k: v for k, v in vals.items() if k.startswith(("geometry.", "cw."))}


def design_machine(spec, out, progress=None) -> dict:
    spec = spec if isinstance(spec, Spec) else load_spec(spec)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    stream = sys.stderr if progress is None else progress
    t0 = time.perf_counter()
    model = load_model(spec.mechanism)
    p0 = start_params(spec, model)
    servo = 1 - spec.cv_joint
    servo0 = (servo_coefficients(spec.servo_start, servo, spec.rate, spec.harmonics)
              if spec.servo_start is not None else None)

    hm = Layout(spec, model, p0, "hm")
    best_hm, att_hm = _solve(hm, "HM", stream, servo0=servo0)
    if best_hm is None:
        raise NoFeasibleStartError(f"{spec.path}: no HM start met the constraints; "
                                   + "; ".join(f"start {a.start + 1}: {a.status}, worst {a.worst['name']}"
                                               for a in att_hm))
    dd = Layout(spec, model, p0, "direct")
    best_dd, att_dd = _solve(dd, "direct (own linkage)", stream)
    shipped_fixed = {f"geometry.{k}": p0[hm.pindex[k]] for k in spec.geometry}
    shipped_fixed.update({f"cw.{c.link}.mass": 0.0 for c in spec.counterweights})
    dd_hm, best_ddhm, att_ddhm = fixed_baseline(spec, model, p0, fixed_linkage(hm, best_hm.x), "HM's linkage",
                                                stream)
    dd_ship, best_ddship, att_ddship = fixed_baseline(spec, model, p0, shipped_fixed, "shipped linkage", stream)

    ev_hm = evaluate(hm, best_hm.x)
    ev_dd = evaluate(dd, best_dd.x) if best_dd is not None else None
    ev_ddhm = evaluate(dd_hm, best_ddhm.x) if best_ddhm is not None else None
    ev_ddship = evaluate(dd_ship, best_ddship.x) if best_ddship is not None else None
    hm_ship = Layout(spec, model, p0, "hm", fixed={**shipped_fixed, "flywheel": 0.0})
    ev_hmship = evaluate(hm_ship, start_points(hm_ship, 1, servo0)[0])  # today's machine as shipped, not optimised

    front = pareto(hm, best_hm, ev_hm, spec, stream) if spec.pareto_points >= 2 else []
    design_seconds = time.perf_counter() - t0

    from .proof import c_loop, model_values, params_text, periodic_speed, run_gate, scenario_text

    vals = hm.unpack(ev_hm["x"])
    pv = hm.param_values(ev_hm["x"])
    fly = float(vals.get("flywheel", 0.0))
    header = (f"Co-designed {spec.mechanism} (hmgen design-machine {spec.path.name}): HM optimum.\n"
              "The CV flywheel is not here: it is the scenario's [cv_motor] J.")
    (out / "params.toml").write_text(params_text(spec, pv, header), encoding="utf-8")
    (out / "model.toml").write_text(params_text(spec, model_values(spec, pv, model.meta),
                                                header + f"\nThe controller's model: masses and inertias x "
                                                f"{1 + spec.closed_loop['model_error']:g}."), encoding="utf-8")
    ucv = ev_hm["signals"][f"u{spec.cv_joint}"]
    k = spec.cv_motor["k"]
    omega_sync = spec.rate + float(ucv.mean()) / k
    dw0 = periodic_speed(ucv, ev_hm["j_total"], k, spec.period)
    (out / "scenario.toml").write_text(scenario_text(spec, vals, fly, omega_sync, dw0), encoding="utf-8")
    gate = run_gate(spec, out / "params.toml", out)
    theta_d, y_d = ev_hm["theta"], ev_hm["signals"]["y"]

    def law(th):
        return np.interp(th, theta_d, y_d, period=2 * math.pi)

    cl = c_loop(spec, out / "scenario.toml", law)
    total_seconds = time.perf_counter() - t0

    q = np.column_stack([ev_hm["signals"]["q0"], ev_hm["signals"]["q1"]])
    F = load_force(spec.load, ev_hm["t"])
    dd_peak = ev_dd["peak"] if ev_dd else math.nan
    dd_energy = ev_dd["energy"] if ev_dd else math.nan
    results = {"servo_peak_torque": ev_hm["peak"], "servo_rms_torque": ev_hm["rms"], "servo_energy": ev_hm["energy"],
               "cv_peak_torque": ev_hm["cv_peak"], "cv_ripple": cl["cv_ripple"],
               "direct_peak_torque": dd_peak, "direct_energy": dd_energy,
               "ratio_peak": ev_hm["peak"] / dd_peak, "ratio_energy": ev_hm["energy"] / dd_energy,
               "cv_ripple_estimate": ev_hm["cv_ripple_estimate"],
               "closed_loop": {k_: v for k_, v in cl.items() if not isinstance(v, np.ndarray)},
               "gate": gate, "design_seconds": design_seconds, "total_seconds": total_seconds}
    binding = sorted([v for v in ev_hm["violations"] if v["relative_slack"] < 1e-4 and not v["name"].startswith(
        ("peak epigraph", "energy swing"))], key=lambda v: v["relative_slack"])
    design = {"mechanism": spec.mechanism, "mode": spec.mode, "params": pv, "flywheel": fly, "spring": None,
              "cycle": {"t": ev_hm["t"].tolist(), "q": q.tolist(), "cv_joint": spec.cv_joint + 1,
                        "load_force": F.tolist()},
              "results": results,
              "servo_motion": {"c0": vals["servo.c0"], "a": list(vals["motion.a"]), "b": list(vals["motion.b"]),
                               "cv_phase": vals["phase"]},
              "starts": {"hm": [a.summary() for a in att_hm], "direct": [a.summary() for a in att_dd],
                         "direct_hm_linkage": [a.summary() for a in att_ddhm],
                         "direct_shipped_linkage": [a.summary() for a in att_ddship]},
              "baselines": {name: _brief(ev) for name, ev in (("direct", ev_dd), ("direct_hm_linkage", ev_ddhm),
                                                              ("direct_shipped_linkage", ev_ddship),
                                                              ("hm_shipped_unoptimised", ev_hmship))},
              "pareto": front, "binding": binding}
    from .figures import figures
    from .report import report

    figs = figures(out, spec, hm, ev_hm, dd, ev_dd, ev_hmship, front, cl, p0)
    design["figures"] = figs
    (out / "design.json").write_text(json.dumps(_jsonable(design), indent=1) + "\n", encoding="utf-8")
    (out / "report.md").write_text(report(spec, design, ev_hm, cl), encoding="utf-8")
    return design


def _brief(ev):
    if ev is None:
        return None
    return {"peak": ev["peak"], "rms": ev["rms"], "energy": ev["energy"], "net": ev["net"],
            "params": {}, "worst_violation": max(ev["violations"], key=lambda v: v["violation"])}


def pareto(hm: Layout, best, ev_best, spec, stream) -> list[dict]:
    """The servo energy minimised with the servo peak torque bounded, the bound swept upward from the peak
    optimum's (x 1.25 .. 3), each solve warm-started from the peak optimum, which meets every bound.  A point
    counts when its solution meets the constraints on the dense grid (its IPOPT status is reported)."""
    pts = [{"peak_bound": None, "peak": ev_best["peak"], "energy": ev_best["energy"], "status": best.status}]
    factors = np.linspace(1.25, 3.0, max(spec.pareto_points - 1, 1))
    for fct in factors:
        bnd = float(best.objective * fct)
        _, att, _ = run_starts(hm, f"Pareto: peak <= {bnd:.4g} N m", x_starts=[best.x], pareto=("peak", bnd),
                               objective="energy", stream=stream, max_refine=0)
        a = att[0]
        ok, _, _, _ = dense_check(hm, a.x, a.nodes, spec.check_factor, {})
        if not ok:
            pts.append({"peak_bound": bnd, "peak": None, "energy": None, "status": a.status + " (infeasible)"})
            continue
        ev = evaluate(hm, a.x)
        pts.append({"peak_bound": bnd, "peak": ev["peak"], "energy": ev["energy"], "status": a.status})
    return sorted(pts, key=lambda d: (d["energy"] is None, d["energy"] or 0))


def _jsonable(o):
    if isinstance(o, dict):
        return {str(k): _jsonable(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_jsonable(v) for v in o]
    if isinstance(o, np.ndarray):
        return _jsonable(o.tolist())
    if isinstance(o, (np.floating, float)):
        return float(o) if math.isfinite(o) else None
    if isinstance(o, np.integer):
        return int(o)
    return o
