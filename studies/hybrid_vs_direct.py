"""Hybrid machine vs direct drive: the paper's Fig. 1 made quantitative.

Yu (2006) cites ref. [7] for "an HM required less torque and less power
than a direct drive motor when producing a required motion".  This module
puts numbers on that claim for the seven-bar press (a five-bar whose
coupler drives a ram), with torques from the generated library's inverse
dynamics along exact trajectories, for one required ram motion (the
seven-bar scenario's dwell motion and process load):

(i)   HM: the CV motor turns q1 at constant speed, the servo q2 runs the
      scenario's motion; servo torque = joint 2's.
(ii)  the same joint motion with both joints servo-driven.
(iii) direct drive: one servo on the crank q1, the servo crank locked,
      no flywheel, producing the same ram motion alone (the crank swings
      inside one branch, a servo press's reversing mode).

docs/hybrid_vs_direct.md (written by ``python -m hmgen.studies.hybrid_vs_direct
--out DIR`` as DIR/hybrid_vs_direct.md, deterministic) states the
definitions and why, the table, the speed and flywheel sweeps and where
the claim holds.

Neither drive here is optimised: (iii) is the shipped linkage with its
servo crank locked.  docs/hm_design.md (the co-design, issue 22) compares
an optimised HM with a direct drive optimised by the same tool, and so
supersedes this page for design questions; the page says so at its top,
with that comparison's ratios read from docs/hm_design.md itself
(:func:`superseding_note`), so that they are never a second copy.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from hmgen.runtime.packaged import arg_type
from hmgen.runtime.binding import library
from hmgen.runtime.params import load_params

REPO = Path(__file__).resolve().parent.parent
TABLE1_I1 = 0.000847  # kg m^2, link 1 without a flywheel (Table 1)


class DriveError(ValueError):
    """A drive cannot produce the required output motion."""


@dataclass(frozen=True)
class Setup:
    mechanism: str = "sevenbar"
    params: str = "params/sevenbar.toml"
    scenario: str = "sim/scenarios/sevenbar.toml"  # its q2 law and load define the required ram motion
    omega: float | None = None     # rad/s, CV speed = cycle rate; None: the scenario's
    flywheel: float | None = None  # kg m^2 added to Table 1's I1 on the HM's CV crank; None: as in params
    lock: float = 0.05             # rad, the direct drive's locked servo crank angle q2
    load: float | None = None      # N, upward on the ram; None: the scenario's
    samples: int = 1440


def smoothstep(x):
    """C^2 step 0 -> 1 over [0, 1]."""
    x = np.clip(x, 0.0, 1.0)
    return x ** 3 * (10 - 15 * x + 6 * x ** 2)


def _path(rel):
    return Path(rel) if Path(rel).is_absolute() else REPO / rel


def _params(setup: Setup, flywheel: float | None):
    lib = library(setup.mechanism)
    p = load_params(_path(setup.params), setup.mechanism)
    if flywheel is not None:
        p = p.copy()
        p[lib.param_names.index("I1")] = TABLE1_I1 + flywheel
    return lib, p


@dataclass(frozen=True)
class Law:
    """The HM's motion per cycle angle theta = omega t: q1 = q1_0 + theta,
    q2 = c0 + sum a_k sin(k theta + phi_k), and the process load."""
    rate: float
    q1_0: float
    c0: float
    a: tuple
    k: tuple
    phi: tuple
    force: float
    window: tuple   # (start, stop, ramp) in cycle angle [rad]
    mode: int

    def servo(self, theta):
        th = np.asarray(theta, dtype=float)
        q, dq, ddq = np.full_like(th, self.c0), np.zeros_like(th), np.zeros_like(th)
        for a, k, ph in zip(self.a, self.k, self.phi):
            q += a * np.sin(k * th + ph)
            dq += a * k * np.cos(k * th + ph)
            ddq -= a * k * k * np.sin(k * th + ph)
        return q, dq, ddq   # derivatives per radian of cycle angle

    def load(self, theta):
        s, e, r = self.window
        th = np.mod(theta, 2 * math.pi)
        return self.force * smoothstep((th - (s - r)) / r) * (1 - smoothstep((th - e) / r))


class SetupError(ValueError):
    """A scenario the comparison cannot use (names the key)."""


#: The co-design's page (design/machine/doc.py writes it), the fair comparison.
HM_DESIGN = REPO / "docs" / "hm_design.md"


def fair_comparison(page: Path = HM_DESIGN) -> dict:
    """The seven-bar press rows of ``page``'s first table, C-loop columns.

    Returns ``{"peak": (hm, direct, ratio), "energy": (hm, direct, ratio)}``
    [N m, N m, -] and [J, J, -]: the optimised HM servo in the C loop, the
    optimised direct drive and their ratio.  Raises SetupError naming the
    page and what it lacks, so that a reworded page fails the report
    instead of leaving stale numbers in it.
    """
    try:
        text = page.read_text(encoding="utf-8")
    except OSError as exc:
        raise SetupError(f"{page}: cannot read the co-design page the report cites: {exc.strerror}") from None
    section = text.split("\n## sevenbar", 1)
    if len(section) != 2:
        raise SetupError(f"{page}: no '## sevenbar' section (the seven-bar press task)")
    rows = [line.strip().strip("|").split("|") for line in section[1].splitlines() if line.startswith("|")]
    header = next((r for r in rows if "ratio, C loop" in [c.strip() for c in r]), None)
    if header is None:
        raise SetupError(f"{page}: the sevenbar section has no table with a 'ratio, C loop' column")
    cols = [c.strip() for c in header]
    want = {"peak": "peak torque", "energy": "energy per cycle"}
    out = {}
    for key, start in want.items():
        row = next((r for r in rows if r[0].strip().startswith(start)), None)
        if row is None:
            raise SetupError(f"{page}: the sevenbar table has no '{start}' row")
        cells = [c.strip() for c in row]
        try:
            out[key] = tuple(float(cells[cols.index(c)])
                             for c in ("HM servo, C loop", "optimised direct drive", "ratio, C loop"))
        except (ValueError, IndexError):
            raise SetupError(f"{page}: the sevenbar '{start}' row is not three numbers under 'HM servo, C loop', "
                             f"'optimised direct drive' and 'ratio, C loop': {row}") from None
    return out


def superseding_note(peak_ratio: float, energy_ratio: float, page: Path = HM_DESIGN) -> str:
    """The page's opening paragraph: its direct drive is not optimised, and
    ``page`` (whose numbers it quotes) supersedes it for design questions."""
    fair = fair_comparison(page)
    (hp, dp, rp), (he, de, re_) = fair["peak"], fair["energy"]
    return f"""> **Superseded for design questions by `docs/hm_design.md`.** Neither machine on this page
