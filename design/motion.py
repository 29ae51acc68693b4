"""Optimal servo motion for a hybrid machine: ``python -m hmgen.design.motion SPEC.toml --out DIR``.

The CV joint turns at a given constant speed; the servo's motion over one
cycle is free.  Find the periodic servo motion that minimises the servo's
mean-square torque (or its energy, int |tau dq| dt, smoothed) while the
output point's coordinate stays within a tolerance of the required law,
under torque and speed limits.

Transcription: N nodes over the cycle, state (q_s, dq_s) per node, the
servo acceleration u_k held over each interval (so the state update is the
exact double integrator), periodic wrap-around; at each node the torques
come from the derived model's inverse dynamics (codegen/casadi_model.py,
the bodies the verified C library is generated from) with the CV joint's
motion prescribed.  IPOPT solves it from a naive start (servo at rest).

The baseline is plain inverse kinematics (sim/servo_motion.py: Newton on
the output for the exact law).  Both are re-evaluated with the compiled C
library, which also gives the reported constraint violation.

Closed loop (sim/design_closed_loop.py): the optimised motion, as the
Fourier fit written to ``trajectory.toml``, is run on the plant in the C
loop with the paper's sliding-mode controller (30) (``[closed_loop]``:
its gains, the controller's model, and optionally the CV motor of
sim/cv_motor.py on the CV joint), and the output's deviation from the
required law is reported against the tolerance.  ``[closed_loop] margin``
[m] is kept free for it: the optimiser meets ``tolerance - margin``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hmgen.runtime.packaged import arg_type
from hmgen.runtime.binding import library
from hmgen.runtime.params import load_params
from hmgen.runtime.progress import Progress
from hmgen.sim.scenario import MAX_SINES
from .servo_motion import ServoMotionError, dwell_profile, fourier_fit, servo_angles

from .closed_loop import check_table, closed_loop, markdown
from .errors import SpecError
from hmgen.runtime.errors import HmgenError

AXES = {"x": 0, "y": 1}
OBJECTIVES = ("rms_torque", "energy")


@dataclass(frozen=True)
class Spec:
    mechanism: str
    params: Path
    mode: int
    cv_joint: int        # 0-based index of the CV joint
    cv_speed: float      # rad/s
    cv_phase: float      # rad, CV angle at t = 0
    axis: int            # output coordinate tracked (0: x, 1: y)
    dwell: tuple         # (start, stop) CV angle relative to the phase [rad]
    ramp: float          # rad
    tolerance: float     # m
    torque_limit: float  # N m
    speed_limit: float   # rad/s
    nodes: int
    objective: str
    max_iter: int
    closed_loop: dict | None = None  # [closed_loop], validated by design.closed_loop
    margin: float = 0.0              # m, of the tolerance kept for the closed loop


def _get(doc, table, key, kind, path, default=None):
    section = doc.get(table, {})
    if key not in section:
        if default is not None:
            return default
        raise SpecError(f"{path}: [{table}] {key} is missing")
    v = section[key]
    try:
        return kind(v)
    except (TypeError, ValueError):
        raise SpecError(f"{path}: [{table}] {key} = {v!r} is not a {kind.__name__}") from None


def load_spec(path) -> Spec:
    from hmgen.runtime.packaged import known_names, resolve
    from hmgen.runtime.textfile import read_toml

    path = resolve(path, "spec")
    if not path.exists():
        raise SpecError(f"{path}: no such file, and no packaged design spec of that name "
                        f"(packaged: {known_names('spec')})")
    doc = read_toml(path, "design spec", SpecError)
    mech = doc.get("mechanism")
    if not isinstance(mech, str):
        raise SpecError(f"{path}: mechanism (a string) is missing")
    params = doc.get("params")
    if not isinstance(params, str):
        raise SpecError(f"{path}: params (a path) is missing")
    axis = _get(doc, "output", "axis", str, path)
    if axis not in AXES:
        raise SpecError(f"{path}: [output] axis must be one of {', '.join(AXES)}, got {axis!r}")
    dwell = doc.get("output", {}).get("dwell")
    if not (isinstance(dwell, list) and len(dwell) == 2 and dwell[0] < dwell[1]):
        raise SpecError(f"{path}: [output] dwell must be [start, stop] with start < stop (CV angle, rad)")
    objective = _get(doc, "solver", "objective", str, path, "rms_torque")
    if objective not in OBJECTIVES:
        raise SpecError(f"{path}: [solver] objective must be one of {', '.join(OBJECTIVES)}, got {objective!r}")
    spec = Spec(mech, (path.parent / params).resolve(), int(doc.get("mode", 1)),
                _get(doc, "cv", "joint", int, path) - 1, _get(doc, "cv", "speed", float, path),
                _get(doc, "cv", "phase", float, path, 0.0), AXES[axis], (float(dwell[0]), float(dwell[1])),
                _get(doc, "output", "ramp", float, path), _get(doc, "output", "tolerance", float, path),
                _get(doc, "limits", "torque", float, path), _get(doc, "limits", "speed", float, path),
                _get(doc, "solver", "nodes", int, path, 120), objective,
                _get(doc, "solver", "max_iter", int, path, 500))
    for table, key, v in (("cv", "speed", spec.cv_speed), ("output", "ramp", spec.ramp),
                          ("output", "tolerance", spec.tolerance), ("limits", "torque", spec.torque_limit),
                          ("limits", "speed", spec.speed_limit)):
        if not (v > 0 and math.isfinite(v)):
            raise SpecError(f"{path}: [{table}] {key} must be a positive number, got {v}")
    if spec.cv_joint not in (0, 1):
        raise SpecError(f"{path}: [cv] joint must be 1 or 2, got {spec.cv_joint + 1}")
    if spec.nodes < 8:
        raise SpecError(f"{path}: [solver] nodes must be at least 8, got {spec.nodes}")
    if "closed_loop" in doc:
        cl = check_table(doc["closed_loop"], path, spec.params.parent, path.parent)
        if not 0 <= cl["margin"] < spec.tolerance:
            raise SpecError(f"{path}: [closed_loop] margin must be >= 0 and below [output] tolerance "
                            f"({spec.tolerance:g} m), got {cl['margin']}")
        spec = dataclasses.replace(spec, closed_loop=cl, margin=cl["margin"])
    return spec


def problem_data(spec: Spec, lib, p):
    """Node times, CV angles and the required output law at the nodes."""
    n = spec.nodes
    theta = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    q_cv = spec.cv_phase + theta
    z = np.zeros(2)
    servo = 1 - spec.cv_joint
    natural = []
    for qc in q_cv:
        q = np.zeros(2)
        q[spec.cv_joint] = qc
        natural.append(lib.output_kinematics(p, spec.mode, q, z, z)[0][spec.axis])
    target = dwell_profile(theta, np.array(natural), *spec.dwell, spec.ramp)
    return theta / spec.cv_speed, q_cv, target, servo


def _joint_arrays(spec, q_cv, qs, dqs, us):
    n = len(q_cv)
    q, dq, ddq = np.zeros((n, 2)), np.zeros((n, 2)), np.zeros((n, 2))
    q[:, spec.cv_joint], dq[:, spec.cv_joint] = q_cv, spec.cv_speed
    servo = 1 - spec.cv_joint
    q[:, servo], dq[:, servo], ddq[:, servo] = qs, dqs, us
    return q, dq, ddq


def evaluate(spec, lib, p, t, q_cv, target, qs, dqs, us, zoh=True) -> dict:
    """Servo torque, output error, limits and defects of a motion, with the C
    library.  ``zoh``: the motion claims to be the transcription's (held
    acceleration between nodes), so its defects count as violation."""
    q, dq, ddq = _joint_arrays(spec, q_cv, qs, dqs, us)
    servo = 1 - spec.cv_joint
    z = np.zeros(2)
    tau = np.array([lib.inverse_dynamics(p, spec.mode, *s) for s in zip(q, dq, ddq)])
    y = np.array([lib.output_kinematics(p, spec.mode, qi, z, z)[0][spec.axis] for qi in q])
    h = t[1] - t[0]
    nxt = np.roll(np.arange(len(t)), -1)
    defect = max(np.max(np.abs(qs[nxt] - (qs + h * dqs + h * h / 2 * us))), np.max(np.abs(dqs[nxt] - (dqs + h * us))))
    ts = tau[:, servo]
    return {"tau": tau, "y": y, "rms_torque": float(np.sqrt(np.mean(ts ** 2))), "peak_torque": float(np.max(np.abs(ts))),
            "energy": float(np.sum(np.abs(ts * dqs)) * h), "output_error": float(np.max(np.abs(y - target))),
            "defect": float(defect),
            "violation": float(max(0.0, np.max(np.abs(y - target)) - spec.tolerance,
                                   np.max(np.abs(ts)) - spec.torque_limit, np.max(np.abs(dqs)) - spec.speed_limit,
                                   defect if zoh else 0.0))}


def baseline(spec, lib, p, t, q_cv, target):
    """Plain inverse kinematics: the servo angle that puts the output exactly
    on the law at each node, rates by periodic fourth-order differences."""
    qs = servo_angles(lib, p, spec.mode, q_cv, target, cv_index=spec.cv_joint, output_axis=spec.axis)
    h = t[1] - t[0]

    def rate(x):
        return (-np.roll(x, -2) + 8 * np.roll(x, -1) - 8 * np.roll(x, 1) + np.roll(x, 2)) / (12 * h)

    dqs = rate(qs)
    return qs, dqs, rate(dqs)


def optimise(spec, t, q_cv, target, p, start=None, progress=None):
    """IPOPT on the transcription; returns (qs, dqs, us, stats).

    ``progress(k, f)``, if given, is called after every IPOPT iteration."""
    import casadi as ca

    from hmgen.codegen.casadi_model import casadi_model

    from .iteration import IterationCallback

    m = casadi_model(spec.mechanism)
    sigma = m.sigma(spec.mode)
    n = spec.nodes
    h = t[1] - t[0]
    servo = 1 - spec.cv_joint
    qs, dqs, us = ca.SX.sym("qs", n), ca.SX.sym("dqs", n), ca.SX.sym("us", n)
    cvq = ca.DM(q_cv.reshape(1, -1))
    cvd = ca.DM.ones(1, n) * spec.cv_speed
    zero = ca.DM.zeros(1, n)
    rows = [None, None]
    rows[spec.cv_joint], rows[servo] = cvq, qs.T
    Q = ca.vertcat(*rows)
    rows[spec.cv_joint], rows[servo] = cvd, dqs.T
    DQ = ca.vertcat(*rows)
    rows[spec.cv_joint], rows[servo] = zero, us.T
    DDQ = ca.vertcat(*rows)
    pm = ca.repmat(ca.DM(p), 1, n)
    sm = ca.repmat(ca.DM(sigma), 1, n)
    tau = m.function("inverse_dynamics").map(n)(pm, sm, Q, DQ, DDQ)[servo, :].T
    z2 = ca.DM.zeros(2, n)
    y = m.function("output_kinematics").map(n)(pm, sm, Q, z2, z2)[0][spec.axis, :].T
    nxt = [(k + 1) % n for k in range(n)]
    defects = ca.vertcat(qs[nxt] - (qs + h * dqs + h * h / 2 * us), dqs[nxt] - (dqs + h * us))
    if spec.objective == "rms_torque":
        f = ca.sumsqr(tau) / n
    else:  # energy, |P| smoothed so IPOPT sees a differentiable objective
        f = ca.sum1(ca.sqrt((tau * dqs) ** 2 + 1e-6)) * h
    g = ca.vertcat(defects, y - ca.DM(target), tau)
    band = spec.tolerance - spec.margin
    lbg = np.concatenate([np.zeros(2 * n), -band * np.ones(n), -spec.torque_limit * np.ones(n)])
    ubg = np.concatenate([np.zeros(2 * n), band * np.ones(n), spec.torque_limit * np.ones(n)])
    big = 1e3
    lbx = np.concatenate([-big * np.ones(n), -spec.speed_limit * np.ones(n), -big * np.ones(n)])
    ubx = -lbx
    x = ca.vertcat(qs, dqs, us)
    opts = {"ipopt.print_level": 0, "print_time": 0, "ipopt.max_iter": spec.max_iter,
            "ipopt.sb": "yes", "ipopt.tol": 1e-9}
    if progress is not None:
        cb = IterationCallback(x.numel(), g.numel(), progress)  # kept alive until the solve ends
        opts["iteration_callback"] = cb
    solver = ca.nlpsol("design", "ipopt", {"x": x, "f": f, "g": g}, opts)
    x0 = np.zeros(3 * n) if start is None else np.concatenate(start)
    r = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    stats = solver.stats()
    sol = np.array(r["x"]).ravel()
    return sol[:n], sol[n:2 * n], sol[2 * n:], {"status": stats["return_status"], "success": bool(stats["success"]),
                                                 "iterations": int(stats["iter_count"]), "objective": float(r["f"])}


def _figures(out, spec, t, target, base, opt, ev_b, ev_o):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    servo = 1 - spec.cv_joint
    fig, axs = plt.subplots(3, 1, figsize=(7, 7.5), sharex=True)
    axs[0].plot(t, base[0], "k-", label="inverse kinematics")
    axs[0].plot(t, opt[0], "C0-", label="optimised")
    axs[0].set_ylabel(f"servo angle q{servo + 1} [rad]")
    axs[1].plot(t, ev_b["tau"][:, servo], "k-")
    axs[1].plot(t, ev_o["tau"][:, servo], "C0-")
    axs[1].set_ylabel("servo torque [N m]")
    axs[2].fill_between(t, (target - spec.tolerance) * 1e3, (target + spec.tolerance) * 1e3, color="C2", alpha=0.25,
                        label="tolerance")
    axs[2].plot(t, ev_o["y"] * 1e3, "C0-")
    axs[2].plot(t, target * 1e3, "k--", lw=0.8, label="required")
    axs[2].set_ylabel(f"output {'xy'[spec.axis]} [mm]")
    axs[2].set_xlabel("t [s]")
    axs[0].legend(fontsize=8)
    axs[2].legend(fontsize=8)
    for ax in axs:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "design.png", dpi=110, metadata={"Software": None})
    plt.close(fig)
    return ["design.png"]


def trajectory_toml(spec: Spec, t, q_cv, qs, n_harmonics: int) -> tuple[str, float]:
    """The optimised servo motion as a scenario's [trajectory] tables (the
    form ``python -m hmgen.sim run`` takes, for the closed-loop check), and the
    fit's worst error [rad]."""
    theta = t * spec.cv_speed
    c0, a, phi = fourier_fit(theta, qs, n_harmonics)
    fit = c0 + sum(ak * np.sin((k + 1) * theta + pk) for k, (ak, pk) in enumerate(zip(a, phi)))
    w = spec.cv_speed
    cv, sv = f"q{spec.cv_joint + 1}", f"q{2 - spec.cv_joint}"

    def vec(xs):
        return "[" + ", ".join(repr(float(x)) for x in xs) + "]"

    text = (f"# optimised by python -m hmgen.design.motion; {n_harmonics}-harmonic fit, worst error "
            f"{np.max(np.abs(fit - qs)):.3g} rad\n"
            f"[trajectory.{cv}]\noffset = {spec.cv_phase!r}\nrate = {w!r}\namplitude = []\nomega = []\nphase = []\n\n"
            f"[trajectory.{sv}]\noffset = {c0!r}\nrate = 0.0\namplitude = {vec(a)}\n"
            f"omega = {vec((k + 1) * w for k in range(len(a)))}\nphase = {vec(phi)}\n")
    return text, float(np.max(np.abs(fit - qs)))


