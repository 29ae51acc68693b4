"""The CV motor's speed fluctuation against flywheel inertia:
``python -m hmgen cv-fluctuation SCENARIO --out DIR [--J J1,J2,...] [--case NAME]``.

For each flywheel inertia J the scenario's ``[cv_motor]`` case is simulated
in the C loop (sim/csrc/hmsim.c) and the CV speed's fluctuation over the
last CV period, ``delta = (max - min) / mean``, is compared with the
flywheel designer's estimate, the coefficient of fluctuation

    delta_est = E_fluct / (J_total omega^2),

where omega is the CV joint's nominal speed, J_total = J + the cycle mean
of the linkage's own inertia at the CV joint (D_cc, the library's mass
matrix) and E_fluct the largest swing of the energy the load draws from
the shaft, int (tau_L - mean tau_L) dtheta over one turn, with tau_L the
torque the CV joint needs to keep the nominal motion (the library's
inverse dynamics along the desired motion, plus the load and the friction
the plant has).  The estimate holds when the motor torque is nearly
constant over a turn, i.e. when the flywheel's time constant J_total / k is
long against the load's period; for small J the motor's slip stiffness k
carries the load instead, and delta tends to the slip limit
(max tau_L - min tau_L) / (k omega), the speed swing of a motor that meets
every load torque on its characteristic.

Each run starts on the periodic orbit that the linearised shaft equation
``J_total d(dw)/dt + k dw = -(tau_L - mean tau_L)`` predicts, and
omega_sync is set to ``omega + mean tau_L / k`` so that the mean speed is
the nominal one; transients then decay within the two periods simulated.
The servo motion must be periodic in the CV period (its sine frequencies
integer multiples of the CV rate).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import math
import sys
from pathlib import Path

import numpy as np

from hmgen.runtime.packaged import arg_type
from hmgen.runtime.errors import InvalidParametersError, InvalidScenarioError

DEFAULT_J = (0.0, 0.001, 0.003, 0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0, 30.0)  # kg m^2


class FluctuationError(ValueError):
    """A scenario this study cannot use (names the key)."""


def _period(scenario) -> float:
    cv = scenario.cv_motor
    if cv is None:
        raise FluctuationError(f"{scenario.source}: cv_motor: missing (the study needs a [cv_motor] table)")
    tr = scenario.trajectory
    w = tr.rate[cv.index]
    if w == 0.0 or tr.amplitude[cv.index]:
        raise FluctuationError(f"trajectory.{cv.joint}: the CV joint must turn at a constant rate != 0")
    T = 2 * math.pi / abs(w)
    for i, name in enumerate(scenario.q_names):
        if i == cv.index:
            continue
        if tr.rate[i] != 0.0:
            raise FluctuationError(f"trajectory.{name}.rate: must be 0 for a motion periodic in the CV period")
        for k, om in enumerate(tr.omega[i]):
            m = om * T / (2 * math.pi)
            if abs(m - round(m)) > 1e-9:
                raise FluctuationError(f"trajectory.{name}.omega[{k}]: {om} rad/s is not a multiple of the CV "
                                       f"rate {w} rad/s, so the load is not periodic in the CV period")
    return T


def load_torque(scenario, lib, n: int = 720):
    """The CV joint's torque along the nominal motion over one CV period.

    Returns ``(t (n,), tau_L (n,) [N m], D_cc (n,) [kg m^2])``; tau_L is what
    the CV joint must supply (inverse dynamics, minus the process load's
    generalised force, plus friction), without the flywheel (which adds
    nothing at constant speed).
    """
    cv = scenario.cv_motor
    T = _period(scenario)
    t = np.arange(n) * (T / n)
    q, dq, ddq = scenario.trajectory.evaluate(t)
    p = scenario.p_plant
    tau = np.empty(n)
    dcc = np.empty(n)
    act = scenario.actuation
    loop = None
    if scenario.load is not None:
        from hmgen.sim.cloop import default_loop

        loop = default_loop(scenario.mechanism)
        force = loop.load_force(scenario.load, t)
    for j in range(n):
        tj = lib.inverse_dynamics(p, scenario.mode, q[j], dq[j], ddq[j])[cv.index]
        if loop is not None:
            tj -= lib.output_force(p, scenario.mode, q[j], force[j])[cv.index]
        if act is not None:
            v = dq[j, cv.index]
            tj += act.viscous[cv.index] * v + act.coulomb[cv.index] * math.tanh(v / act.coulomb_eps)
        tau[j] = tj
        dcc[j] = lib.mass_matrix(p, scenario.mode, q[j])[cv.index, cv.index]
    return t, tau, dcc


def estimate(t, tau_L, omega: float, J_total: float) -> tuple[float, float]:
    """``(E_fluct [J], delta_est)``: the swing of int (tau_L - mean) dtheta over a
    turn (trapezoidal, periodic) and the coefficient of fluctuation."""
    h = t[1] - t[0]
    dev = tau_L - tau_L.mean()
    e = np.concatenate([[0.0], np.cumsum(0.5 * (dev + np.roll(dev, -1)) * h * abs(omega))])
    e_fluct = float(e.max() - e.min())
    return e_fluct, e_fluct / (J_total * omega ** 2)


def _periodic_speed(t, tau_L, J_total, k, period) -> float:
    """The linearised shaft's periodic speed deviation at t = 0 [rad/s]."""
    dev = tau_L - tau_L.mean()
    c = np.fft.rfft(dev) / len(dev)
    h = np.arange(len(c)) * 2 * math.pi / period
    dw = -c / (k + 1j * h * J_total)
    dw[0] = 0.0
    return float(2 * np.sum(dw[1:]).real)


