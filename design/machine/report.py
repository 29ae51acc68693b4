"""DIR/report.md of a co-design, written from design.json's dict alone (every number measured in the run)."""

from __future__ import annotations

import json
from pathlib import Path


def _f(v, fmt=".4g"):
    return "n/a" if v is None else format(v, fmt)


def _pct(v):
    return "n/a" if v is None else f"{100 * v:.1f} %"


def targets(d) -> list[tuple]:
    """(target, measured value, bound, met) for the issue's targets, the C loop's values counting."""
    r = d["results"]
    cl = r["closed_loop"]
    return [("HM servo peak torque / direct drive's (C loop)", r["c_loop_ratio_peak"], 0.25,
             r["c_loop_ratio_peak"] <= 0.25),
            ("HM servo energy per cycle / direct drive's (C loop)", r["c_loop_ratio_energy"], 0.15,
             r["c_loop_ratio_energy"] <= 0.15),
            ("CV speed ripple (C loop)", cl["cv_ripple"], 0.05, cl["cv_ripple"] <= 0.05),
            ("output within the task tolerance (C loop)", None, None, bool(cl["within_tolerance"])),
            ("design time, all starts, wall [s]", r["design_seconds"], 600.0, r["design_seconds"] <= 600.0)]


def report(spec, d) -> str:
    r = d["results"]
    b = d["baselines"]
    cl = r["closed_loop"]
    L = [f"# Co-design of the {spec.mechanism} hybrid machine ({spec.path.name})", "",
         f"Task: output {'xy'[spec.axis]} from {spec.bottom:g} m to {spec.top:g} m (+-{spec.bottom_tol:g} / "
         f"{spec.top_tol:g} m), dwell {spec.dwell[0]:g} .. {spec.dwell[1]:g} rad within +-{spec.dwell_band:g} m, "
         f"{spec.rate:g} rad/s, process load {spec.load['force'] if spec.load else 'none'} N, process work >= "
         f"{spec.process_work:g} J per cycle, {len(spec.key_points)} key point(s). Motor torque = inverse dynamics "
         "- J^T F of the load.", "",
         f"Objective: servo peak torque minimised subject to servo energy <= {spec.energy_bound:g} x the optimised "
         f"direct drive's ({_f(r['energy_bound'])} J), the bound swept for the Pareto front; the design "
         + ("is the front's point that meets every target in the C loop with the largest least relative margin: "
            f"energy bound {r['chosen_energy_fraction']:g} x direct, margin {_f(r['chosen_margin'], '.3f')}"
            if r.get("select") == "c_loop" else "is that bound's optimum")
         + ". The direct drive is optimised twice from the same starts "
         "(peak, energy); each ratio's denominator is the direct drive's own optimum of that quantity "
         f"(peak {_f(r['direct_peak_torque'])} N m, energy {_f(r['direct_energy'])} J).", "",
         "## Targets", "", "| target | measured | bound | met |", "|---|---:|---:|---|"]
    for name, v, bnd, ok in targets(d):
        fmt = ".0f" if "time" in name else ".4f"
        L.append(f"| {name} | {_f(v, fmt) if v is not None else ('yes' if ok else 'no')} | "
                 f"{_f(bnd, 'g') if bnd is not None else 'task'} | {'yes' if ok else '**no**'} |")
    L += ["", "## Result (optimiser's model on 2048 samples; C loop)", "",
          "| drive | motor peak [N m] | rms [N m] | energy int abs(P) dt [J] |", "|---|---:|---:|---:|",
          f"| HM servo (chosen design), model | {_f(r['servo_peak_torque'])} | {_f(r['servo_rms_torque'])} | "
          f"{_f(r['servo_energy'])} |",
          f"| HM servo (chosen design), C loop | {_f(cl['servo']['peak'])} | {_f(cl['servo']['rms'])} | "
          f"{_f(cl['servo']['energy'])} |",
          f"| HM CV motor, model (ideal speed) | {_f(r['cv_peak_torque'])} | {_f(r.get('cv_rms_torque'))} | "
          f"{_f(r.get('cv_energy'))} |",
          f"| HM CV slip motor, C loop | {_f(cl['cv']['peak'])} | {_f(cl['cv']['rms'])} | {_f(cl['cv']['energy'])} |"]
    for name, label in (("direct", "direct drive, own linkage, min peak"),
                        ("direct_min_energy", "direct drive, own linkage, min energy"),
                        ("direct_hm_linkage", "direct drive of the HM's linkage (motion optimised)"),
                        ("direct_shipped_linkage", "direct drive of today's shipped linkage (motion optimised)"),
                        ("hm_shipped_unoptimised", "HM servo, today's shipped machine and servo motion")):
        e = b.get(name)
        if e is not None:
            L.append(f"| {label} | {_f(e['peak'])} | {_f(e['rms'])} | {_f(e['energy'])} |")
    L += ["", f"Ratios HM servo / direct drive: peak {r['ratio_peak']:.3f} (model), {r['c_loop_ratio_peak']:.3f} "
          f"(C loop), target <= 0.25; energy {r['ratio_energy']:.3f} (model), {r['c_loop_ratio_energy']:.3f} "
          f"(C loop), target <= 0.15 (against the peak-optimal direct drive's energy: "
          f"{r['ratio_energy_vs_peak_optimum']:.3f}, model). Literature (Tso & Li 2008, a servo press with a "
          "flywheel, blanking): the servo supplied 15 % of the flywheel torque and 12 % of the stamping energy.", "",
          f"Flywheel {d['flywheel']:.4g} kg m^2; CV ripple estimate (coefficient of fluctuation) "
          f"{r['cv_ripple_estimate']:.4f}; torsion spring: none (not modelled).", "",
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
          f"| CV mean speed [rad/s] | {cl['cv_mean_speed']:.4f} | {spec.rate:g} |", "",
          f"Within the task tolerance in the C loop: **{'yes' if cl['within_tolerance'] else 'no'}**.", "",
          "## Pareto front (servo peak minimised, servo energy bounded; every feasible point run in the C loop)", "",
          "| energy bound / direct | peak / direct (model) | energy / direct (model) | peak / direct (C loop) | "
          "energy / direct (C loop) | CV ripple (C loop) | within tolerance | status |",
          "|---:|---:|---:|---:|---:|---:|---|---|"]
    for f in d["pareto"]:
        mark = " (chosen)" if f.get("chosen") else ""
        L.append(f"| {f['energy_fraction']:g}{mark} | {_f(f.get('ratio_peak'), '.3f')} | "
                 f"{_f(f.get('ratio_energy'), '.3f')} | {_f(f.get('c_loop_ratio_peak'), '.3f')} | "
                 f"{_f(f.get('c_loop_ratio_energy'), '.3f')} | {_f(f.get('c_loop_cv_ripple'), '.4f')} | "
                 f"{'' if f.get('c_loop_within_tolerance') is None else ('yes' if f['c_loop_within_tolerance'] else 'no')}"
                 f" | {f['status']}{'' if f.get('feasible', True) else ' (infeasible: ' + f['worst']['name'] + ')'} |")
    L += ["", "## Starts", "", "| run | start | status | iterations | objective | nodes | dense-grid feasible | "
          "worst dense constraint | wall [s] |", "|---|---:|---|---:|---:|---:|---|---|---:|"]
    for drive, atts in d["starts"].items():
        for a in atts:
            w = a["worst_dense_violation"]
            L.append(f"| {drive} | {a['start'] + 1} | {a['status']} | {a['iterations']} | {a['objective']:.5g} | "
                     f"{a['nodes']} | {'yes' if a['feasible_on_dense_grid'] else '**no**'} | {w['name']} "
                     f"({w['violation']:.2g}) | {a.get('wall_seconds', a['seconds'])} |")
    for drive in ("hm", "direct_min_peak", "direct_min_energy"):
        ok = [a["objective"] for a in d["starts"][drive] if a["feasible_on_dense_grid"]]
        if ok:
            L += ["", f"{drive}: {len(ok)} of {len(d['starts'][drive])} starts converged feasible; objective "
                  f"{min(ok):.5g} .. {max(ok):.5g} (spread {max(ok) - min(ok):.3g})."]
    L += ["", "## Binding constraints at the HM optimum (relative slack < 1e-4, dense grid)", ""]
    for v in d["binding"][:15]:
        ang = "" if v["slack_angle"] is None else f" at cycle angle {v['slack_angle']:.3f} rad"
        L.append(f"- {v['name']}{ang} (slack {v['slack']:.2g})")
    ph = "; ".join(f"{k} {v:.0f} s" for k, v in r["phases"].items())
    L += ["", f"Design time {r['design_seconds']:.0f} s wall, {r['design_cpu_seconds']:.0f} s CPU "
          f"({r['workers']} worker processes; all starts, baselines and front); with gate and C loops "
          f"{r['total_seconds']:.0f} s wall, {r['total_cpu_seconds']:.0f} s CPU. Phases: {ph}.", "",
          "Figures: " + ", ".join(f"`{f}`" for f in d["figures"]) + ".", ""]
    return "\n".join(L)


def main(argv=None):
    """``python -m hmgen.design.machine.report SPEC DIR``: rewrite DIR/report.md from DIR/design.json."""
    import sys

    from .spec import load_spec

    a = sys.argv[1:] if argv is None else argv
    d = json.loads((Path(a[1]) / "design.json").read_text())
    (Path(a[1]) / "report.md").write_text(report(load_spec(a[0]), d), encoding="utf-8")


if __name__ == "__main__":
    main()