> is optimised: the direct drive (iii) is today's shipped seven-bar linkage with its servo
> crank locked, and the HM is the shipped linkage with the scenario's servo motion. So the
> HM servo's {peak_ratio:.2f} x peak torque and {energy_ratio:.2f} x energy per cycle below compare
> two unoptimised machines, not the two concepts. `docs/hm_design.md` optimises both (linkage,
> counterweights, flywheel, motion) with the same tool for the seven-bar press task, and
> there, in the C loop, the HM servo needs {rp:.3f} x the optimised direct drive's peak torque
> ({hp:.4g} against {dp:.4g} N m) and {re_:.3f} x its energy per cycle ({he:.4g} against
> {de:.4g} J). This page stays as the record of the paper's Fig. 1 claim on the
> shipped machine.
"""


def scenario_law(path) -> Law:
    """The seven-bar scenario's trajectory and load as a per-cycle Law."""
    import tomllib
    with open(path, "rb") as fh:
        doc = tomllib.load(fh)
    t1, t2 = doc["trajectory"]["q1"], doc["trajectory"]["q2"]
    w = float(t1["rate"])
    if not w > 0 or t1["amplitude"]:
        raise SetupError(f"{path}: [trajectory.q1] must be a constant-speed CV motion (rate > 0, no harmonics)")
    if t2["rate"] != 0.0:
        raise SetupError(f"{path}: [trajectory.q2] rate must be 0 (a periodic servo motion)")
    k = [o / w for o in t2["omega"]]
    if any(abs(x - round(x)) > 1e-9 or round(x) < 1 for x in k):
        raise SetupError(f"{path}: [trajectory.q2] omega must be multiples of q1's rate {w}")
    ld = doc.get("load", {})
    to_angle = 2 * math.pi / float(ld.get("period", 2 * math.pi / w))
    force = float(ld.get("force", [0.0, 0.0])[1])
    window = tuple(float(ld.get(key, 0.0)) * to_angle for key in ("start", "stop", "ramp"))
    if force and window[2] <= 0:
        raise SetupError(f"{path}: [load] ramp must be > 0")
    return Law(w, float(t1["offset"]), float(t2["offset"]), tuple(t2["amplitude"]), tuple(int(round(x)) for x in k),
               tuple(t2["phase"]), force, window, int(doc["simulation"].get("mode", 0)))


