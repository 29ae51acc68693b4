"""Proof of a design on the verified C: parameter file, scenario, gate, C loop.

- ``params.toml``: the optimum in the mechanism's parameter-file format
  (the flywheel is not in it: it is the scenario's ``[cv_motor] J``, which
  the C loop adds to the CV crank's inertia, sim/cv_motor.py).
- ``scenario.toml``: the machine for ``python -m hmgen.sim run``: the CV
  crank on the slip motor with the chosen flywheel (omega_sync set for the
  nominal mean speed from the cycle's mean CV torque), the servo's Fourier
  motion phase-locked to the CV angle under sliding mode with a boundary
  layer, the process load on, ``cycles`` CV periods; the controller's model
  has every mass and inertia scaled by ``1 + model_error``.  The run starts
  on the slip motor's periodic orbit (the linearised shaft, as
  studies/cv_fluctuation.py does), so the last cycle is the periodic one.
- The gate (``python -m hmgen.verify --params params.toml``, stamp written
  into the output folder, never over build/'s) checks the library at the
  optimum's parameters.
- Every figure of the proof comes from the C loop's samples: the output
  from the plant's joint angles through the verified library, the CV
  ripple from the CV speed, each motor's torque as the loop applied it.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np

from .errors import ProofFault


def _vec(xs) -> str:
    return "[" + ", ".join(repr(float(x)) for x in xs) + "]"


def params_text(spec, values: dict, header: str) -> str:
    lines = [f"# {line}" for line in header.splitlines()] + ["", f'mechanism = "{spec.mechanism}"', ""]
    lines += [f"{k} = {float(v)!r}" for k, v in values.items()]
    return "\n".join(lines) + "\n"


def model_values(spec, values: dict, meta) -> dict:
    """The controller's model: masses and inertias scaled by 1 + model_error."""
    roles = {p["name"]: p["role"] for p in meta["parameters"]}
    s = 1.0 + spec.closed_loop["model_error"]
    return {k: (v * s if roles.get(k) in ("mass", "inertia") else v) for k, v in values.items()}


def servo_sines(c0, a, b, rate):
    """a_j cos(j theta) + b_j sin(j theta) -> amplitude, omega, phase of sin(j rate t + phase)."""
    amp = np.hypot(a, b)
    ph = np.arctan2(a, b)
    om = rate * np.arange(1, len(a) + 1)
    return float(c0), amp, om, ph


def scenario_text(spec, design: dict, flywheel: float, omega_sync: float, dq0_offset: float) -> str:
    cl = spec.closed_loop
    period = spec.period
    nsteps = int(round(cl["cycles"] * period / cl["dt"]))
    cv, sv = spec.cv_joint, 1 - spec.cv_joint
    c0, amp, om, ph = servo_sines(design["servo.c0"], design["motion.a"], design["motion.b"], spec.rate)
    P = [cl["P"], cl["P"]]
    Ks = [cl["Ks"], cl["Ks"]]
    dq_off = [0.0, 0.0]
    dq_off[cv] = dq0_offset
    ld = spec.load
    text = f"""# The co-designed hybrid machine, written by hmgen design-machine from {spec.path.name}.
# The CV crank q{cv + 1} on the slip motor with the optimised flywheel; the servo q{sv + 1}
# under sliding mode with a boundary layer, phase-locked to the CV angle; the process load on.
mechanism = "{spec.mechanism}"

[simulation]
horizon = {nsteps * cl['dt']!r}
dt = {cl['dt']!r}
substeps = 1
mode = {spec.mode}
output_every = 10

[models]
plant = "params.toml"
true = "params.toml"
estimated = "model.toml"

[trajectory.q{cv + 1}]
offset = {design['phase']!r}
rate = {spec.rate!r}
amplitude = []
omega = []
phase = []

[trajectory.q{sv + 1}]
offset = {c0!r}
rate = 0.0
amplitude = {_vec(amp)}
omega = {_vec(om)}
phase = {_vec(ph)}

[initial]
q_offset = [0.0, 0.0]
dq_offset = {_vec(dq_off)}   # rad/s: the slip motor's periodic orbit at t = 0

[cv_motor]
joint = "q{cv + 1}"
J = {flywheel!r}   # kg m^2
k = {spec.cv_motor['k']!r}
omega_sync = {omega_sync!r}
tau_breakdown = {spec.cv_motor['tau_breakdown']!r}
phase_lock = true

[controller.sliding_mode]
P = {_vec(P)}
Ks = {_vec(Ks)}
phi = {cl['phi']!r}
"""
    if ld is not None:
        text += f"""
[load]
force = {_vec(ld['force'])}
period = {ld['period']!r}
start = {ld['start']!r}
stop = {ld['stop']!r}
ramp = {ld['ramp']!r}
"""
    text += """
[[case]]
name = "smc"
label = "servo: CT + SMC sat(s/phi), model masses off by model_error; CV: slip motor"
controller = "sliding_mode"
model = "estimated"
control = "sampled"
boundary_layer = true
"""
    return text


