"""The whole co-design: HM, direct-drive baselines, Pareto front, proof, outputs."""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from .errors import NoFeasibleStartError, ProofFault
from .model import load_model
from .multistart import cpu_children, refresh_aux, register, servo_coefficients, solve_all, start_points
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


def fixed_linkage(layout_from: Layout, x) -> dict:
    """The geometry and counterweights of ``x`` as fixed values for another drive's layout."""
    vals = layout_from.unpack(x)
    return {k: v for k, v in vals.items() if k.startswith(("geometry.", "cw."))}


def _fixed_tasks(spec, model, p0, fixed, what, key):
    """The direct drive of a given linkage (geometry and counterweights fixed): its motion optimised with the
    crank turning and swinging (a fixed linkage's natural stroke seldom is the task's, so the swing, the servo
    press's pendulum mode, is often the only feasible one), one start each (an informative baseline; the
    fair comparison is the direct drive with its own linkage optimised, every start)."""
    import dataclasses

    tasks, lays = [], {}
    for crank in ("rotate", "swing"):
        sp = dataclasses.replace(spec, direct_crank=crank)
        lay = Layout(sp, model, p0, "direct", fixed=fixed)
        k = register(f"{key}.{crank}", lay)
        lays[k] = lay
        for i, x0 in enumerate(start_points(lay, 1)):
            tasks.append((k, f"direct ({what}, {crank})", x0, None, "peak", 2, i))
    return tasks, lays


def _margin(c, dd_peak, dd_energy, spec):
    """The least relative margin of a C-loop run to the targets (peak 25 %, energy 15 %, ripple, tolerance);
    < 0: a target missed; None: no run."""
    if not c or "servo" not in c:
        return None
    m = min(1 - c["servo"]["peak"] / dd_peak / 0.25, 1 - c["servo"]["energy"] / dd_energy / 0.15,
            1 - c["cv_ripple"] / spec.cv_ripple)
    return m if c["within_tolerance"] else min(m, -1.0)


def _best(attempts, key=lambda a: a.objective):
    ok = [a for a in attempts if a.feasible]
    return min(ok, key=key) if ok else None


def prove(spec, model, lay: Layout, ev: dict, out: Path, gate: bool = True, libs: dict | None = None
          ) -> tuple[dict, dict | None]:
    """params.toml, model.toml, scenario.toml of design ``ev`` in ``out``; the gate (optional); the C loop."""
    from .proof import c_loop, model_values, params_text, periodic_speed, run_gate, scenario_text

    out.mkdir(parents=True, exist_ok=True)
    vals = lay.unpack(ev["x"])
    pv = lay.param_values(ev["x"])
    fly = float(vals.get("flywheel", 0.0))
    header = (f"Co-designed {spec.mechanism} (hmgen design-machine {spec.path.name}).\n"
              "The CV flywheel is not here: it is the scenario's [cv_motor] J.")
    (out / "params.toml").write_text(params_text(spec, pv, header), encoding="utf-8")
    (out / "model.toml").write_text(params_text(spec, model_values(spec, pv, model.meta),
                                                header + f"\nThe controller's model: masses and inertias x "
                                                f"{1 + spec.closed_loop['model_error']:g}."), encoding="utf-8")
    ucv = ev["signals"][f"u{spec.cv_joint}"]
    k = spec.cv_motor["k"]
    omega_sync = spec.rate + float(ucv.mean()) / k
    dw0 = periodic_speed(ucv, ev["j_total"], k, spec.period)
    (out / "scenario.toml").write_text(scenario_text(spec, vals, fly, omega_sync, dw0), encoding="utf-8")
    g = run_gate(spec, out / "params.toml", out, libs) if gate else None
    theta_d, y_d = ev["theta"], ev["signals"]["y"]

    def law(th):
        return np.interp(th, theta_d, y_d, period=2 * math.pi)

    return c_loop(spec, out / "scenario.toml", law, libs=libs), g


