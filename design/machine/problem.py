"""The co-design NLP of one drive, its multi-start solve and the dense re-check.

On N uniform nodes of cycle angle (plus the key points' angles and a free
angle where the output reaches its top) the joint motion is explicit in the
decision vector (:mod:`.variables`); the derived model's Functions, mapped
over the points with p symbolic, give the inverse-dynamics torques, the
output position, the dependent coordinates with the loop-closure margins
and singularity measure, the CV joint's inertia and the load's J^T F.  The
motor torque is inverse dynamics minus J^T F of the load (the C loop adds
J^T F to the motor torque).  CasADi differentiates all of it exactly (every
decision variable, geometry and inertia included); IPOPT solves it with
those gradients and Jacobians and a limited-memory Hessian (memory
``[solver] lbfgs_history``, 30 by default) (``[solver]
hessian = "exact"`` is not offered: the second derivatives of the seven-bar
over all nodes cost more than they save).

Constraints (``Problem.rows`` names every block, so the binding one can be
reported with its cycle angle): output within the stroke, the top reached,
the dwell band, key points (each tightened by ``margin``, kept for the
closed loop), loop closure, singularity margin, transmission angles, link
ratios, motor torque and speed limits, and for the hybrid machine the CV
speed ripple, estimated as the coefficient of fluctuation
E_fluct / ((J + mean D_cv,cv) omega^2) with E_fluct = max - min of the
cumulative CV work int (tau_cv - mean tau_cv) dtheta, required below
``ripple_safety * cv_ripple`` (the C loop's slip motor measures the real one).
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .variables import Layout

from hmgen.design.iteration import IterationCallback



def smoothstep(u):
    u = np.clip(u, 0.0, 1.0)
    return u ** 3 * (10.0 + u * (6.0 * u - 15.0))


def load_force(load: dict | None, t) -> np.ndarray:
    """The process force (len(t), 2) [N] at times t, as sim/csrc/hmsim.c applies it."""
    t = np.asarray(t, dtype=float)
    out = np.zeros((len(t), 2))
    if load is None:
        return out
    tau = np.mod(t, load["period"]) if load["period"] > 0 else t
    w = smoothstep((tau - load["start"]) / load["ramp"]) * (1 - smoothstep((tau - (load["stop"] - load["ramp"]))
                                                                          / load["ramp"]))
    w = np.where((tau < load["start"]) | (tau > load["stop"]), 0.0, w)
    out[:, 0], out[:, 1] = w * load["force"][0], w * load["force"][1]
    return out


def ramp_angles(spec, per_ramp: int = 12) -> np.ndarray:
    """Cycle angles inside the load's two ramps (where its force changes fast)."""
    ld = spec.load
    if ld is None:
        return np.zeros(0)
    out = []
    for a in (ld["start"], ld["stop"] - ld["ramp"]):
        ts = a + ld["ramp"] * (np.arange(per_ramp) + 0.5) / per_ramp
        out.append(np.mod(ts * spec.rate, 2 * math.pi))
    return np.concatenate(out)


@dataclass
class Row:
    name: str          # what the constraint block is
    start: int
    size: int
    lb: np.ndarray
    ub: np.ndarray
    angles: np.ndarray | None = None  # cycle angle of each row (None: not per angle)


@dataclass
class Problem:
    layout: Layout
    nodes: int
    theta: np.ndarray
    x: ca.MX
    f: ca.MX
    g: ca.MX
    rows: list
    signals: ca.Function         # x -> named per-node signals (numbers)
    signal_names: list
    objectives: dict = field(default_factory=dict)  # name -> MX
    slack: ca.MX | None = None   # the energy's positive-power slack (N), appended to x for the solver
    power: ca.Function | None = None  # x -> the motor's power at the nodes

    @property
    def lbg(self):
        return np.concatenate([r.lb for r in self.rows])

    @property
    def ubg(self):
        return np.concatenate([r.ub for r in self.rows])