@dataclass
class Drive:
    """Joint motion and motor torques of one drive over one cycle."""
    name: str
    t: np.ndarray
    q: np.ndarray     # (N, 2)
    dq: np.ndarray
    ddq: np.ndarray
    tau: np.ndarray   # (N, 2) motor torques [N m]
    y: np.ndarray     # ram height [m]

    @property
    def power(self):
        return self.tau * self.dq


def _torques(lib, p, mode, q, dq, ddq, Fy):
    tau = np.empty_like(q)
    for i in range(len(q)):
        tau[i] = (lib.inverse_dynamics(p, mode, q[i], dq[i], ddq[i])
                  - lib.output_force(p, mode, q[i], np.array([0.0, Fy[i]])))
    return tau


def drives(setup: Setup):
    """(HM, direct) Drive records over one cycle, on the same ram motion.

    The HM runs the scenario's motion; the direct drive's crank q1 (servo
    crank locked at ``setup.lock``) follows the HM's ram height by Newton,
    its rate and acceleration by implicit differentiation of the output
    kinematics (v = J dq, a = J ddq + a|ddq=0)."""
    law = scenario_law(_path(setup.scenario))
    if setup.load is not None:
        law = replace(law, force=setup.load)
    w = law.rate if setup.omega is None else setup.omega
    lib, p_hm = _params(setup, setup.flywheel)
    _, p_dd = _params(setup, 0.0)
    mode = law.mode
    theta = np.linspace(0.0, 2 * math.pi, setup.samples, endpoint=False)
    t = theta / w
    n = len(theta)
    s, ds, dds = law.servo(theta)
    q_hm = np.column_stack([law.q1_0 + theta, s])
    dq_hm = np.column_stack([np.full(n, w), w * ds])
    ddq_hm = np.column_stack([np.zeros(n), w * w * dds])
    Fy = law.load(theta)
    kin = [lib.output_kinematics(p_hm, mode, q_hm[i], dq_hm[i], ddq_hm[i]) for i in range(n)]
    y_d, v_d, a_d = (np.array([k_[j][1] for k_ in kin]) for j in (0, 1, 2))
    hm = Drive("hm", t, q_hm, dq_hm, ddq_hm, _torques(lib, p_hm, mode, q_hm, dq_hm, ddq_hm, Fy), y_d)

    z = np.zeros(2)
    q_dd = np.zeros((n, 2))
    dq_dd = np.zeros((n, 2))
    ddq_dd = np.zeros((n, 2))
    q_dd[:, 1] = setup.lock
    # start on the descending branch at the ram's highest point: there the
    # crank reverses (pendulum mode) and the Newton start is unambiguous
    i0 = int(np.argmax(y_d))
    guess = float(q_hm[i0, 0])
    for j in range(n):
        i = (i0 + j) % n
        q = np.array([guess, setup.lock])
        for _ in range(60):
            x, _, _, J = lib.output_kinematics(p_dd, mode, q, z, z)
            r = x[1] - y_d[i]
            if abs(r) < 1e-13:
                break
            if abs(J[1, 0]) < 1e-3:
                raise DriveError(f"direct drive: the crank reaches a dead centre at cycle angle {theta[i]:.4g} rad "
                                 f"(ram height {y_d[i]:.6g} m); the ram's motion leaves its stroke with q2 = {setup.lock}")
            q[0] -= r / J[1, 0]
        else:
            raise DriveError(f"direct drive: no crank angle puts the ram at {y_d[i]:.6g} m")
        guess = q[0]
        _, _, _, J = lib.output_kinematics(p_dd, mode, q, z, z)
        if abs(J[1, 0]) < 1e-3:
            raise DriveError(f"direct drive: dead centre at cycle angle {theta[i]:.4g} rad")
        q_dd[i] = q
        dq_dd[i, 0] = v_d[i] / J[1, 0]
        a0 = lib.output_kinematics(p_dd, mode, q, dq_dd[i], z)[2][1]
        ddq_dd[i, 0] = (a_d[i] - a0) / J[1, 0]
    y_dd = np.array([lib.output_kinematics(p_dd, mode, qi, z, z)[0][1] for qi in q_dd])
    direct = Drive("direct", t, q_dd, dq_dd, ddq_dd, _torques(lib, p_dd, mode, q_dd, dq_dd, ddq_dd, Fy), y_dd)
    return hm, direct, law