def study(scenario, J_values=DEFAULT_J, case: str | None = None, lib=None, loop=None, periods: int = 2) -> dict:
    """Run the sweep; returns ``{"rows": [...], ...}`` (one row per J, see the module docstring)."""
    from hmgen.runtime.binding import library
    from hmgen.sim.cloop import default_loop

    lib = lib or library(scenario.mechanism)
    loop = loop or default_loop(scenario.mechanism)
    cv = scenario.cv_motor
    T = _period(scenario)
    omega = scenario.trajectory.rate[cv.index]
    tgrid, tau_L, dcc = load_torque(scenario, lib)
    d_mean = float(dcc.mean())
    the_case = scenario.cases[0] if case is None else scenario.case(case)
    omega_sync = omega + float(tau_L.mean()) / cv.k
    nper = int(round(T / scenario.dt))
    e_fluct = estimate(tgrid, tau_L, omega, 1.0)[0]
    rows = []
    for J in J_values:
        J_total = J + d_mean
        d_est = estimate(tgrid, tau_L, omega, J_total)[1]
        dq0 = _periodic_speed(tgrid, tau_L, J_total, cv.k, T)
        motor = dataclasses.replace(cv, J=float(J), omega_sync=omega_sync)
        dq_off = list(scenario.dq_offset)
        dq_off[cv.index] += dq0
        horizon = periods * nper * scenario.dt
        sc = dataclasses.replace(scenario, cv_motor=motor, dq_offset=tuple(dq_off), horizon=horizon,
                                 nsteps=periods * nper)
        run = loop.run_case(sc, the_case)
        w = run.dq[-nper - 1:, cv.index]
        delta = float((w.max() - w.min()) / w.mean())
        servo_err = float(np.max(np.abs(np.delete(run.error[-nper - 1:], cv.index, axis=1))))
        rows.append({"J": float(J), "J_total": J_total, "delta": delta, "delta_estimate": d_est,
                     "ratio": delta / d_est, "mean_speed": float(w.mean()), "min_speed": float(w.min()),
                     "max_speed": float(w.max()), "time_constant": J_total / cv.k,
                     "servo_error_max": servo_err})
    slip_limit = float(np.ptp(tau_L)) / (cv.k * abs(omega))
    return {"scenario": scenario.source, "slip_limit": slip_limit, "case": the_case.name, "cv_joint": cv.joint,
            "flywheel_parameter": cv.inertia_param, "k": cv.k, "omega": omega, "omega_sync": omega_sync,
            "period": T, "E_fluct": e_fluct,
            "linkage_inertia_mean": d_mean, "load_torque_mean": float(tau_L.mean()),
            "load_torque_range": [float(tau_L.min()), float(tau_L.max())], "rows": rows}