def _transmission_pairs(meta):
    """(kind, a, b): per dyad, the coordinate names whose angle difference is its transmission (RRR: the two
    links; RRP: the link against the slider's direction, b = a direction in rad)."""
    bodies = {b["name"]: b for b in meta["mechanism"]["bodies"]}
    out = []
    for s in meta["mechanism"]["solvers"]:
        if s["type"] == "RRR":
            out.append(("RRR", bodies[s["links"][0]]["coordinate"], bodies[s["links"][1]]["coordinate"]))
        elif s["type"] == "RRP":
            out.append(("RRP", bodies[s["link"]]["coordinate"], float(bodies[s["slider"]]["direction"])))
    return out


def build(layout: Layout, nodes: int, pareto: tuple | None = None, objective: str | None = None,
          task_only: bool = False) -> Problem:
    """The NLP on ``nodes`` uniform nodes.  ``pareto = (name, bound)`` adds ``objective name <= bound``;
    ``task_only``: the task's own bounds (no margin for the closed loop, ripple safety 1), for the dense check."""
    spec, model = layout.spec, layout.model
    meta = model.meta
    N = nodes
    theta = np.linspace(0.0, 2 * math.pi, N, endpoint=False)
    # extra evaluation angles: the key points, then the dwell window's ends
    # (the output is steep there, so a node grid alone would miss the edge)
    kp = np.array([k.angle for k in spec.key_points] + list(spec.dwell))
    nk = len(spec.key_points)
    x = ca.MX.sym("x", layout.nx)
    p = layout.params(x)
    qn, dqn, ddqn = layout.motion(x, theta)
    th_top = layout.get(x, "theta_top")
    parts = [layout.motion(x, None, theta_sym=th_top)]
    if len(kp):
        parts.append(layout.motion(x, kp))
    Qx = ca.horzcat(*[pp[0] for pp in parts])
    n_x = Qx.shape[1]
    sigma = ca.DM(model.sigma(spec.mode))
    z = ca.DM.zeros(2, n_x)
    y_x = model.f("output_kinematics").map(n_x)(ca.repmat(p, 1, n_x), ca.repmat(sigma, 1, n_x), Qx, z, z)[0]
    y_x = y_x[spec.axis, :].T
    y_top, y_kp = y_x[0], y_x[1:]
    Pn, Sn = ca.repmat(p, 1, N), ca.repmat(sigma, 1, N)
    ok = model.f("output_kinematics").map(N)(Pn, Sn, qn, dqn, ddqn)
    y, vout = ok[0][spec.axis, :].T, ok[1]
    tau = model.f("inverse_dynamics").map(N)(Pn, Sn, qn, dqn, ddqn)
    t = theta / spec.rate
    F = load_force(spec.load, t)
    tau_ext = model.f("output_force").map(N)(Pn, Sn, qn, ca.DM(F.T))
    u = tau - tau_ext                     # motor torques, 2 x N
    qdep, guard = model.guard.map(N)(Pn, Sn, qn)
    D = model.f("mass_matrix").map(N)(Pn, Sn, qn)  # 2 x 2N
    cv, m = spec.cv_joint, layout.motor
    d_cv = D[cv, ca.Slice(cv, 2 * N, 2)].T
    um = u[m, :].T
    dqm = dqn[m, :].T
    h = 2 * math.pi / N / spec.rate       # s per node
    peak = layout.get(x, "peak")
    rms2 = ca.sumsqr(um) / N
    # int |P| dt, exactly and smoothly: P = P+ - P- with a slack s >= max(P, 0) per node, |P| <= 2 s - P
    # (equal at the optimum of any problem that bounds or minimises it); the signals use s = max(P, 0)
    power = um * dqm
    slack = ca.MX.sym("power_pos", N)
    energy = ca.sum1(2 * slack - power) * h
    objs = {"peak": peak, "rms": ca.sqrt(rms2 + 1e-12), "energy": energy}
    kind = objective or spec.objective
    if kind == "peak":
        f = peak
    elif kind == "rms":
        f = rms2
    elif kind == "energy":
        f = energy
    else:
        f = sum(spec.weights[k] * objs[k] for k in ("peak", "rms", "energy") if spec.weights[k])
    if layout.has("flywheel"):
        f = f + 1e-4 * layout.get(x, "flywheel")  # picks the smallest flywheel that meets the ripple bound
    rows, gs = [], []
    off = [0]

    def add(name, expr, lb, ub, angles=None):
        n = expr.shape[0]
        rows.append(Row(name, off[0], n, np.broadcast_to(np.asarray(lb, float), (n,)).copy(),
                        np.broadcast_to(np.asarray(ub, float), (n,)).copy(), angles))
        gs.append(expr)
        off[0] += n

    mg = 0.0 if task_only else spec.margin
    safety = 1.0 if task_only else spec.ripple_safety
    inf = np.inf
    in_dwell = (theta >= spec.dwell[0]) & (theta <= spec.dwell[1])
    loaded = np.flatnonzero((np.linalg.norm(F, axis=1) > 0) & ~in_dwell)
    if len(loaded):
        # the process absorbs work and never gives it back: while the load acts the output moves against it
        # (F . v <= 0), so every design does the same work on the workpiece between the key point and the dwell
        # (inside the dwell the band bounds what is left: |F| x twice the band)
        Fl = ca.DM(F[loaded].T)
        add("output moves against the load (F . v <= 0)", ca.sum1(Fl * vout[:, loaded.tolist()]).T, -inf, 0.0,
            theta[loaded])
    if spec.process_work > 0:
        # the work the process needs per cycle (energy delivered to the workpiece, -int F . v dt)
        absorbed = -ca.sum1(ca.sum1(ca.DM(F.T) * vout).T) * h
        # the optimiser asks 2 % more: its node sum resolves the load's ramps coarsely (the dense check asks 1.0 x)
        add("process work >= required", absorbed, spec.process_work * (1.0 if task_only else 1.02), inf)
    add("output <= top + tolerance", y, -inf, spec.top + spec.top_tol - mg, theta)
    add("output >= bottom - tolerance", y, spec.bottom - spec.bottom_tol + mg, inf, theta)
    add("output reaches top - tolerance", y_top, spec.top - spec.top_tol + mg, inf)
    dw = (theta >= spec.dwell[0]) & (theta <= spec.dwell[1])
    idx = np.flatnonzero(dw)
    yd = ca.vertcat(y[idx.tolist()], y_kp[nk:nk + 2])
    add("dwell band", yd - spec.bottom, -spec.dwell_band + mg, spec.dwell_band - mg,
        np.concatenate([theta[idx], spec.dwell]))
    for i, k in enumerate(spec.key_points):
        add(f"key point {i} (angle {k.angle:g} rad)", y_kp[i] - k.value, -k.tolerance + mg, k.tolerance - mg,
            np.array([k.angle]))
    nmg = len(meta["mechanism"]["solvers"])
    for j in range(nmg):
        add(f"loop closure of dyad {j}", guard[j, :].T, 0.0, inf, theta)
    add("singularity margin", guard[nmg, :].T ** 2, spec.singularity ** 2, inf, theta)
    names = [*meta["q_ind"], *meta["q_dep"]]
    qall = ca.vertcat(qn, qdep)
    s2 = math.sin(spec.transmission + (0.0 if task_only else spec.transmission_node_margin)) ** 2
    for kind_, a, b in _transmission_pairs(meta):
        qa = qall[names.index(a), :].T
        if kind_ == "RRR":
            add(f"transmission angle {a}-{b}", ca.sin(qa - qall[names.index(b), :].T) ** 2, s2, inf, theta)
        else:
            add(f"transmission angle {a} against the slider line", ca.cos(qa - b) ** 2, s2, inf, theta)
    for r in spec.ratios:
        a, b = layout.get(x, f"geometry.{r.num}"), layout.get(x, f"geometry.{r.den}")
        add(f"ratio {r.num}/{r.den} >= {r.lo:g}", a - r.lo * b, 0.0, inf)
        add(f"ratio {r.num}/{r.den} <= {r.hi:g}", r.hi * b - a, 0.0, inf)
    add("motor torque limit", um, -spec.torque_limit, spec.torque_limit, theta)
    add("motor speed limit", dqm, -spec.speed_limit, spec.speed_limit, theta)
    add("energy slack (s - P >= 0)", slack - power, 0.0, inf, theta)
    add("peak epigraph (peak - tau)", peak - um, 0.0, inf, theta)
    add("peak epigraph (peak + tau)", peak + um, 0.0, inf, theta)
    th_r = ramp_angles(spec)
    if len(th_r):
        # the load's ramps are shorter than a few node spacings and the torque peaks there: extra points
        qr, dqr, ddqr = layout.motion(x, th_r)
        nr = len(th_r)
        Pr, Sr = ca.repmat(p, 1, nr), ca.repmat(sigma, 1, nr)
        ur = (model.f("inverse_dynamics").map(nr)(Pr, Sr, qr, dqr, ddqr)
              - model.f("output_force").map(nr)(Pr, Sr, qr, ca.DM(load_force(spec.load, th_r / spec.rate).T)))
        ur = ur[m, :].T
        add("peak epigraph at the load's ramps (peak - tau)", peak - ur, 0.0, inf, th_r)
        add("peak epigraph at the load's ramps (peak + tau)", peak + ur, 0.0, inf, th_r)
        add("motor torque limit at the load's ramps", ur, -spec.torque_limit, spec.torque_limit, th_r)
    if layout.drive == "hm":
        ucv = u[cv, :].T
        dth = 2 * math.pi / N
        work = ca.cumsum((ucv - ca.sum1(ucv) / N) * dth)
        emax, emin = layout.get(x, "energy_max"), layout.get(x, "energy_min")
        aux_work = work
        add("energy swing (max)", emax - work, 0.0, inf, theta)
        add("energy swing (min)", work - emin, 0.0, inf, theta)
        J = layout.get(x, "flywheel") if layout.has("flywheel") else 0.0
        jt = J + ca.sum1(d_cv) / N
        add("CV ripple estimate <= safety * bound", safety * spec.cv_ripple * jt * spec.rate ** 2
            - (emax - emin), 0.0, inf)
    if pareto is not None:
        name, bound = pareto
        add(f"pareto: {name} <= {bound:.6g}", objs[name], -inf, bound)
    g = ca.vertcat(*gs)
    # the signals are functions of x alone: the slack at its least value max(P, 0)
    at_slack = ca.Function("at_slack", [x, slack], [g, energy])
    g_x, energy_x = at_slack(x, ca.fmax(power, 0))
    objs_x = dict(objs, energy=energy_x)
    sig = {"y": y, "u0": u[0, :].T, "u1": u[1, :].T, "q0": qn[0, :].T, "q1": qn[1, :].T, "dq0": dqn[0, :].T,
           "dq1": dqn[1, :].T, "ddq0": ddqn[0, :].T, "ddq1": ddqn[1, :].T, "d_cv": d_cv,
           "singularity": guard[nmg, :].T}
    for k, v in objs_x.items():
        sig["obj_" + k] = v
    sig["y_top"] = y_top
    sig["work"] = aux_work if layout.drive == "hm" else ca.DM.zeros(N, 1)
    sig["p"] = p
    sig["g"] = g_x
    sig["power"] = power
    names_ = list(sig)
    fun = ca.Function("signals", [x], [sig[k] for k in names_], ["x"], names_)
    return Problem(layout, N, theta, x, f, g, rows, fun, names_, objs, slack=slack,
                   power=ca.Function("power", [x], [power]))