def periodic_speed(tau_cv, J_total, k, period) -> float:
    """The linearised shaft's periodic speed deviation at t = 0 [rad/s] (studies/cv_fluctuation.py's rule)."""
    dev = tau_cv - tau_cv.mean()
    c = np.fft.rfft(dev) / len(dev)
    h = np.arange(len(c)) * 2 * math.pi / period
    dw = -c / (k + 1j * h * J_total)
    dw[0] = 0.0
    return float(2 * np.sum(dw[1:]).real)


def run_gate(spec, params_file: Path, out: Path, libs: dict | None = None) -> dict:
    """The gate on ``params_file`` (its stamp in ``out``, never build/'s); ``libs`` (lib, hmsim, generated,
    stamp) names a gated build other than build/'s (the tests' own)."""
    cmd = [sys.executable, "-m", "hmgen.verify", "--mechanism", spec.mechanism, "--params", str(params_file),
           "--stamp", str(out / "gate.verified.json"), "--states", "10"]
    if libs:
        cmd += ["--lib", str(libs["lib"]), "--generated", str(libs["generated"])]
    r = subprocess.run(cmd, capture_output=True, text=True)
    (out / "gate.log").write_text(r.stdout + r.stderr, encoding="utf-8")
    return {"command": " ".join(["python", *cmd[1:]]), "exit": r.returncode, "passed": r.returncode == 0}


def c_loop(spec, scenario_file: Path, design_law, loop=None, plant_override=None, libs: dict | None = None) -> dict:
    """Run the scenario in the C loop and measure it (see the module docstring).

    ``design_law(theta) -> y`` is the optimiser's output law (for the tracking error);
    ``plant_override`` (np,) replaces the plant's parameters (the tests' perturbation).
    """
    import dataclasses

    import hmgen
    from hmgen.sim.cloop import default_loop

    sc = hmgen.load_scenario(scenario_file)
    if plant_override is not None:
        sc = dataclasses.replace(sc, p_plant=np.asarray(plant_override, float))
    if loop is None and libs:
        from hmgen.sim.cloop import Loop

        loop = Loop(libs["hmsim"], libs["generated"], name=spec.mechanism)
    loop = loop or default_loop(spec.mechanism)
    run = loop.run_case(sc, sc.cases[0], raise_on_fault=False)
    if not run.complete:
        raise ProofFault(f"the C loop faulted: {run.fault}")
    lib = hmgen.library(spec.mechanism, lib_path=libs["lib"] if libs else None)
    cv, sv = spec.cv_joint, 1 - spec.cv_joint
    T = spec.period
    last = run.t >= run.t[-1] - T - 1e-12
    idx = np.flatnonzero(last)
    z = np.zeros(2)
    p = sc.p_plant
    y = np.array([lib.output_kinematics(p, spec.mode, run.q[k], z, z)[0][spec.axis] for k in idx])
    theta = np.mod(run.q[idx, cv] - sc.trajectory.offset[cv], 2 * math.pi)
    track = y - design_law(theta)
    dq_cv = run.dq[idx, cv]
    dt = run.t[1] - run.t[0]

    def motor(j):
        tau, dq = run.tau[idx, j], run.dq[idx, j]
        return {"peak": float(np.max(np.abs(tau))), "rms": float(np.sqrt(np.mean(tau ** 2))),
                "energy": float(np.sum(np.abs(tau * dq)) * dt), "net": float(np.sum(tau * dq) * dt)}

    k_pk = int(np.argmax(np.abs(run.tau[idx, sv])))
    t_pk = float(run.t[idx][k_pk])
    ld = spec.load
    peak_at = {"servo_peak_angle": float(theta[k_pk]), "servo_peak_time": t_pk,
               "servo_peak_load_time": (float(np.mod(t_pk, ld["period"])) if ld and ld["period"] > 0 else None)}
    dw = (theta >= spec.dwell[0]) & (theta <= spec.dwell[1])
    task = {"top": float(np.max(y)), "bottom": float(np.min(y)),
            "top_error": float(abs(np.max(y) - spec.top)), "bottom_error": float(abs(np.min(y) - spec.bottom)),
            "dwell_error": float(np.max(np.abs(y[dw] - spec.bottom))) if dw.any() else 0.0}
    for i, kp in enumerate(spec.key_points):
        d = np.abs(np.angle(np.exp(1j * (theta - kp.angle))))
        task[f"key_point_{i}_error"] = float(abs(y[int(np.argmin(d))] - kp.value))
    within = (task["top_error"] <= spec.top_tol and task["bottom_error"] <= spec.bottom_tol
              and task["dwell_error"] <= spec.dwell_band
              and all(task[f"key_point_{i}_error"] <= kp.tolerance for i, kp in enumerate(spec.key_points)))
    return {"cycles": spec.closed_loop["cycles"], "horizon": float(run.t[-1]), "dt": float(dt),
            "cv_ripple": float(np.ptp(dq_cv) / np.mean(dq_cv)), "cv_mean_speed": float(np.mean(dq_cv)),
            "servo": motor(sv), "cv": motor(cv), "tracking_error_max": float(np.max(np.abs(track))),
            "task": task, "within_tolerance": bool(within), "servo_error_max": float(np.max(np.abs(run.error[idx, sv]))),
            **peak_at, "t": run.t[idx], "theta": theta, "y": y, "tau": run.tau[idx], "wall_time": run.wall_time}