@dataclass
class SlipRun:
    """The HM with a slip-model CV motor, last cycle of a settled run."""
    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    tau: np.ndarray     # (N, 2): CV motor torque, servo torque [N m]
    speed_ripple: float  # (max - min) / mean of the CV speed


def slip_run(setup: Setup, stiffness: float, cycles: int = 5, steps: int = 720) -> SlipRun:
    """The HM with a real CV motor: tau_cv = k (omega_sync - dq1), the
    linear slip model, on a crank with the setup's flywheel, and the servo
    slaved to the CV angle (q2 = f(q1 - q1_0), an electronic cam, so the ram
    keeps its path per CV angle while the CV speed droops under load).

    With q2 = f(theta): dq2 = f' dq1, ddq2 = f'' dq1^2 + f' ddq1, so joint
    1's row of D ddq + h = tau gives ddq1, joint 2's the servo torque.
    omega_sync starts from the nominal speed plus the mean constant-speed
    torque over k and is corrected after every cycle by that cycle's mean
    speed error, so the settled cycle runs at the nominal rate."""
    law = scenario_law(_path(setup.scenario))
    if setup.load is not None:
        law = replace(law, force=setup.load)
    if not stiffness > 0:
        raise SetupError(f"slip stiffness must be > 0 N m s, got {stiffness}")
    w = law.rate if setup.omega is None else setup.omega
    lib, p = _params(setup, setup.flywheel)
    mode = law.mode
    hm, _, _ = drives(replace(setup, samples=steps))
    mean_torque = float(np.mean(hm.tau[:, 0]))  # at constant speed: net work / (2 pi)
    w_sync = w + mean_torque / stiffness
    z = np.zeros(2)

    def accel(x):
        q1, dq1 = x
        th = q1 - law.q1_0
        f, f1, f2 = (float(v) for v in law.servo(th))
        q = np.array([q1, f])
        dq = np.array([dq1, f1 * dq1])
        D = lib.mass_matrix(p, mode, q)
        h = lib.inverse_dynamics(p, mode, q, dq, z) - lib.output_force(p, mode, q, np.array([0.0, float(law.load(th))]))
        tau_cv = stiffness * (w_sync - dq1)
        ddq1 = (tau_cv - h[0] - D[0, 1] * f2 * dq1 ** 2) / (D[0, 0] + D[0, 1] * f1)
        ddq2 = f2 * dq1 ** 2 + f1 * ddq1
        tau_servo = D[1, 0] * ddq1 + D[1, 1] * ddq2 + h[1]
        return np.array([dq1, ddq1]), tau_cv, tau_servo, q, dq

    # the crank's effective inertia along the cam, D11 + D12 f'; the slip
    # term makes the ODE stiff with rate k / J_eff, which RK4 must resolve
    f1s = law.servo(hm.q[:, 0] - law.q1_0)[1]
    j_eff = np.array([(lambda D: D[0, 0] + D[0, 1] * f1)(lib.mass_matrix(p, mode, q)) for q, f1 in zip(hm.q, f1s)])
    if j_eff.min() <= 0:
        raise DriveError("the cam-slaved CV crank has a non-positive effective inertia somewhere on the cycle")
    dt = 2 * math.pi / w / steps
    sub = max(1, math.ceil(dt * stiffness / j_eff.min()))
    h_ = dt / sub
    x = np.array([law.q1_0, w])
    rec = []
    start = x[0]
    for k in range(cycles * steps):
        if k and k % steps == 0:
            # the motor's synchronous speed is chosen for the rated cycle
            # rate: correct it by the last cycle's mean speed error
            w_sync += w - (x[0] - start) / (steps * dt)
            start = x[0]
        f0, tc, ts, q, dq = accel(x)
        if k >= (cycles - 1) * steps:
            rec.append((k * dt, q, dq, tc, ts))
        for j in range(sub):
            if j:
                f0 = accel(x)[0]
            k2 = accel(x + 0.5 * h_ * f0)[0]
            k3 = accel(x + 0.5 * h_ * k2)[0]
            k4 = accel(x + h_ * k3)[0]
            x = x + h_ / 6 * (f0 + 2 * k2 + 2 * k3 + k4)
    t = np.array([r[0] for r in rec])
    q = np.array([r[1] for r in rec])
    dq = np.array([r[2] for r in rec])
    tau = np.array([[r[3], r[4]] for r in rec])
    return SlipRun(t, q, dq, tau, float(np.ptp(dq[:, 0]) / np.mean(dq[:, 0])))