def _figure(res, path: Path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in res["rows"] if r["J"] > 0]
    J = np.array([r["J"] for r in rows])
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    ax.loglog(J, [r["delta"] for r in rows], "o-", label="simulated (C loop)")
    ax.loglog(J, [r["delta_estimate"] for r in rows], "k--", label=r"$E_{fluct} / (J_{total}\,\omega^2)$")
    ax.axhline(res["slip_limit"], color="k", ls=":", lw=0.8, label=r"slip limit $\Delta\tau_L / (k\,\omega)$")
    ax.set_xlabel(r"flywheel inertia $J_{cv}$ [kg m$^2$]")
    ax.set_ylabel(r"CV speed fluctuation $(\omega_{max}-\omega_{min})/\bar\omega$")
    ax.set_title(f"{res['cv_joint']} on an induction motor, k = {res['k']:g} N m s/rad", fontsize=10)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110, metadata={"Software": None})
    plt.close(fig)


def write(res, out: Path) -> list[str]:
    out.mkdir(parents=True, exist_ok=True)
    (out / "cv_fluctuation.json").write_text(json.dumps(res, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    cols = ("J", "J_total", "delta", "delta_estimate", "ratio", "mean_speed", "time_constant", "servo_error_max")
    with open(out / "cv_fluctuation.csv", "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for r in res["rows"]:
            w.writerow([f"{r[c]:.6g}" for c in cols])
    md = [f"# CV speed fluctuation against flywheel inertia ({res['scenario']})", "",
          f"CV joint {res['cv_joint']} (the flywheel adds to {res['flywheel_parameter']}) at {res['omega']:g} rad/s, "
          f"slip slope k = {res['k']:g} N m s/rad, omega_sync = {res['omega_sync']:.6g} rad/s; case "
          f"`{res['case']}`; the linkage's own inertia at the CV joint averages "
          f"{res['linkage_inertia_mean']:.4g} kg m^2; load energy swing E_fluct = {res['E_fluct']:.4g} J per turn; "
          f"slip limit (max - min tau_L) / (k omega) = {res['slip_limit']:.4g}, which delta tends to for small J.",
          "", "| J_cv [kg m^2] | J_total/k [s] | delta (simulated) | delta estimate | ratio | servo error [rad] |",
          "|---:|---:|---:|---:|---:|---:|"]
    for r in res["rows"]:
        md.append(f"| {r['J']:g} | {r['time_constant']:.3g} | {r['delta']:.4g} | {r['delta_estimate']:.4g} | "
                  f"{r['ratio']:.3f} | {r['servo_error_max']:.2e} |")
    md += ["", "Figure: `cv_fluctuation.png`.", ""]
    (out / "cv_fluctuation.md").write_text("\n".join(md), encoding="utf-8")
    _figure(res, out / "cv_fluctuation.png")
    return ["cv_fluctuation.json", "cv_fluctuation.csv", "cv_fluctuation.md", "cv_fluctuation.png"]


def main(argv=None) -> int:
    from hmgen.sim.scenario import load_scenario

    ap = argparse.ArgumentParser(prog="hmgen cv-fluctuation", description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario", type=arg_type("scenario"), help="a scenario with a [cv_motor] table (e.g. sim/scenarios/cv_motor.toml)")
    ap.add_argument("--out", required=True, help="output directory")
    ap.add_argument("--J", help="comma-separated flywheel inertias [kg m^2] (default: 0 .. 30)")
    ap.add_argument("--case", help="the case to run (default: the scenario's first)")
    args = ap.parse_args(argv)
    try:
        J = DEFAULT_J
        if args.J:
            try:
                J = tuple(float(v) for v in args.J.split(","))
            except ValueError:
                raise FluctuationError(f"--J: not a comma-separated list of numbers: {args.J!r}") from None
            if not all(math.isfinite(v) and v >= 0 for v in J):
                raise FluctuationError(f"--J: inertias must be finite and >= 0, got {args.J!r}")
        sc = load_scenario(args.scenario)
        if args.case is not None and args.case not in [c.name for c in sc.cases]:
            raise FluctuationError(f"--case: no case {args.case!r} in {args.scenario}")
        res = study(sc, J, args.case)
        write(res, Path(args.out))
    except (FluctuationError, InvalidScenarioError, InvalidParametersError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    last = res["rows"][-1]
    print(f"delta {res['rows'][0]['delta']:.3g} at J = {res['rows'][0]['J']:g} .. {last['delta']:.3g} at "
          f"J = {last['J']:g} kg m^2 (estimate {last['delta_estimate']:.3g}); "
          f"wrote {Path(args.out) / 'cv_fluctuation.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
