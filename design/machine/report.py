"""DIR/report.md of a co-design."""

from __future__ import annotations


def _f(v, fmt=".4g"):
    return "n/a" if v is None else format(v, fmt)


def report(spec, d, ev_hm, cl) -> str:
    r = d["results"]
    b = d["baselines"]
    L = [f"# Co-design of the {spec.mechanism} hybrid machine ({spec.path.name})", "",
         f"Task: output {'xy'[spec.axis]} from {spec.bottom:g} m to {spec.top:g} m (+-{spec.bottom_tol:g} / "
         f"{spec.top_tol:g} m), dwell {spec.dwell[0]:g} .. {spec.dwell[1]:g} rad within +-{spec.dwell_band:g} m, "
         f"{spec.rate:g} rad/s, process load {spec.load['force'] if spec.load else 'none'} N, process work >= "
         f"{spec.process_work:g} J per cycle, {len(spec.key_points)} key point(s). Motor torque = inverse dynamics "
         "- J^T F of the load.", "",
         "## Result (optimiser's model on a dense grid of 2048 samples; C loop below)", "",
         "| drive | motor peak [N m] | rms [N m] | energy int abs(P) dt [J] |", "|---|---:|---:|---:|",
         f"| HM servo (optimum) | {_f(r['servo_peak_torque'])} | {_f(r['servo_rms_torque'])} | {_f(r['servo_energy'])} |",
         f"| HM CV motor (ideal speed) | {_f(r['cv_peak_torque'])} | {_f(ev_hm['cv_rms'])} | {_f(ev_hm['cv_energy'])} |"]
    for name, label in (("direct", "direct drive, own linkage optimised"),
                        ("direct_hm_linkage", "direct drive of the HM's optimum linkage"),
                        ("direct_shipped_linkage", "direct drive of today's shipped linkage (motion optimised)"),
                        ("hm_shipped_unoptimised", "HM servo, today's shipped machine and servo motion")):
        e = b.get(name)
        if e is not None:
            L.append(f"| {label} | {_f(e['peak'])} | {_f(e['rms'])} | {_f(e['energy'])} |")
    L += ["", f"Ratios, HM servo / optimised direct drive: peak **{r['ratio_peak']:.3f}** (target <= 0.25), energy "
          f"**{r['ratio_energy']:.3f}** (target <= 0.15). Literature (Tso & Li 2008, a servo press with a flywheel, "
          "blanking): the servo supplied 15 % of the flywheel torque and 12 % of the stamping energy.", "",
          f"Flywheel {d['flywheel']:.4g} kg m^2; CV ripple estimate (coefficient of fluctuation) "
          f"{r['cv_ripple_estimate']:.4f}; torsion spring: none (not modelled, see docs/hm_design.md).", "",
          "What is held equal between HM and direct drive: the linkage family and branch, the task (stroke, dwell, "
          "key point, cycle rate, the process load in time and the work it absorbs), the constraints (singularity, "
          "transmission angles, ratios, torque and speed limits) and the optimiser (same variables for geometry "
          "and counterweights, same nodes and starts). The direct drive locks the servo crank (its angle a "
          f"variable) and drives the CV crank with a free periodic law ({spec.direct_crank}, "
          f"{spec.direct_harmonics} harmonics); it has no flywheel.", "",
          "## Proof on the verified C", "",
          f"Gate on `params.toml`: {'passed' if r['gate']['passed'] else 'FAILED'} (`{r['gate']['command']}`, "
          "log `gate.log`).", "",
          f"C loop (`scenario.toml`): {cl['cycles']} cycles, dt = {cl['dt']:g} s, CV slip motor with the flywheel, "
          "servo under sliding mode with a boundary layer (model masses and inertias off by "
          f"{spec.closed_loop['model_error']:+.0%}), process load on; figures from the last cycle.", "",
          "| quantity | C loop | bound |", "|---|---:|---:|",
          f"| CV speed ripple (max-min)/mean | {cl['cv_ripple']:.4f} | {spec.cv_ripple:g} |",
          f"| output top error [m] | {cl['task']['top_error']:.3g} | {spec.top_tol:g} |",
          f"| output bottom error [m] | {cl['task']['bottom_error']:.3g} | {spec.bottom_tol:g} |",
          f"| dwell error [m] | {cl['task']['dwell_error']:.3g} | {spec.dwell_band:g} |"]
    for i, kp in enumerate(spec.key_points):
        L.append(f"| key point {i} error [m] | {cl['task'][f'key_point_{i}_error']:.3g} | {kp.tolerance:g} |")
    L += [f"| tracking error against the designed law [m] | {cl['tracking_error_max']:.3g} | |",
          f"| servo peak / rms torque [N m] | {cl['servo']['peak']:.4g} / {cl['servo']['rms']:.4g} | |",
          f"| servo energy [J] | {cl['servo']['energy']:.4g} | |",
          f"| CV motor peak / rms torque [N m] | {cl['cv']['peak']:.4g} / {cl['cv']['rms']:.4g} | |",
          f"| CV motor energy [J] | {cl['cv']['energy']:.4g} | |", "",
          f"Within the task tolerance in the C loop: **{'yes' if cl['within_tolerance'] else 'no'}**. C-loop servo "
          f"peak / optimised direct drive peak: {cl['servo']['peak'] / r['direct_peak_torque']:.3f}; energy: "
          f"{cl['servo']['energy'] / r['direct_energy']:.3f}.", "",
          "## Starts", "", "| drive | start | status | iterations | objective | nodes | dense-grid feasible | "
          "worst dense constraint |", "|---|---:|---|---:|---:|---:|---|---|"]
    for drive, atts in d["starts"].items():
        for a in atts:
            w = a["worst_dense_violation"]
            L.append(f"| {drive} | {a['start'] + 1} | {a['status']} | {a['iterations']} | {a['objective']:.5g} | "
                     f"{a['nodes']} | {'yes' if a['feasible_on_dense_grid'] else 'no'} | {w['name']} "
                     f"({w['violation']:.2g}) |")
    hm_ok = [a["objective"] for a in d["starts"]["hm"] if a["feasible_on_dense_grid"]]
    if hm_ok:
        L += ["", f"HM spread over the feasible starts: objective {min(hm_ok):.5g} .. {max(hm_ok):.5g} "
              f"({len(hm_ok)} of {len(d['starts']['hm'])} feasible)."]
    L += ["", "## Binding constraints at the HM optimum (relative slack < 1e-4, dense grid)", ""]
    for v in d["binding"][:15]:
        ang = "" if v["slack_angle"] is None else f" at cycle angle {v['slack_angle']:.3f} rad"
        L.append(f"- {v['name']}{ang} (slack {v['slack']:.2g})")
    L += ["", "## Pareto front (servo energy minimised, servo peak bounded; first row: the peak optimum)", "",
          "| peak bound [N m] | servo energy [J] | servo peak [N m] | status |", "|---:|---:|---:|---|"]
    for f in d["pareto"]:
        L.append(f"| {_f(f['peak_bound'])} | {_f(f['energy'])} | {_f(f['peak'])} | {f['status']} |")
    L += ["", f"Design time {r['design_seconds']:.0f} s (all starts, baselines and front); with gate and C loop "
          f"{r['total_seconds']:.0f} s.", "", "Figures: " + ", ".join(f"`{f}`" for f in d["figures"]) + ".", ""]
    return "\n".join(L)