def motor_metrics(t, tau, dq) -> dict:
    """Peak and RMS torque, peak power, energy per cycle (|P| and net) of one
    motor over one cycle sampled uniformly in time (``t`` without the end point)."""
    dt = t[1] - t[0]
    P = tau * dq
    return {"peak_torque": float(np.max(np.abs(tau))), "rms_torque": float(np.sqrt(np.mean(tau ** 2))),
            "peak_power": float(np.max(np.abs(P))), "energy": float(np.sum(np.abs(P)) * dt),
            "net_energy": float(np.sum(P) * dt)}


def comparison(hm: Drive, direct: Drive) -> dict:
    """Rows of the Fig. 1 table."""
    rows = {
        "(i) HM servo (joint 2)": motor_metrics(hm.t, hm.tau[:, 1], hm.dq[:, 1]),
        "(i) HM CV motor (joint 1)": motor_metrics(hm.t, hm.tau[:, 0], hm.dq[:, 0]),
        "(ii) both servo: joint 1": motor_metrics(hm.t, hm.tau[:, 0], hm.dq[:, 0]),
        "(ii) both servo: joint 2": motor_metrics(hm.t, hm.tau[:, 1], hm.dq[:, 1]),
        "(iii) direct drive servo": motor_metrics(direct.t, direct.tau[:, 0], direct.dq[:, 0]),
    }
    a, b = rows["(ii) both servo: joint 1"], rows["(ii) both servo: joint 2"]
    P = hm.power.sum(axis=1)
    dt = hm.t[1] - hm.t[0]
    rows["(ii) both servo: total"] = {
        "peak_torque": a["peak_torque"] + b["peak_torque"],  # installed: one motor sized per joint
        "rms_torque": math.hypot(a["rms_torque"], b["rms_torque"]),
        "peak_power": float(np.max(np.abs(P))),
        "energy": a["energy"] + b["energy"], "net_energy": float(np.sum(P) * dt)}
    return rows


COLUMNS = (("peak_torque", "peak abs(tau) [N m]"), ("rms_torque", "RMS tau [N m]"),
           ("peak_power", "peak abs(P) [W]"), ("energy", "energy/cycle, int abs(P) [J]"),
           ("net_energy", "net int P [J]"))


def markdown_table(rows: dict) -> str:
    head = "| drive | " + " | ".join(c for _, c in COLUMNS) + " |\n|---|" + "---:|" * len(COLUMNS) + "\n"
    return head + "".join(f"| {k} | " + " | ".join(f"{v[c]:.4g}" for c, _ in COLUMNS) + " |\n"
                          for k, v in rows.items())


def sweep(setup: Setup, key: str, values) -> list[dict]:
    """HM servo vs direct drive (peak torque, energy) over one Setup field."""
    out = []
    for v in values:
        hm, dd, _ = drives(replace(setup, **{key: v}))
        r = comparison(hm, dd)
        out.append({key: v, "hm": r["(i) HM servo (joint 2)"], "both": r["(ii) both servo: total"],
                    "direct": r["(iii) direct drive servo"]})
    return out


