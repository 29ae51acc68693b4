"""The identified model in control (issue 14, item 4), end to end.

``python -m hmgen identified-control --out DIR`` runs the simulated
identification experiment (``scenarios/identification_experiment.toml``:
the Table 1 machine with joint friction, a 16-bit encoder and noisy torque
sensors, followed under computed torque), writes what its sensors log,
identifies the base parameters and the friction from that CSV alone, and
runs the paper's scenario twice: with its Table 2 model and with the
identified one in every controller.  ``DIR/report.md`` compares the
controllers' errors with the exact-model floor and explains the gap that
is left: the tracking error that the remaining parameter error predicts
through computed torque's error dynamics, joint by joint and parameter by
parameter, against the continuous-time run, where no sampling adds to it.

The experiment's plant is the paper's plant plus friction; the paper's
scenario keeps its frictionless plant, so the identified friction is
reported but not used.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

import hmgen
from scipy import signal

from hmgen.runtime.errors import HmgenError
from hmgen.sim.metrics import rms
from hmgen.runtime.params import load_params
from hmgen.sim.run import Paths, run
from hmgen.ident import identify

EXPERIMENT = hmgen.scenario_path("identification_experiment")
PAPER = hmgen.scenario_path("paper")
# The experiment's machine: its lengths and g are what a user measures with
# a ruler; its masses and inertias are the identification's prior only.
GEOMETRY_MODEL = "true"
# Cases of the paper's scenario that use the estimated model and whose
# errors the report compares, with the exact-model rows they are held to.
COMPARED = (("ct_estimated", "ct_exact"), ("ct_estimated_continuous", "ct_exact_continuous"),
            ("ct_estimated_matched", None), ("smc_estimated", None), ("smc_estimated_boundary_layer", None),
            ("adaptive_estimated", None))


def predicted_error(lib, scenario, case, p_model: np.ndarray, theta_err: np.ndarray, t: np.ndarray):
    """Tracking error that a model error ``theta_hat - theta`` predicts for
    computed torque in continuous time, and the per-parameter torque error.

    Along the desired path the controller's model gives a torque off by
    dtau = Y(q_d, dq_d, ddq_d) (theta_hat - theta); to first order in e, the
    closed loop is D_hat (dde + Kv de + Kp e) = -dtau, one linear filter per
    joint driven by -D_hat^-1 dtau.  Returns (e [len(t), nq], dtau
    [len(t), nq], per-parameter rms of Y_j dtheta_j [nq, ntheta])."""
    q, dq, ddq = scenario.trajectory.evaluate(t)
    mode = scenario.mode
    dtau = np.empty_like(q)
    w = np.empty_like(q)
    part = np.zeros((len(t), q.shape[1], len(theta_err)))
    for k in range(len(t)):
        Y = np.asarray(lib.regressor(scenario.p_plant, mode, q[k], dq[k], ddq[k]))
        part[k] = Y * theta_err
        dtau[k] = Y @ theta_err
        w[k] = -np.linalg.solve(np.asarray(lib.mass_matrix(p_model, mode, q[k])), dtau[k])
    kp, kv = np.asarray(case.gains["Kp"], float), np.asarray(case.gains["Kv"], float)
    e = np.empty_like(q)
    for i in range(q.shape[1]):
        sys_i = signal.lti([1.0], [1.0, kv[i], kp[i]])
        _, e[:, i], _ = signal.lsim(sys_i, w[:, i], t)
    return e, dtau, rms(part)


def _pair(v, scale=1e3, fmt="{:.4g}") -> str:
    return " / ".join(fmt.format(x * scale) for x in v)


def study(out: Path, paths: Paths | None = None, log=print) -> dict:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    csv = out / "experiment_measured.csv"
    exp = run(EXPERIMENT, out / "experiment", paths, figs=False, log=log, force=True,
              measured_csv=csv, measured_case_name=None)
    geometry = exp.scenario.models[GEOMETRY_MODEL].path
    if identify.main(["--data", str(csv), "--geometry", str(geometry), "--out", str(out / "identified")]) != 0:
        raise HmgenError("the identification of the simulated experiment failed (see above)")
    ident = json.loads((out / "identified" / "identified.json").read_text())
    identified = out / "identified" / "identified.toml"
    table2 = run(PAPER, out / "paper_table2", paths, figs=False, log=log, force=True)
    ided = run(PAPER, out / "paper_identified", paths, figs=False, log=log, force=True,
               model_overrides={"estimated": identified})

    from hmgen.runtime.binding import library
    sc = ided.scenario
    lib = library(sc.mechanism)
    theta = np.asarray(lib.base_parameters(sc.p_plant))
    theta_hat = np.asarray(ident["theta"])
    p_hat = load_params(identified, sc.mechanism, lib=lib)
    t = np.arange(0.0, sc.horizon + 0.5 * sc.dt * sc.output_every, sc.dt * sc.output_every)
    case = sc.case("ct_estimated_continuous")
    e_pred, dtau, parts = predicted_error(lib, sc, case, p_hat, theta_hat - theta, t)
    m2, mi = table2.metrics["cases"], ided.metrics["cases"]
    doc = {
        "theta_names": ident["theta_names"], "theta_true": theta.tolist(), "theta_hat": theta_hat.tolist(),
        "theta_std": ident["theta_std"], "friction": ident["friction"],
        "condition_number": ident["condition_number"], "samples_used": ident["samples_used"],
        "filter": ident["filter"],
        "rms_error": {name: {"table2": m2[name]["rms_error"], "identified": mi[name]["rms_error"],
                             **({"exact": m2[ref]["rms_error"]} if ref else {})}
                      for name, ref in COMPARED},
        "predicted_continuous_ct_rms_error": rms(e_pred).tolist(),
        "model_torque_error_rms": rms(dtau).tolist(),
        "gains": {k: list(case.gains[k]) for k in ("Kp", "Kv")},
        "paper_plant": Path(sc.models["plant"].given).name,
        "paper_estimated": Path(table2.scenario.models["estimated"].given).name,
        "model_torque_error_rms_by_parameter": parts.tolist(),
    }
    (out / "summary.json").write_text(json.dumps(doc, indent=1, sort_keys=True) + "\n")
    (out / "report.md").write_text(_report(doc, sc, case, exp.scenario))
    return doc


def _experiment_text(ex) -> str:
    """What the experiment's plant and sensors add to the paper's machine, from its scenario."""
    a, se = ex.actuation, ex.sensors
    parts = []
    if a is not None:
        parts.append(f"viscous friction {_pair(a.viscous, 1.0, '{:g}')} N m s/rad and smooth Coulomb friction "
                     f"{_pair(a.coulomb, 1.0, '{:g}')} N m")
    if se is not None:
        if se.counts_per_rev:
            parts.append(f"an encoder of {se.counts_per_rev} counts per revolution")
        parts.append(f"torque noise of {_pair(se.torque_sigma, 1e3, '{:g}')} mN m (sigma)")
        if se.delay_samples:
            parts.append(f"a torque delay of {se.delay_samples} samples")
    return ", ".join(parts) if parts else "no friction and exact sensors"


def _report(doc, sc, case, ex) -> str:
    names = doc["theta_names"]
    th, th_hat, sd = (np.asarray(doc[k]) for k in ("theta_true", "theta_hat", "theta_std"))
    flt = doc["filter"]
    L = ["# The identified model in control", "",
         "Written by `python -m hmgen identified-control` (`sim/identified_control.py`); do not edit.", "",
         f"**Experiment.** `sim/scenarios/identification_experiment.toml`: its plant ({Path(ex.models['plant'].given).name}) "
         f"with {_experiment_text(ex)}, followed under computed torque along a multi-harmonic excitation for "
         f"{ex.horizon:g} s.  What its sensors log is the only input of "
         f"`python -m hmgen identify` ({doc['samples_used']} samples used; {flt['type']}, cut-off "
         f"{flt['cutoff_hz']:.1f} Hz {flt['cutoff_source']}; condition number {doc['condition_number']:.3g}).", "",
         f"| base parameter | {doc['paper_plant']} (truth) | identified | std | error / std |",
         "|---|---:|---:|---:|---:|"]
    for n, a, b, s in zip(names, th, th_hat, sd):
        L.append(f"| `{n}` | {a:.6g} | {b:.6g} | {s:.3g} | {(b - a) / s:+.2f} |")
    L += ["", f"**Control.** The paper's scenario (`sim/scenarios/paper.toml`, plant {doc['paper_plant']}"
          f"{' without friction' if sc.actuation is None else ''}, {sc.horizon:g} s, dt = {sc.dt:g} s) with its "
          f"`estimated` model ({doc['paper_estimated']}) replaced by the identified one: rms tracking error "
          "q1 / q2 [mrad].", "",
          f"| case | {doc['paper_estimated']} | identified model | exact model |", "|---|---:|---:|---:|"]
    for name, r in doc["rms_error"].items():
        exact = _pair(r["exact"]) if "exact" in r else "-"
        L.append(f"| `{name}` | {_pair(r['table2'])} | {_pair(r['identified'])} | {exact} |")
    ct, ctc = doc["rms_error"]["ct_estimated"], doc["rms_error"]["ct_estimated_continuous"]
    fall = np.asarray(ct["table2"]) / np.asarray(ct["identified"])
    above = np.asarray(ct["identified"]) / np.asarray(ct["exact"])
    pred = np.asarray(doc["predicted_continuous_ct_rms_error"])
    parts = np.asarray(doc["model_torque_error_rms_by_parameter"])
    L += ["", f"With the paper's gains (Kp = {tuple(case.gains['Kp'])}, Kv = {tuple(case.gains['Kv'])}) computed "
          f"torque's rms error falls by {fall[0]:.0f}x / {fall[1]:.0f}x from {doc['paper_estimated']} to the "
          f"identified model, and stays {above[0]:.1f}x / {above[1]:.1f}x above the exact model's sampled floor.", "",
          "**Why it is not lower.** Two causes, measured separately:", "",
          f"- *Sampling.*  With the exact model the sampled controller still errs by "
          f"{_pair(ct['exact'])} mrad (the zero-order hold at the paper's low gains); in continuous time "
          f"the exact model's error is {_pair(ctc['exact'], fmt='{:.2g}')} mrad.",
          f"- *The parameter error that is left.*  Along the desired path the identified model's torque is off "
          f"by {_pair(doc['model_torque_error_rms'], fmt='{:.3g}')} mN m rms (Y (theta_hat - theta)).  Through "
          f"computed torque's error dynamics, D_hat (dde + Kv de + Kp e) = -Y (theta_hat - theta), that predicts "
          f"{_pair(pred)} mrad in continuous time; the continuous-time run gives {_pair(ctc['identified'])} mrad.",
          "", "The model-torque error by base parameter (rms of Y_j dtheta_j along the path, q1 / q2 [mN m]):", "",
          "| base parameter | q1 | q2 |", "|---|---:|---:|"]
    for j, n in enumerate(names):
        L.append(f"| `{n}` | {parts[0, j] * 1e3:.3g} | {parts[1, j] * 1e3:.3g} |")
    worst = [names[int(np.argmax(parts[i]))] for i in range(parts.shape[0])]
    idle = [n for j, n in enumerate(names) if not np.any(parts[:, j])]
    z = np.max(np.abs((th_hat - th) / sd))
    L += ["", f"The largest share is `{worst[0]}` on q1 and `{worst[1]}` on q2."
          + (f"  {', '.join(f'`{n}`' for n in idle)} cannot matter on this path: "
             f"{'its regressor column is' if len(idle) == 1 else 'their regressor columns are'} zero all along it."
             if idle else ""),
          "", f"Every estimate lies within {z:.1f} standard errors of the truth, so the error left is what the "
          "experiment's noise allows: a lower one needs a longer or richer experiment (smaller standard errors), "
          "higher gains, or a faster sample rate, not a different estimator.  The identified friction "
          "(identified.json) has no place in the paper's frictionless plant or in its controllers' model, and is "
          "not used here.", ""]
    return "\n".join(L)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="hmgen identified-control",
                                 description="identify the five-bar from a simulated experiment and control it "
                                             "with the identified model")
    ap.add_argument("--out", required=True, help="output folder (experiment, identification, both paper runs, "
                                                 "report.md, summary.json)")
    args = ap.parse_args(argv)
    try:
        study(Path(args.out))
    except (HmgenError, FileNotFoundError, ValueError) as exc:
        print(f"python -m hmgen identified-control: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {Path(args.out) / 'report.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
