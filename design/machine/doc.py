"""``python -m hmgen.design.machine.doc RUN_DIR [RUN_DIR ...]``: docs/hm_design.md and its figures from runs.

Every number in the document is read from the runs' ``design.json`` (written by ``hmgen design-machine``);
nothing is typed.  The first run's figures are copied to ``docs/hm_design_<name>.png``; further runs'
Pareto figures to ``docs/hm_design_<mechanism>_pareto.png``.
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

from .report import targets
from .spec import load_spec


def _f(v, fmt=".3f"):
    return "n/a" if v is None else format(v, fmt)


def _task(name, d, spec) -> list[str]:
    r = d["results"]
    cl = r["closed_loop"]
    b = d["baselines"]
    L = [f"## {name}: `{spec.path.name}`", "",
         f"Servo peak torque minimised subject to servo energy <= {spec.energy_bound:g} x the optimised direct "
         f"drive's ({_f(r['energy_bound'], '.4g')} J), the bound swept for the Pareto front; "
         + (f"the design is the front's point that meets every target in the C loop with the largest least "
            f"relative margin (energy bound {r['chosen_energy_fraction']:g} x direct, least margin "
            f"{_f(r['chosen_margin'])})" if r.get("select") == "c_loop" else "the design is that bound's optimum")
         + f"; {spec.starts} seeded starts per optimisation, "
         f"{spec.nodes} nodes, constraints re-checked on {spec.check_factor} x {spec.nodes} points.", "",
         "| | HM servo, model | HM servo, C loop | optimised direct drive | ratio, model | ratio, C loop | target |",
         "|---|---:|---:|---:|---:|---:|---:|",
         f"| peak torque [N m] | {_f(r['servo_peak_torque'], '.4g')} | {_f(cl['servo']['peak'], '.4g')} | "
         f"{_f(r['direct_peak_torque'], '.4g')} | {_f(r['ratio_peak'])} | {_f(r['c_loop_ratio_peak'])} | <= 0.25 |",
         f"| energy per cycle int abs(P) dt [J] | {_f(r['servo_energy'], '.4g')} | {_f(cl['servo']['energy'], '.4g')} | "
         f"{_f(r['direct_energy'], '.4g')} | {_f(r['ratio_energy'])} | {_f(r['c_loop_ratio_energy'])} | <= 0.15 |",
         f"| CV speed ripple | {_f(r['cv_ripple_estimate'], '.4f')} (estimate) | {_f(cl['cv_ripple'], '.4f')} | | | "
         f"| <= 0.05 |", "",
         "Targets (the C loop's values count):", ""]
    for tname, v, bnd, ok in targets(d):
        if ok:
            how = "met" + (f", margin {100 * (bnd - v) / bnd:.0f} % of the bound" if v is not None else "")
        else:
            how = f"**missed** by {v - bnd:.4g} ({100 * (v - bnd) / bnd:.1f} % over)" if v is not None else "**missed**"
        L.append(f"- {tname}: {(_f(v, '.0f' if 'time' in tname else '.4f') + ' ') if v is not None else ''}-> {how}")
    dpo, deo = r["direct_peak_optimum"], r["direct_energy_optimum"]
    L += ["", f"The direct drive is optimised from the same starts, nodes and constraints as the HM, twice: for "
          f"peak ({_f(dpo['peak'], '.4g')} N m, {_f(dpo['energy'], '.4g')} J) and for energy "
          f"({_f(deo['peak'], '.4g')} N m, {_f(deo['energy'], '.4g')} J); each ratio divides by the direct drive's "
          f"own optimum of that quantity. Against the peak-optimal direct drive's energy the HM's ratio would be "
          f"{_f(r['ratio_energy_vs_peak_optimum'])}.", "",
          f"C loop ({cl['cycles']} cycles, dt {cl['dt']:g} s, slip motor with the {d['flywheel']:.3g} kg m^2 "
          f"flywheel, sliding mode on a model {spec.closed_loop['model_error']:+.0%} off, load on; last cycle): top / "
          f"bottom / dwell / key-point errors "
          + " / ".join(f"{1e3 * cl['task'][k]:.2f}" for k in ("top_error", "bottom_error", "dwell_error"))
          + " / " + " / ".join(f"{1e3 * cl['task'][f'key_point_{i}_error']:.2f}" for i in range(len(spec.key_points)))
          + f" mm against {1e3 * spec.top_tol:g} / {1e3 * spec.bottom_tol:g} / {1e3 * spec.dwell_band:g} / "
          + " / ".join(f"{1e3 * k.tolerance:g}" for k in spec.key_points)
          + f" mm (within: {'yes' if cl['within_tolerance'] else 'no'}); tracking error against the designed law "
          f"{1e3 * cl['tracking_error_max']:.3f} mm; CV mean speed {cl['cv_mean_speed']:.4f} rad/s. Gate on the "
          f"optimum's parameters: {'passed' if r['gate']['passed'] else 'FAILED'}.", ""]
    sm = r["closed_loop"]["servo"]
    L += [f"Why the C-loop energy differs from the model's ({_f(r['servo_energy'], '.4g')} -> "
          f"{_f(sm['energy'], '.4g')} J, {100 * (sm['energy'] / r['servo_energy'] - 1):+.1f} %): the model "
          "assumes the CV crank turns at exactly constant speed and the servo follows its law exactly. In the "
          f"C loop the slip motor lets the CV speed ripple ({100 * cl['cv_ripple']:.2f} %), so the servo, "
          "phase-locked to the CV angle, moves with a time-varying speed (its velocity and acceleration are "
          "those of the law times the CV speed and its derivative), and the sliding-mode controller adds a "
          "correction torque against its model error (masses and inertias "
          f"{spec.closed_loop['model_error']:+.0%}) and the tracking error; int abs(P) dt counts every "
          "such correction, motoring or braking. (These are the mechanisms; their shares are not separated by a "
          "measurement here.)", ""]
    pk = [f for f in d["pareto"] if f.get("c_loop_servo_peak_angle") is not None and f.get("peak")]
    if pk:
        L += [f"The C-loop servo peak against the model's, per point of the front (energy bound: model -> C loop, "
              f"and where the C loop's peak occurs, cycle angle / time into the load's period; the load acts from {spec.load['start']:g} to "
              f"{spec.load['stop']:g} s with {spec.load['ramp']:g} s ramps, the dwell from {spec.dwell[0]:g} rad): "
              + "; ".join(f"{f['energy_fraction']:g}: {f['peak']:.4g} -> {f['c_loop_servo_peak']:.4g} N m "
                          f"({100 * (f['c_loop_servo_peak'] / f['peak'] - 1):+.0f} %, at "
                          f"{_f(f.get('c_loop_servo_peak_angle'))} rad / {_f(f.get('c_loop_servo_peak_load_time'))} s)"
                          for f in pk)
              + ". The load is applied in time and the servo law in CV angle: with the slip motor's speed ripple and "
              "its mean speed below nominal, the load's ramps arrive at other CV angles than the model's, and a "
              "design whose servo torque has a sharp feature at a ramp pays for it in the feedback correction "
              "there (the shift is the mechanism read from where the peak occurs, not a separate measurement).", ""] \
            if spec.load else []
    L += ["Pareto front (servo peak minimised with its energy bounded; every feasible point run in the C loop):", "",
          "| energy bound / direct | peak ratio, model | energy ratio, model | peak ratio, C loop | "
          "energy ratio, C loop | CV ripple, C loop | within tolerance | meets both (C loop) |",
          "|---:|---:|---:|---:|---:|---:|---|---|"]
    for f in d["pareto"]:
        both = (f.get("c_loop_ratio_peak") is not None and f["c_loop_ratio_peak"] <= 0.25
                and f["c_loop_ratio_energy"] <= 0.15 and f["c_loop_cv_ripple"] <= 0.05
                and f["c_loop_within_tolerance"])
        L.append(f"| {f['energy_fraction']:g}{' (chosen)' if f.get('chosen') else ''} | "
                 f"{_f(f.get('ratio_peak'))} | {_f(f.get('ratio_energy'))} | {_f(f.get('c_loop_ratio_peak'))} | "
                 f"{_f(f.get('c_loop_ratio_energy'))} | {_f(f.get('c_loop_cv_ripple'), '.4f')} | "
                 f"{'' if f.get('c_loop_within_tolerance') is None else ('yes' if f['c_loop_within_tolerance'] else 'no')} | "
                 f"{'yes' if both else ('no' if f.get('feasible', True) else 'infeasible: ' + f['worst']['name'])} |")
    L += ["", "Starts (each an IPOPT solve; dense-grid feasible = every task constraint met on the dense grid):", "",
          "| run | converged feasible | objective best .. worst | iterations | statuses |",
          "|---|---:|---|---|---|"]
    for run, atts in d["starts"].items():
        ok = [a for a in atts if a["feasible_on_dense_grid"]]
        objs = [a["objective"] for a in ok]
        sts = sorted({a["status"] for a in atts})
        bad = [f"{a.get('label') or 'start ' + str(a['start'] + 1)}: {a['status']}, worst on the dense grid "
               f"{a['worst_dense_violation']['name']}" for a in atts if not a["feasible_on_dense_grid"]]
        L.append(f"| {run} | {len(ok)} / {len(atts)} | "
                 f"{(format(min(objs), '.5g') + ' .. ' + format(max(objs), '.5g')) if objs else 'n/a'} | "
                 f"{', '.join(str(a['iterations']) for a in atts)} | {', '.join(sts)}"
                 f"{'; failed: ' + '; '.join(bad) if bad else ''} |")
    L += ["", "Other baselines (same task, dense grid): "
          + "; ".join(f"{lab} {_f(b[k]['peak'], '.4g')} N m / {_f(b[k]['energy'], '.4g')} J"
                      for k, lab in (("direct_hm_linkage", "the direct drive of the HM's linkage"),
                                     ("direct_shipped_linkage", "of today's shipped linkage"),
                                     ("hm_shipped_unoptimised", "the shipped HM with its servo motion, not optimised"))
                      if b.get(k)) + ".", ""]
    if d["binding"]:
        L += ["Binding constraints at the chosen design (dense grid): "
              + "; ".join(f"{v['name']}" + ("" if v["slack_angle"] is None else f" at {v['slack_angle']:.3f} rad")
                          for v in d["binding"][:8]) + ".", ""]
    ph = "; ".join(f"{k} {v:.0f} s" for k, v in r["phases"].items())
    L += [f"Run time: design {r['design_seconds']:.0f} s wall / {r['design_cpu_seconds']:.0f} s CPU "
          f"({r['workers']} processes), whole run with gate and C loops {r['total_seconds']:.0f} s wall / "
          f"{r['total_cpu_seconds']:.0f} s CPU (phases: {ph}).", ""]
    return L


def main(argv=None) -> int:
    runs = [Path(a) for a in (sys.argv[1:] if argv is None else argv)]
    docs = Path(__file__).resolve().parents[2] / "docs"
    L = ["# Co-design of the hybrid machine (issue 22)", "",
         "`hmgen design-machine SPEC --out DIR` (`python -m hmgen.design.machine`, `make design-machine`; code in "
         "`design/machine/`). This page is generated by `python -m hmgen.design.machine.doc "
         + " ".join(str(r) for r in runs) + "` from the runs' `design.json`: every number is measured in those runs "
         "(the machine: 2 cores, shared with other jobs during the runs).", "",
         "## What is designed", "",
         "Free: the link lengths and offsets of `[variables.geometry]`; a counterweight (mass, signed position) on "
         "every link, composed into m, Lc, I (`composition.py`, parallel-axis theorem; bars keep their "
         "cross-section when stretched); the CV flywheel; the servo as a Fourier series in the CV angle; the CV "
         "phase. The direct drive has the same geometry and counterweight variables, locks the servo crank (its "
         "angle a variable) and drives the crank with a free periodic law; no flywheel. Exact first derivatives "
         "from the derived model (CasADi, p symbolic); IPOPT with an L-BFGS Hessian of memory 30 (the default 6 "
         "left 3 of 4 seven-bar starts at the iteration limit); the servo energy int abs(P) dt as an exact "
         "smooth slack form (P = P+ - P-), so bounding or minimising it converges like the peak epigraph; the "
         "starts run in 2 processes.", "",
         "Left out (not expressible in the shipped descriptions): the servo pivot's height, mass centres off a "
         "link's axis, a ram line that is not vertical; no torsion spring (the C loop has no spring element).", "",
         "Literature: Tso & Li 2008 (a servo press with a flywheel, blanking experiments): the servo supplied "
         "15 % of the flywheel torque and 12 % of the stamping energy. Here the comparison is against a direct "
         "drive optimised as fairly as the HM, not against the flywheel's torque; the ratios below sit next to "
         "those 15 % / 12 %.", ""]
    for i, run in enumerate(runs):
        d = json.loads((run / "design.json").read_text())
        spec = load_spec(d.get("spec") or (Path(__file__).resolve().parents[2] / "design" / "specs"
                                            / f"{d['mechanism']}_press.toml"))
        L += _task(d["mechanism"], d, spec)
        L += [f"Figures: " + ", ".join(f"`hm_design_{'' if i == 0 else d['mechanism'] + '_'}{f}`"
                                       for f in (d["figures"] if i == 0 else ["pareto.png"])), ""]
        for f in (d["figures"] if i == 0 else ["pareto.png"]):
            shutil.copyfile(run / f, docs / f"hm_design_{'' if i == 0 else d['mechanism'] + '_'}{f}")
    (docs / "hm_design.md").write_text("\n".join(L), encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
