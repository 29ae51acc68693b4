"""The closed-loop run of a designed servo motion (``sim design``'s last step).

A design spec's optional table

    [closed_loop]
    model = "../../params/table2.toml"  # the controller's model (default: the plant's file)
    P = [100.0, 200.0]                  # 1/s, the sliding surface (30)
    Ks = [2.0, 8.0]                     # N m
    phi = 0.2                           # rad/s, boundary layer (0: the paper's sgn(s))
    dt = 1.0e-4                         # s
    cycles = 2                          # CV turns simulated
    margin = 2.0e-4                     # m of the tolerance kept for tracking
    [closed_loop.cv_motor]              # optional: the CV joint on an induction motor
    J = 0.05                            # kg m^2
    k = 2.0                             # N m s/rad
    omega_sync = 1.5                    # rad/s (default: the CV speed)
    tau_breakdown = 0.0                 # N m

builds a scenario in memory from the optimised motion exactly as
``trajectory.toml`` holds it (the same text, parsed), runs it on the plant
(the spec's ``params``) in the C loop, and measures the output coordinate
against the required law at the CV angle the plant actually reached:
``y(q(t)) - y_req(q_cv(t) - phase)``.  Without a CV motor the controller
drives both joints (the CV joint on its constant-speed reference); with one,
only the servo, phase-locked to the CV angle.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np

from hmgen.runtime.textfile import finite_number
from hmgen.sim.cloop import default_loop
from hmgen.sim.scenario import parse_scenario

from .errors import SpecError
from .servo_motion import dwell_profile

KEYS = ("model", "P", "Ks", "phi", "dt", "cycles", "margin", "cv_motor")
CV_KEYS = ("J", "k", "omega_sync", "tau_breakdown")


def _spec_error(msg):
    return SpecError(msg)


def _num(tab, key, path, default=None, name="closed_loop"):
    return finite_number(tab, key, f"{path}: [{name}] {key}", SpecError, default)


def _pair(tab, key, path, default):
    v = tab.get(key, default)
    if not (isinstance(v, list) and len(v) == 2 and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                        and math.isfinite(x) and x >= 0 for x in v)):
        raise _spec_error(f"{path}: [closed_loop] {key} must be two numbers >= 0, got {v!r}")
    return [float(x) for x in v]


def check_table(tab, path, params_dir: Path, spec_dir: Path) -> dict:
    """The validated ``[closed_loop]`` table (every error names its key)."""
    if not isinstance(tab, dict):
        raise _spec_error(f"{path}: [closed_loop] must be a table")
    for k in tab:
        if k not in KEYS:
            raise _spec_error(f"{path}: [closed_loop] {k}: unknown key (expected one of {', '.join(KEYS)})")
    out = {"P": _pair(tab, "P", path, [100.0, 200.0]), "Ks": _pair(tab, "Ks", path, [2.0, 8.0]),
           "phi": _num(tab, "phi", path, 0.2), "dt": _num(tab, "dt", path, 1e-4),
           "margin": _num(tab, "margin", path, 0.0)}
    if out["phi"] < 0:
        raise _spec_error(f"{path}: [closed_loop] phi must be >= 0 rad/s, got {out['phi']}")
    if not out["dt"] > 0:
        raise _spec_error(f"{path}: [closed_loop] dt must be > 0 s, got {out['dt']}")
    cycles = tab.get("cycles", 2)
    if isinstance(cycles, bool) or not isinstance(cycles, int) or cycles < 1:
        raise _spec_error(f"{path}: [closed_loop] cycles must be an integer >= 1, got {cycles!r}")
    out["cycles"] = cycles
    model = tab.get("model")
    if model is not None:
        if not isinstance(model, str):
            raise _spec_error(f"{path}: [closed_loop] model must be a path, got {model!r}")
        mp = (spec_dir / model).resolve()
        if not mp.is_file():
            raise _spec_error(f"{path}: [closed_loop] model: no such file {mp}")
        out["model"] = mp
    cv = tab.get("cv_motor")
    if cv is not None:
        if not isinstance(cv, dict):
            raise _spec_error(f"{path}: [closed_loop.cv_motor] must be a table")
        for k in cv:
            if k not in CV_KEYS:
                raise _spec_error(f"{path}: [closed_loop.cv_motor] {k}: unknown key (expected one of "
                                  f"{', '.join(CV_KEYS)})")
        out["cv_motor"] = {k: _num(cv, k, path, None if k in ("J", "k") else 0.0, "closed_loop.cv_motor")
                           for k in CV_KEYS if k in cv or k in ("J", "k", "tau_breakdown")}
        if "omega_sync" in cv:
            out["cv_motor"]["omega_sync"] = _num(cv, "omega_sync", path, name="closed_loop.cv_motor")
    return out


def scenario_doc(spec, trajectory_text: str, q_names) -> dict:
    """The scenario (a parsed-TOML dict, sim/scenario.py) of the closed-loop run."""
    cl = spec.closed_loop
    period = 2 * math.pi / spec.cv_speed
    nsteps = int(round(cl["cycles"] * period / cl["dt"]))
    traj = tomllib.loads(trajectory_text)["trajectory"]
    doc = {"mechanism": spec.mechanism,
           "simulation": {"horizon": nsteps * cl["dt"], "dt": cl["dt"], "substeps": 1, "mode": spec.mode},
           "models": {"plant": str(spec.params), "model": str(cl.get("model", spec.params))},
           "trajectory": traj,
           "controller": {"sliding_mode": {"P": cl["P"], "Ks": cl["Ks"], "phi": cl["phi"]}},
           "case": [{"name": "smc", "label": "sliding mode (30)", "controller": "sliding_mode", "model": "model",
                     "boundary_layer": cl["phi"] > 0}]}
    if "cv_motor" in cl:
        m = dict(cl["cv_motor"])
        m.setdefault("omega_sync", spec.cv_speed)
        doc["cv_motor"] = {"joint": q_names[spec.cv_joint], **m, "phase_lock": True}
    return doc


def required_output(spec, lib, p, theta):
    """The required output coordinate at CV angles ``theta`` past the phase [m]
    (the design's law on a fine periodic grid, interpolated)."""

    grid = np.linspace(0.0, 2 * math.pi, 4096, endpoint=False)
    z = np.zeros(lib.nq)
    nat = []
    for th in grid:
        q = np.zeros(lib.nq)
        q[spec.cv_joint] = spec.cv_phase + th
        nat.append(lib.output_kinematics(p, spec.mode, q, z, z)[0][spec.axis])
    law = dwell_profile(grid, np.array(nat), *spec.dwell, spec.ramp)
    return np.interp(np.mod(theta, 2 * math.pi), grid, law, period=2 * math.pi)


def closed_loop(spec, lib, p, trajectory_text: str, out: Path, loop=None) -> dict:
    """Run the designed motion closed loop; returns the figures of merit (see the module docstring)."""

    loop = loop or default_loop(spec.mechanism)
    doc = scenario_doc(spec, trajectory_text, lib.q_names)
    sc = parse_scenario(doc, ".", "design closed loop")
    run = loop.run_case(sc, sc.cases[0])
    every = max(1, int(round(1e-3 / spec.closed_loop["dt"])))
    idx = np.arange(0, len(run.t), every)
    z = np.zeros(lib.nq)
    y = np.array([lib.output_kinematics(p, spec.mode, run.q[k], z, z)[0][spec.axis] for k in idx])
    theta = run.q[idx, spec.cv_joint] - spec.cv_phase
    err = y - required_output(spec, lib, p, theta)
    period = 2 * math.pi / spec.cv_speed
    last = run.t[idx] >= run.t[-1] - period
    servo = 1 - spec.cv_joint
    dq_cv = run.dq[:, spec.cv_joint]
    res = {"controller": "sliding mode (30)", "phi": spec.closed_loop["phi"],
           "model": str(doc["models"]["model"]), "cv_motor": doc.get("cv_motor"),
           "horizon": float(run.t[-1]), "dt": spec.closed_loop["dt"], "complete": bool(run.complete),
           "output_error_max": float(np.max(np.abs(err))),
           "output_error_last_cycle": float(np.max(np.abs(err[last]))),
           "output_error_rms": float(np.sqrt(np.mean(err ** 2))),
           "tolerance": spec.tolerance, "margin": spec.margin,
           "servo_error_max": float(np.max(np.abs(run.error[:, servo]))),
           "servo_rms_torque": float(np.sqrt(np.mean(run.tau[:, servo] ** 2))),
           "servo_peak_torque": float(np.max(np.abs(run.tau[:, servo]))),
           "cv_speed_fluctuation": float(np.ptp(dq_cv[run.t >= run.t[-1] - period]) / np.mean(dq_cv)),
           "figure": "design_closed_loop.png"}
    res["within_tolerance"] = res["output_error_max"] <= spec.tolerance
    _figure(out / res["figure"], spec, run.t[idx], err)
    return res


def _figure(path, spec, t, err):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 3.2))
    ax.axhspan(-spec.tolerance * 1e3, spec.tolerance * 1e3, color="C2", alpha=0.2, label="tolerance")
    ax.plot(t, err * 1e3, "C0-", lw=0.9, label="closed loop - required")
    ax.set_xlabel("t [s]")
    ax.set_ylabel(f"output {'xy'[spec.axis]} error [mm]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110, metadata={"Software": None})
    plt.close(fig)


def markdown(spec, r) -> list[str]:
    cv = r["cv_motor"]
    drive = ("the controller drives both joints" if cv is None else
             f"the CV joint on an induction motor (J = {cv['J']:g} kg m^2, k = {cv['k']:g} N m s/rad), the "
             "controller drives the servo only")
    return ["## Closed loop", "",
            f"The optimised motion (the Fourier fit of `trajectory.toml`) on the plant, {r['horizon']:.4g} s at "
            f"dt = {r['dt']:g} s, sliding mode (30) with phi = {r['phi']:g} rad/s and the model `{r['model']}`; "
            f"{drive}.", "",
            "| max output error [m] | last cycle [m] | RMS [m] | tolerance [m] | within | servo error [rad] | "
            "servo RMS torque [N m] | CV speed fluctuation |", "|---:|---:|---:|---:|---|---:|---:|---:|",
            f"| {r['output_error_max']:.3g} | {r['output_error_last_cycle']:.3g} | {r['output_error_rms']:.3g} | "
            f"{r['tolerance']:g} | {'yes' if r['within_tolerance'] else 'no'} | {r['servo_error_max']:.3g} | "
            f"{r['servo_rms_torque']:.4g} | {r['cv_speed_fluctuation']:.3g} |", "",
            f"The optimiser kept {r['margin']:g} m of the tolerance for this run. Figure: `{r['figure']}`.", ""]