def _figures(out: Path, hm: Drive, dd: Drive, speeds, flywheels) -> list[str]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = []
    for kind, label, f in (("torque", "servo torque [N m]", lambda d: d.tau),
                           ("power", "servo power [W]", lambda d: d.power)):
        fig, ax = plt.subplots(figsize=(7, 3.6))
        ax.plot(dd.t, f(dd)[:, 0], "k-", label="(iii) direct drive servo")
        ax.plot(hm.t, f(hm)[:, 1], "C0-", label="(i) HM servo")
        ax.plot(hm.t, f(hm)[:, 0], "C1--", lw=0.9, label="(ii) second servo on the CV joint")
        ax.set_xlabel("t [s]")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        ax.set_title(f"Fig. 1 ({'a' if kind == 'torque' else 'b'}) made quantitative: {label.split(' [')[0]}")
        name = f"fig1_servo_{kind}.png"
        fig.tight_layout()
        fig.savefig(out / name, dpi=110, metadata={"Software": None})
        plt.close(fig)
        names.append(name)
    for key, rows, xlabel in (("omega", speeds, "CV speed = cycle rate [rad/s]"),):
        fig, axs = plt.subplots(1, 2, figsize=(9, 3.4))
        x = [r[key] for r in rows]
        for ax, metric, yl in ((axs[0], "peak_torque", "peak abs(tau) [N m]"), (axs[1], "energy", "energy/cycle [J]")):
            for k, style, lab in (("hm", "C0o-", "(i) HM servo"), ("both", "C1s--", "(ii) both servos"),
                                  ("direct", "ko-", "(iii) direct drive")):
                ax.plot(x, [r[k][metric] for r in rows], style, label=lab)
            ax.set_xlabel(xlabel)
            ax.set_ylabel(yl)
            ax.grid(alpha=0.3)
            if key == "omega":
                ax.set_xscale("log")
                ax.set_yscale("log")
        axs[0].legend(fontsize=8)
        fig.tight_layout()
        name = "sweep_speed.png"
        fig.savefig(out / name, dpi=110, metadata={"Software": None})
        plt.close(fig)
        names.append(name)
    fig, axs = plt.subplots(1, 2, figsize=(9, 3.4))
    for fw, run in flywheels:
        axs[0].plot(run.t - run.t[0], run.dq[:, 0], label=f"flywheel {fw:g} kg m^2")
        axs[1].plot(run.t - run.t[0], run.tau[:, 0])
    axs[0].set_ylabel("CV speed [rad/s]")
    axs[1].set_ylabel("CV motor torque [N m]")
    for ax in axs:
        ax.set_xlabel("t [s] (one settled cycle)")
        ax.grid(alpha=0.3)
    axs[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "sweep_flywheel.png", dpi=110, metadata={"Software": None})
    plt.close(fig)
    names.append("sweep_flywheel.png")
    return names


def _i1(setup: Setup) -> float:
    lib, p = _params(setup, setup.flywheel)
    return float(p[lib.param_names.index("I1")])


def _sweep_table(key: str, label: str, rows_) -> str:
    head = (f"| {label} | HM servo peak [N m] | direct peak [N m] | HM/direct peak | HM servo energy [J] | "
            "direct energy [J] | HM/direct energy | both servos: installed peak [N m] | both servos: energy [J] |\n"
            "|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n")
    return head + "".join(
        f"| {r[key]:g} | {r['hm']['peak_torque']:.4g} | {r['direct']['peak_torque']:.4g} | "
        f"{r['hm']['peak_torque'] / r['direct']['peak_torque']:.3f} | {r['hm']['energy']:.4g} | "
        f"{r['direct']['energy']:.4g} | {r['hm']['energy'] / r['direct']['energy']:.3f} | "
        f"{r['both']['peak_torque']:.4g} | {r['both']['energy']:.4g} |\n" for r in rows_)


def _peak(run, j):
    return float(np.max(np.abs(run.tau[:, j])))


def _slip_table(flywheels) -> str:
    head = ("| flywheel [kg m^2] | mean CV speed [rad/s] | CV speed ripple (max-min)/mean | CV motor peak [N m] | CV motor RMS [N m] | "
            "servo peak [N m] | servo RMS [N m] | servo energy [J] |\n|---:|---:|---:|---:|---:|---:|---:|---:|\n")
    out = []
    for fw, r in flywheels:
        cv = motor_metrics(r.t, r.tau[:, 0], r.dq[:, 0])
        sv = motor_metrics(r.t, r.tau[:, 1], r.dq[:, 1])
        out.append(f"| {fw:g} | {float(np.mean(r.dq[:, 0])):.4g} | {r.speed_ripple:.3f} | {cv['peak_torque']:.4g} | {cv['rms_torque']:.4g} | "
                   f"{sv['peak_torque']:.4g} | {sv['rms_torque']:.4g} | {sv['energy']:.4g} |\n")
    return head + "".join(out)


SPEEDS = (0.5, 1.0, 2.0, 3.0, 6.0, 10.0, 20.0)
FLYWHEELS = (0.0, 0.05, 0.2, 1.0)
SLIP_STIFFNESS = 1.0  # N m s / rad: a soft (high-slip) CV motor, so the flywheel's filtering shows