# Every objective the report compares, in its order, with its name for people.
CHANGED = (("rms_torque", "rms torque"), ("peak_torque", "peak torque"), ("energy", "energy per cycle"))
OBJECTIVE_NAMES = dict(CHANGED)


def change_text(change: dict, optimised: str) -> str:
    """``rms torque -21.3 % (optimised), peak torque -4.0 %, energy per cycle +13.3 %``:
    each objective's relative change, signed, the optimised one marked."""
    return ", ".join(f"{name} {100 * change[k]:+.1f} %" + (" (optimised)" if k == optimised else "")
                     for k, name in CHANGED)


def run(spec: Spec, out: Path, progress=None) -> dict:
    """Design, evaluate and write; ``progress`` (a runtime.progress.Progress)
    reports the IPOPT iterations."""
    lib = library(spec.mechanism)
    p = load_params(spec.params, spec.mechanism)
    t, q_cv, target = problem_data(spec, lib, p)[:3]
    base = baseline(spec, lib, p, t, q_cv, target)
    ev_b = evaluate(spec, lib, p, t, q_cv, target, *base, zoh=False)
    qs, dqs, us, stats = optimise(spec, t, q_cv, target, p, progress=progress)
    if progress is not None:
        progress.done(f"{stats['status']} after {stats['iterations']} iterations, objective {stats['objective']:.6g}")
    ev_o = evaluate(spec, lib, p, t, q_cv, target, qs, dqs, us)
    figs = _figures(out, spec, t, target, base, (qs, dqs, us), ev_b, ev_o)
    # at most MAX_SINES terms: the C loop's trajectory holds no more, and
    # trajectory.toml is meant for `python -m hmgen.sim run`
    traj, fit_error = trajectory_toml(spec, t, q_cv, qs, max(1, min(MAX_SINES, spec.nodes // 4)))
    (out / "trajectory.toml").write_text(traj, encoding="utf-8")
    key = "rms_torque" if spec.objective == "rms_torque" else "energy"
    result = {"solver": stats, "objective": spec.objective,
              "baseline": {k: ev_b[k] for k in ("rms_torque", "peak_torque", "energy", "output_error", "violation")},
              "optimised": {k: ev_o[k] for k in ("rms_torque", "peak_torque", "energy", "output_error", "violation")},
              "saving": 1 - ev_o[key] / ev_b[key], "figures": figs, "trajectory_fit_error": fit_error,
              "change": {k: ev_o[k] / ev_b[k] - 1 for k, _ in CHANGED}}
    cl_md = []
    if spec.closed_loop is not None:
        result["closed_loop"] = closed_loop(spec, lib, p, traj, out)
        figs.append(result["closed_loop"]["figure"])
        cl_md = markdown(spec, result["closed_loop"])
    (out / "design.json").write_text(json.dumps(result, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    b, o = result["baseline"], result["optimised"]
    md = [f"# Optimal servo motion: {spec.mechanism}, CV joint q{spec.cv_joint + 1} at {spec.cv_speed:g} rad/s",
          "", f"IPOPT: {stats['status']} after {stats['iterations']} iterations from the servo at rest; "
          f"objective {stats['objective']:.6g} "
          + ("(mean square servo torque over the nodes [N^2 m^2], the square of the rms)"
             if spec.objective == "rms_torque" else "(servo energy per cycle, |P| smoothed [J])") + ".", "",
          "| motion | servo RMS torque [N m] | peak [N m] | energy/cycle [J] | max output error [m] | "
          "constraint violation |", "|---|---:|---:|---:|---:|---:|",
          f"| inverse kinematics | {b['rms_torque']:.4g} | {b['peak_torque']:.4g} | {b['energy']:.4g} | "
          f"{b['output_error']:.2e} | {b['violation']:.2e} |",
          f"| optimised | {o['rms_torque']:.4g} | {o['peak_torque']:.4g} | {o['energy']:.4g} | "
          f"{o['output_error']:.2e} | {o['violation']:.2e} |", "",
          f"Change against inverse kinematics, optimised for {OBJECTIVE_NAMES[key]}: "
          f"{change_text(result['change'], key)} (tolerance {spec.tolerance:g} m, {spec.nodes} nodes; "
          "both motions evaluated with the compiled C library)."
          + (f" Rising: {', '.join(n for k, n in CHANGED if result['change'][k] > 0)}, the price of the "
             f"{OBJECTIVE_NAMES[key]} optimum." if any(result["change"][k] > 0 for k, _ in CHANGED) else ""), "", f"Figure: `{figs[0]}`.", "",
          f"`trajectory.toml`: the optimised motion as a scenario's [trajectory] tables (Fourier fit, worst "
          f"error {fit_error:.2g} rad), for a closed-loop run with `python -m hmgen.sim run`.", "", *cl_md]
    (out / "design.md").write_text("\n".join(md), encoding="utf-8")
    return result


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="hmgen design", description=__doc__.split("\n\n")[0])
    ap.add_argument("spec", type=arg_type("spec"),
                    help="design spec: a TOML file or a packaged name (`hmgen scenarios` lists them)")
    ap.add_argument("--out", required=True, help="output directory")
    ap.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    args = ap.parse_args(argv)
    try:
        spec = load_spec(args.spec)
        library(spec.mechanism)  # refuse an unverified library before --out is touched
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        result = run(spec, out, progress=Progress("design", enabled=not args.quiet))
    except (SpecError, ServoMotionError, HmgenError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    s = result["solver"]
    cl = result.get("closed_loop")
    tail = "" if cl is None else (f"; closed loop: output error {cl['output_error_max']:.3g} m "
                                  f"({'within' if cl['within_tolerance'] else 'OUTSIDE'} {spec.tolerance:g} m)")
    key = "rms_torque" if spec.objective == "rms_torque" else "energy"
    print(f"{s['status']} in {s['iterations']} iterations; {change_text(result['change'], key)}; "
          f"violation {result['optimised']['violation']:.2e}{tail}; wrote {Path(args.out) / 'design.md'}")
    return 0 if s["success"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