def design_machine(spec, out, progress=None, libs: dict | None = None) -> dict:
    """The whole co-design of ``spec`` into ``out``; ``libs`` (lib, hmsim, generated, stamp): a gated build to
    prove on instead of build/'s."""
    spec = spec if isinstance(spec, Spec) else load_spec(spec)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    stream = sys.stderr if progress is None else progress
    t0, c0 = time.perf_counter(), cpu_children()
    model = load_model(spec.mechanism)
    p0 = start_params(spec, model)
    servo = 1 - spec.cv_joint
    servo0 = (servo_coefficients(spec.servo_start, servo, spec.rate, spec.harmonics)
              if spec.servo_start is not None else None)
    W = spec.workers
    phases = {}

    # phase 1: the direct drive (its own linkage) optimised for peak and for energy, every start each; the
    # direct drive of today's shipped linkage
    hm = Layout(spec, model, p0, "hm")
    dd = Layout(spec, model, p0, "direct")
    register("hm", hm)
    register("dd", dd)
    shipped_fixed = {f"geometry.{k}": p0[hm.pindex[k]] for k in spec.geometry}
    shipped_fixed.update({f"cw.{c.link}.mass": 0.0 for c in spec.counterweights})
    tasks = []
    for obj in ("peak", "energy"):
        for i, x0 in enumerate(start_points(dd, spec.starts)):
            tasks.append(("dd", f"direct (own linkage, min {obj}) start {i + 1}/{spec.starts}", x0, None, obj, 2, i))
    ship_tasks, ship_lays = _fixed_tasks(spec, model, p0, shipped_fixed, "shipped linkage", "ddship")
    tp = time.perf_counter()
    res = solve_all(tasks + ship_tasks, W, stream)
    phases["direct drives"] = time.perf_counter() - tp
    att_dd_peak, att_dd_energy = res[:spec.starts], res[spec.starts:len(tasks)]
    att_ddship = res[len(tasks):]
    best_dd = _best(att_dd_peak)
    best_dde = _best(att_dd_energy)
    if best_dd is None or best_dde is None:
        raise NoFeasibleStartError(f"{spec.path}: no direct-drive start met the constraints; "
                                   + "; ".join(f"{a.label}: {a.status}, worst {a.worst['name']}"
                                               for a in att_dd_peak + att_dd_energy))
    ev_dd, ev_dde = evaluate(dd, best_dd.x), evaluate(dd, best_dde.x)
    # the fair denominators: the direct drive's least peak and its least energy, each its own optimum
    dd_peak = min(ev_dd["peak"], ev_dde["peak"])
    dd_energy = min(ev_dd["energy"], ev_dde["energy"])
    bsh = _best(att_ddship)
    ev_ddship = evaluate(ship_lays[bsh.key], bsh.x) if bsh is not None else None

    # phase 2: the HM, servo peak minimised with its energy bounded by energy_bound x the direct drive's
    e_bound = spec.energy_bound * dd_energy if spec.energy_bound > 0 else None
    par = ("energy", e_bound) if e_bound is not None else None
    tasks = [("hm", f"HM start {i + 1}/{spec.starts}", x0, par, None, 2, i)
             for i, x0 in enumerate(start_points(hm, spec.starts, servo0))]
    tp = time.perf_counter()
    att_hm = solve_all(tasks, W, stream)
    phases["HM starts"] = time.perf_counter() - tp
    best_hm = _best(att_hm)
    if best_hm is None:
        raise NoFeasibleStartError(f"{spec.path}: no HM start met the constraints; "
                                   + "; ".join(f"start {a.start + 1}: {a.status}, worst {a.worst['name']}"
                                               for a in att_hm))
    ev_hm = evaluate(hm, best_hm.x)

    # phase 3: the Pareto front (servo peak minimised, energy bounded, swept), warm-started from the optimum;
    # the direct drive of the HM's linkage
    fracs = [f for f in spec.pareto_fractions if abs(f - spec.energy_bound) > 1e-9]
    tasks = [("hm", f"Pareto: servo energy <= {f:g} x direct", best_hm.x, ("energy", f * dd_energy), None, 0, k)
             for k, f in enumerate(fracs)]
    hml_tasks, hml_lays = _fixed_tasks(spec, model, p0, fixed_linkage(hm, best_hm.x), "HM's linkage", "ddhm")
    tp = time.perf_counter()
    res = solve_all(tasks + hml_tasks, W, stream)
    phases["Pareto front and HM-linkage direct drive"] = time.perf_counter() - tp
    att_par, att_ddhm = res[:len(tasks)], res[len(tasks):]
    bhl = _best(att_ddhm)
    ev_ddhm = evaluate(hml_lays[bhl.key], bhl.x) if bhl is not None else None
    hm_ship = Layout(spec, model, p0, "hm", fixed={**shipped_fixed, "flywheel": 0.0})
    ev_hmship = evaluate(hm_ship, start_points(hm_ship, 1, servo0)[0])  # today's machine as shipped, not optimised
    front = [{"energy_fraction": spec.energy_bound, "energy_bound": e_bound, "chosen": True,
              "peak": ev_hm["peak"], "energy": ev_hm["energy"], "status": best_hm.status, "feasible": True,
              "x": ev_hm["x"], "ev": ev_hm}]
    for f, a in zip(fracs, att_par):
        ev = evaluate(hm, a.x) if a.feasible else None
        front.append({"energy_fraction": f, "energy_bound": f * dd_energy, "chosen": False,
                      "peak": ev["peak"] if ev else None, "energy": ev["energy"] if ev else None,
                      "status": a.status, "feasible": a.feasible, "worst": a.worst, "x": a.x, "ev": ev})
    front.sort(key=lambda d: d["energy_fraction"])
    design_seconds = time.perf_counter() - t0
    design_cpu = cpu_children() - c0

    # the proof: every feasible point of the front in the C loop; with [objective] select = "c_loop" the design
    # is the point that meets every target in the C loop with the largest least relative margin (else the
    # energy_bound point); its folder gets the gate and the C loop again
    tp = time.perf_counter()
    for k, pt in enumerate(front):
        if pt["feasible"]:
            try:
                pt["c_loop"], _ = prove(spec, model, hm, pt["ev"], out / f"pareto_{k}", gate=False, libs=libs)
            except ProofFault as exc:
                pt["c_loop"] = {"fault": str(exc)}
            pt["c_loop_margin"] = _margin(pt.get("c_loop"), dd_peak, dd_energy, spec)
    pick = next(pt for pt in front if pt["chosen"])
    if spec.select == "c_loop":
        ok = [pt for pt in front if pt.get("c_loop_margin") is not None and pt["c_loop_margin"] >= 0]
        if ok:
            pick["chosen"] = False
            pick = max(ok, key=lambda pt: pt["c_loop_margin"])
            pick["chosen"] = True
    ev_hm = pick["ev"]
    cl, gate = prove(spec, model, hm, ev_hm, out, libs=libs)
    pick["c_loop"] = cl
    phases["proof (gate, C loops)"] = time.perf_counter() - tp
    total_seconds = time.perf_counter() - t0
    total_cpu = cpu_children() - c0

    vals = hm.unpack(ev_hm["x"])
    pv = hm.param_values(ev_hm["x"])
    fly = float(vals.get("flywheel", 0.0))
    q = np.column_stack([ev_hm["signals"]["q0"], ev_hm["signals"]["q1"]])
    F = load_force(spec.load, ev_hm["t"])
    for pt in front:
        c = pt.get("c_loop") or {}
        pt["ratio_peak"] = pt["peak"] / dd_peak if pt["peak"] is not None else None
        pt["ratio_energy"] = pt["energy"] / dd_energy if pt["energy"] is not None else None
        if "servo" in c:
            pt["c_loop_ratio_peak"] = c["servo"]["peak"] / dd_peak
            pt["c_loop_ratio_energy"] = c["servo"]["energy"] / dd_energy
            pt["c_loop_cv_ripple"] = c["cv_ripple"]
            pt["c_loop_within_tolerance"] = c["within_tolerance"]
            pt["c_loop_servo_energy"] = c["servo"]["energy"]
            pt["c_loop_servo_peak"] = c["servo"]["peak"]
            pt["c_loop_servo_peak_angle"] = c.get("servo_peak_angle")
            pt["c_loop_servo_peak_load_time"] = c.get("servo_peak_load_time")
    results = {"servo_peak_torque": ev_hm["peak"], "servo_rms_torque": ev_hm["rms"], "servo_energy": ev_hm["energy"],
               "cv_peak_torque": ev_hm["cv_peak"], "cv_ripple": cl["cv_ripple"],
               "direct_peak_torque": dd_peak, "direct_energy": dd_energy,
               "direct_peak_optimum": {"peak": ev_dd["peak"], "energy": ev_dd["energy"]},
               "direct_energy_optimum": {"peak": ev_dde["peak"], "energy": ev_dde["energy"]},
               "energy_bound": e_bound, "select": spec.select, "chosen_energy_fraction": pick["energy_fraction"],
               "chosen_energy_bound": pick["energy_bound"], "chosen_margin": pick.get("c_loop_margin"),
               "ratio_peak": ev_hm["peak"] / dd_peak, "ratio_energy": ev_hm["energy"] / dd_energy,
               "ratio_energy_vs_peak_optimum": ev_hm["energy"] / ev_dd["energy"],
               "c_loop_ratio_peak": cl["servo"]["peak"] / dd_peak,
               "c_loop_ratio_energy": cl["servo"]["energy"] / dd_energy,
               "cv_ripple_estimate": ev_hm["cv_ripple_estimate"],
               "closed_loop": {k_: v for k_, v in cl.items() if not isinstance(v, np.ndarray)},
               "gate": gate, "design_seconds": design_seconds, "design_cpu_seconds": design_cpu,
               "total_seconds": total_seconds, "total_cpu_seconds": total_cpu, "phases": phases,
               "workers": W}
    binding = sorted([v for v in ev_hm["violations"] if v["relative_slack"] < 1e-4 and not v["name"].startswith(
        ("peak epigraph", "energy swing", "energy slack"))], key=lambda v: v["relative_slack"])
    design = {"mechanism": spec.mechanism, "spec": str(spec.path), "mode": spec.mode, "params": pv, "flywheel": fly, "spring": None,
              "cycle": {"t": ev_hm["t"].tolist(), "q": q.tolist(), "cv_joint": spec.cv_joint + 1,
                        "load_force": F.tolist()},
              "results": results,
              "servo_motion": {"c0": vals["servo.c0"], "a": list(vals["motion.a"]), "b": list(vals["motion.b"]),
                               "cv_phase": vals["phase"]},
              "starts": {"hm": [a.summary() for a in att_hm],
                         "direct_min_peak": [a.summary() for a in att_dd_peak],
                         "direct_min_energy": [a.summary() for a in att_dd_energy],
                         "direct_hm_linkage": [a.summary() for a in att_ddhm],
                         "direct_shipped_linkage": [a.summary() for a in att_ddship],
                         "pareto": [a.summary() for a in att_par]},
              "baselines": {name: _brief(ev) for name, ev in (("direct", ev_dd), ("direct_min_energy", ev_dde),
                                                              ("direct_hm_linkage", ev_ddhm),
                                                              ("direct_shipped_linkage", ev_ddship),
                                                              ("hm_shipped_unoptimised", ev_hmship))},
              "pareto": [{k_: v for k_, v in pt.items() if k_ not in ("ev", "x", "c_loop")} for pt in front],
              "binding": binding}
    from .figures import figures
    from .report import report

    results["cv_rms_torque"], results["cv_energy"] = ev_hm["cv_rms"], ev_hm["cv_energy"]
    design["figures"] = ["pareto.png", "torques.png", "linkage.png", "closed_loop.png"]
    (out / "design.json").write_text(json.dumps(_jsonable(design), indent=1) + "\n", encoding="utf-8")
    figures(out, spec, hm, ev_hm, dd, ev_dd, ev_hmship, design["pareto"], cl, p0, dd_peak, dd_energy)
    (out / "report.md").write_text(report(spec, design), encoding="utf-8")
    return design


def _brief(ev):
    if ev is None:
        return None
    return {"peak": ev["peak"], "rms": ev["rms"], "energy": ev["energy"], "net": ev["net"],
            "params": {}, "worst_violation": max(ev["violations"], key=lambda v: v["violation"])}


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