def report(setup: Setup, out: Path) -> str:
    """Compute everything, write the figures and DIR/hybrid_vs_direct.md; return its text."""
    hm, dd, law = drives(setup)
    w = hm.dq[0, 0]
    rows = comparison(hm, dd)
    speeds = sweep(setup, "omega", SPEEDS)
    flywheels = [(fw, slip_run(replace(setup, flywheel=fw), SLIP_STIFFNESS)) for fw in FLYWHEELS]
    figs = _figures(out, hm, dd, speeds, flywheels)
    hm_s, dd_s = rows["(i) HM servo (joint 2)"], rows["(iii) direct drive servo"]
    torque_fails = [r["omega"] for r in speeds if r["hm"]["peak_torque"] >= r["direct"]["peak_torque"]]
    energy_fails = [r["omega"] for r in speeds if r["hm"]["energy"] >= r["direct"]["energy"]]

    def listed(xs):
        return ", ".join(f"{x:g}" for x in xs) + " rad/s" if xs else "none of the swept speeds"

    note = superseding_note(hm_s["peak_torque"] / dd_s["peak_torque"], hm_s["energy"] / dd_s["energy"])
    text = f"""# Hybrid machine vs direct drive: the paper's Fig. 1 as numbers

{note}
Written by `python -m hmgen.studies.hybrid_vs_direct --out DIR`. It computes every
number below: the seven-bar press (`{setup.params}`), with the ram motion and
process load of `{setup.scenario}`, and torques from the generated library's
inverse dynamics (motor torque = inverse dynamics - J^T F of the load).

## Definitions

- **Required output**: the scenario's ram motion. Over one cycle the ram
  makes a {np.ptp(hm.y) * 1e3:.2f} mm stroke with a dwell (see the scenario file).
  A {law.force:g} N process load pushes up on the ram from cycle angle
  {law.window[0]:.3g} rad to {law.window[1]:.3g} rad (with {law.window[2]:.3g} rad C^2 ramps).
- **(i) HM**: the CV motor holds q1 = omega t at constant speed (ideal speed
  regulation), so it supplies joint 1's torque. The servo runs q2, the
  scenario's 8-harmonic motion. The servo torque is joint 2's. The CV crank
  carries the params' flywheel (I1 = {_i1(setup):.4g} kg m^2).
- **(ii) both joints servo-driven**: the same joint motion as (i), with the
  CV joint's torque counted as servo torque too. The "installed" peak is the
  sum of the two motors' peaks, since each joint needs its own motor.
- **(iii) direct drive**, as ref. [7] compares it ("a direct servo motor"):
  one servo on the crank shaft q1 produces the whole output motion. The
  servo crank is locked at q2 = {setup.lock:g} rad, and there is no CV motor
  and no flywheel (Table 1's I1 = {TABLE1_I1} kg m^2). The crank follows the
  HM's ram height exactly: Newton on the height, with rate and acceleration
  from implicit differentiation of the output kinematics. Its ram matches
  the HM's to {np.max(np.abs(dd.y - hm.y)):.1e} m. With the crank rotating
  fully, the ram's stroke would have to equal the linkage's natural stroke,
  so the crank swings back and forth inside one branch (crank angle
  {dd.q[:, 0].min():.3f} .. {dd.q[:, 0].max():.3f} rad), as a servo press does in its
  reversing ("pendulum") mode. Why this definition: it is the machine a
  hybrid press replaces. It has the same links, masses, load and ram motion,
  and "without the CV motor's contribution" then means exactly that one
  motor supplies all the power.
- **Power** P = tau dq for each motor. **Energy per cycle** = int abs(P) dt
  (a servo drive seldom recovers braking energy); **net** = int P dt.

## Nominal: omega = {w:g} rad/s ({60 * w / (2 * math.pi):.3g} cycles/min)

{markdown_table(rows)}
Figures in the style of Fig. 1: {', '.join(f'`{f}`' for f in figs[:2])}.

## Dependence on output speed (cycle rate = CV speed)

The same ram motion per cycle, run faster or slower.

{_sweep_table("omega", "omega [rad/s]", speeds)}
Figure: `{figs[2]}`.

## Dependence on the flywheel on the CV crank

With an ideal, speed-regulated CV motor the flywheel changes nothing in (i)
or (ii): the CV crank does not accelerate, so its inertia carries no torque.
It matters once the CV motor's speed may droop. The rows below model that
with a linear slip model tau_cv = k (omega_sync - dq1), k = {SLIP_STIFFNESS:g} N m s, with
omega_sync set for the nominal mean speed, and the servo slaved to the CV
angle (an electronic cam, q2 = f(q1)), so the ram keeps its path per CV angle.
Each row is the last of 5 simulated cycles (RK4); omega_sync is corrected
after each cycle for the nominal mean speed.

{_slip_table(flywheels)}
Figure: `{figs[3]}`.

## Where the paper's claim holds, and where it fails

- Nominal: the HM servo needs {hm_s['peak_torque'] / dd_s['peak_torque']:.2f} x the direct drive's peak
  torque, {hm_s['rms_torque'] / dd_s['rms_torque']:.2f} x its RMS torque, {hm_s['peak_power'] / dd_s['peak_power']:.2f} x its peak power and
  {hm_s['energy'] / dd_s['energy']:.2f} x its energy per cycle. The CV motor supplies the net work
  ({rows['(i) HM CV motor (joint 1)']['net_energy']:.3g} J per cycle against the servo's {hm_s['net_energy']:.3g} J).
- **Energy and power**: the claim holds wherever the HM servo's energy is
  below the direct drive's. It fails at: {listed(energy_fails)}.
- **Torque**: the claim fails wherever the HM servo's peak torque is not
  below the direct drive's. That happens at: {listed(torque_fails)}.
  The servo's peak is set by static load, not by speed: at {speeds[0]['omega']:g} rad/s it is
  already {speeds[0]['hm']['peak_torque']:.3g} N m ({speeds[0]['hm']['peak_torque'] / hm_s['peak_torque']:.0%} of the nominal peak). Gravity of the
  links and ram and the process load act on the servo crank, which holds them
  at low speed (so it moves little and does little work). A servo with little
  *power* is not a servo with little *torque*.
- **(ii)**: with both joints servo-driven, the pair's installed torque
  ({rows['(ii) both servo: total']['peak_torque']:.3g} N m) and energy ({rows['(ii) both servo: total']['energy']:.3g} J) exceed the direct drive's
  ({dd_s['peak_torque']:.3g} N m, {dd_s['energy']:.3g} J). The HM's advantage lives entirely in the CV
  motor being a cheap constant-speed machine, not in less total torque.
- **Flywheel**: it sizes the CV motor, not the servo. With the slip-model CV
  motor, growing the flywheel from {FLYWHEELS[0]:g} to {FLYWHEELS[-1]:g} kg m^2 cuts the speed ripple
  from {flywheels[0][1].speed_ripple:.1%} to {flywheels[-1][1].speed_ripple:.1%} and the CV motor's peak torque from
  {_peak(flywheels[0][1], 0):.3g} to {_peak(flywheels[-1][1], 0):.3g} N m (mean {float(np.mean(flywheels[-1][1].tau[:, 0])):.3g} N m), while the servo's peak stays
  {_peak(flywheels[0][1], 1):.3g} .. {_peak(flywheels[-1][1], 1):.3g} N m. With a small flywheel the "constant-velocity" motor
  is not constant: a ripple this large breaks the premise of the HM (the ram's
  timing drifts with the load). On the direct drive's reversing crank a flywheel
  would only add torque.
"""
    (out / "hybrid_vs_direct.md").write_text(text, encoding="utf-8")
    return text


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="hmgen hybrid-vs-direct", description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", required=True, help="output directory")
    ap.add_argument("--omega", type=float, default=Setup.omega, help="CV speed = cycle rate [rad/s]")
    ap.add_argument("--load", type=float, default=Setup.load, help="process load on the ram [N]")
    ap.add_argument("--samples", type=int, default=Setup.samples, help="samples per cycle")
    ap.add_argument("--scenario", default=Setup.scenario, type=arg_type("scenario"), help="seven-bar scenario giving the ram motion and load")
    ap.add_argument("--lock", type=float, default=Setup.lock, help="direct drive's locked servo crank angle [rad]")
    args = ap.parse_args(argv)
    if args.omega is not None and not (args.omega > 0 and math.isfinite(args.omega)):
        print(f"error: --omega must be a positive number, got {args.omega}", file=sys.stderr)
        return 2
    if args.samples < 16:
        print(f"error: --samples must be at least 16, got {args.samples}", file=sys.stderr)
        return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    try:
        report(Setup(omega=args.omega, load=args.load, samples=args.samples, scenario=args.scenario,
                     lock=args.lock), out)
    except (DriveError, SetupError, FileNotFoundError, KeyError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {out / 'hybrid_vs_direct.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