def _progress_line(label: str, stream):
    """One overwritten progress line every 5 IPOPT iterations (none without a stream)."""
    def report(k, f):
        if stream is not None and k % 5 == 1:
            print(f"\r{label}: iteration {k}, objective {f:.5g}   ", end="", file=stream, flush=True)
    return report


def solve(prob: Problem, x0, max_iter: int, label: str = "", stream=sys.stderr, history: int = 30) -> dict:
    """IPOPT from ``x0``; returns x, status, iterations, objective, seconds."""
    lo, hi = prob.layout.bounds()
    nx = prob.layout.nx
    x0 = np.clip(np.asarray(x0, float), lo, hi)
    s0 = np.maximum(np.array(prob.power(x0)).ravel(), 0.0)
    if not np.all(np.isfinite(s0)):
        s0 = np.zeros(prob.slack.shape[0])
    ns = prob.slack.shape[0]
    lo, hi = np.r_[lo, np.zeros(ns)], np.r_[hi, np.full(ns, np.inf)]
    x0 = np.r_[x0, s0]
    cb = IterationCallback(nx + ns, prob.g.shape[0], _progress_line(label, stream))
    opts = {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes", "ipopt.max_iter": max_iter,
            "ipopt.hessian_approximation": "limited-memory", "ipopt.limited_memory_max_history": history,
            "ipopt.tol": 1e-7,
            "ipopt.acceptable_tol": 1e-5, "ipopt.acceptable_iter": 10, "ipopt.constr_viol_tol": 1e-7,
            "ipopt.mu_strategy": "adaptive", "iteration_callback": cb}
    solver = ca.nlpsol("codesign", "ipopt", {"x": ca.vertcat(prob.x, prob.slack), "f": prob.f, "g": prob.g}, opts)
    t0 = time.perf_counter()
    r = solver(x0=x0, lbx=lo, ubx=hi, lbg=prob.lbg, ubg=prob.ubg)
    st = solver.stats()
    if stream is not None:
        print(f"\r{label}: {st['return_status']} after {st['iter_count']} iterations, objective "
              f"{float(r['f']):.5g}   ", file=stream, flush=True)
    return {"x": np.array(r["x"]).ravel()[:nx], "status": st["return_status"], "success": bool(st["success"]),
            "iterations": int(st["iter_count"]), "objective": float(r["f"]),
            "seconds": time.perf_counter() - t0}


def violations(prob: Problem, x) -> list[dict]:
    """Every constraint block's worst violation at ``x`` (> 0: violated), with the cycle angle where it is
    worst, and its slack (the smallest distance to a bound: 0 at a binding constraint)."""
    g = np.array(prob.signals(x=x)["g"]).ravel()
    out = []
    for r in prob.rows:
        v = g[r.start:r.start + r.size]
        below, above = r.lb - v, v - r.ub
        worst = np.maximum(below, above)
        k = int(np.argmax(worst))
        slack = np.minimum(np.where(np.isfinite(r.lb), v - r.lb, np.inf), np.where(np.isfinite(r.ub), r.ub - v, np.inf))
        ks = int(np.argmin(slack))
        scale = np.maximum(1.0, np.abs(np.where(np.isfinite(r.ub), r.ub, np.where(np.isfinite(r.lb), r.lb, 1.0))))
        out.append({"name": r.name, "violation": float(worst[k]) if np.all(np.isfinite(v)) else math.inf,
                    "angle": None if r.angles is None else float(r.angles[min(k, len(r.angles) - 1)]),
                    "slack": float(slack[ks]), "relative_slack": float(slack[ks] / scale[ks]),
                    "slack_angle": None if r.angles is None else float(r.angles[min(ks, len(r.angles) - 1)])})
    return out
