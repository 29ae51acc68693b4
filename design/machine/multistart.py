"""Seeded starts, IPOPT on each, the dense re-check, refinement and the best result.

Start 0 is the spec's start design (its parameter file with ``[start]``'s
values; the hybrid machine's servo from the ``[start] servo`` scenario, the
direct drive's crank at constant speed).  Starts 1.. perturb the free
geometry by +-``spread`` (relative), draw the counterweights uniformly in
their bounds and scale the motion's coefficients, from
``numpy.random.default_rng(seed + i)``.  Each solution is re-checked on a
grid ``check_factor`` times denser than the nodes; if a constraint is
violated there, the nodes are doubled and IPOPT restarts from it (at most
twice).  The auxiliary variables (top angle, peak bound, energy swing) are
set from the signals before every solve and check, so they never decide
feasibility on their own.  :func:`solve_all` runs independent solves (every
start of every optimisation of a phase) in ``[solver] workers`` forked
processes, which reach the CasADi Functions through :func:`register`.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import sys
import time
import tomllib
from dataclasses import dataclass

import numpy as np

from .problem import build, solve, violations
from .variables import Layout

FEAS_TOL = 1e-6
AUX = ("peak epigraph", "energy swing", "energy slack")


def servo_coefficients(path, servo_joint: int, rate: float, K: int):
    """(c0, a, b) of a scenario's servo trajectory, as cos/sin coefficients of the cycle angle."""
    doc = tomllib.loads(open(path, encoding="utf-8").read())
    tr = doc["trajectory"][f"q{servo_joint + 1}"]
    a, b = np.zeros(K), np.zeros(K)
    for A, w, ph in zip(tr["amplitude"], tr["omega"], tr["phase"]):
        j = int(round(w / rate))
        if abs(j * rate - w) > 1e-9 or not 1 <= j <= K:
            continue
        a[j - 1] += A * math.sin(ph)
        b[j - 1] += A * math.cos(ph)
    return float(tr["offset"]), a, b


def refresh_aux(prob, x):
    """Set the auxiliary variables of ``x`` from the signals (returns a copy)."""
    lay = prob.layout
    x = np.array(x, dtype=float)
    s = prob.signals(x=x)
    y = np.array(s["y"]).ravel()
    b = lay.block("theta_top")
    x[b.offset] = prob.theta[int(np.argmax(y))] if np.all(np.isfinite(y)) else x[b.offset]
    s = prob.signals(x=x)
    u = np.array(s[f"u{lay.motor}"]).ravel()
    x[lay.block("peak").offset] = float(np.max(np.abs(u))) if np.all(np.isfinite(u)) else 1.0
    if lay.has("energy_max"):
        w = np.array(s["work"]).ravel()
        if np.all(np.isfinite(w)):
            x[lay.block("energy_max").offset] = float(np.max(w))
            x[lay.block("energy_min").offset] = float(np.min(w))
    return x


def start_points(layout: Layout, n: int, servo0=None):
    spec = layout.spec
    lo, hi = layout.bounds()
    vals = {}
    for name in spec.geometry:
        vals[f"geometry.{name}"] = layout.p0[layout.pindex[name]]
    for cw in spec.counterweights:
        vals[f"cw.{cw.link}.mass"] = cw.mass[0]
        vals[f"cw.{cw.link}.position"] = 0.5 * (cw.position[0] + cw.position[1])
    if layout.has("flywheel"):
        vals["flywheel"] = 0.5 * (spec.flywheel[0] + spec.flywheel[1])
    if layout.drive == "hm" and servo0 is not None:
        vals["servo.c0"], vals["motion.a"], vals["motion.b"] = servo0
    if layout.drive == "direct":
        vals["lock"] = spec.direct_servo_start
        if spec.direct_crank == "swing":
            vals["phase"] = 0.5 * math.pi
            if layout.K:
                vals["motion.b"] = np.r_[0.5, np.zeros(layout.K - 1)]  # a swing of +-0.5 rad to start from
    base = np.clip(layout.pack(vals), lo, hi)
    out = [base]
    for i in range(1, n):
        rng = np.random.default_rng(spec.seed + i)
        x = base.copy()
        for name in spec.geometry:
            b = layout.block(f"geometry.{name}")
            x[b.offset] *= 1 + spec.spread * rng.uniform(-1, 1)
        for cw in spec.counterweights:
            for part in ("mass", "position"):
                b = layout.block(f"cw.{cw.link}.{part}")
                x[b.offset] = rng.uniform(b.lo[0], b.hi[0])
        if layout.K:
            for nm in ("motion.a", "motion.b"):
                b = layout.block(nm)
                x[b.offset:b.offset + b.size] *= 1 + spec.spread * rng.uniform(-1, 1, b.size)
        out.append(np.clip(x, lo, hi))
    return out


@dataclass
class Attempt:
    start: int
    status: str
    success: bool
    iterations: int
    objective: float
    seconds: float
    nodes: int
    feasible: bool
    worst: dict          # the worst dense-grid violation (name, violation, angle)
    x: np.ndarray
    label: str = ""
    key: str = ""
    cpu: float = 0.0
    wall: float = 0.0

    def summary(self) -> dict:
        return {"start": self.start, "label": self.label, "status": self.status, "success": self.success, "iterations": self.iterations,
                "objective": self.objective, "seconds": round(self.seconds, 2), "nodes": self.nodes,
                "feasible_on_dense_grid": self.feasible, "worst_dense_violation": self.worst,
                "wall_seconds": round(self.wall, 2), "cpu_seconds": round(self.cpu, 2)}


def dense_check(layout, x, nodes, factor, cache):
    """The task's constraints (its own tolerances, without the margin kept for the closed loop) on
    ``factor * nodes`` points: (ok, worst, all, x with its auxiliaries set on that grid)."""
    m = factor * nodes
    if m not in cache:
        cache[m] = build(layout, m, task_only=True)
    dp = cache[m]
    xa = refresh_aux(dp, x)
    vs = [v for v in violations(dp, xa) if not v["name"].startswith(AUX)]
    for v in vs:
        v["tolerance"] = tolerance(layout.spec, v["name"])
    worst = max(vs, key=lambda v: v["violation"] / v["tolerance"])
    return worst["violation"] <= worst["tolerance"], worst, vs, xa


def tolerance(spec, name: str) -> float:
    """The dense check's feasibility tolerance of a constraint block: FEAS_TOL in the block's own unit, except
    the sign of the load's power F . v [W], held to 1e-4 of the process's power scale |F| x stroke x rate (where
    the output turns, F . v crosses zero between the nodes by a few microwatts)."""
    if name.startswith("output moves against the load") and spec.load is not None:
        return max(FEAS_TOL, 1e-4 * math.hypot(*spec.load["force"]) * (spec.top - spec.bottom) * spec.rate)
    return FEAS_TOL


def run_starts(layout: Layout, label: str, servo0=None, x_starts=None, pareto=None, objective=None,
               stream=sys.stderr, max_refine: int = 2):
    """Every start (or the given ``x_starts``); returns (best Attempt or None, [Attempt ...], dense cache)."""
    spec = layout.spec
    starts = x_starts if x_starts is not None else start_points(layout, spec.starts, servo0)
    attempts, cache, probs = [], {}, {}
    for i, x0 in enumerate(starts):
        nodes = spec.nodes
        x = x0
        tot_it, tot_s = 0, 0.0
        for ref in range(max_refine + 1):
            if nodes not in probs:
                probs[nodes] = build(layout, nodes, pareto=pareto, objective=objective)
            prob = probs[nodes]
            x = refresh_aux(prob, x)
            r = solve(prob, x, spec.max_iter, f"{label} start {i + 1}/{len(starts)} ({nodes} nodes)", stream,
                      history=spec.history)
            tot_it += r["iterations"]
            tot_s += r["seconds"]
            x = r["x"]
            ok, worst, _, _ = dense_check(layout, x, nodes, spec.check_factor, cache)
            if ok or not r["success"] or ref == max_refine:
                break
            nodes *= 2
        attempts.append(Attempt(i, r["status"], r["success"], tot_it, r["objective"], tot_s, nodes,
                                bool(ok and r["success"]), worst, x, label))
    good = [a for a in attempts if a.feasible]
    best = min(good, key=lambda a: a.objective) if good else None
    return best, attempts, cache


# ---- starts in parallel processes ----------------------------------------
# The layouts are registered before the pool forks, so a worker reaches them (and the CasADi Functions
# they hold) by key; a task is (layout key, label, x0, pareto, objective) and returns its Attempt.
_LAYOUTS: dict = {}


def register(key: str, layout: Layout) -> str:
    _LAYOUTS[key] = layout
    return key


def _one(task):
    key, label, x0, pareto, objective, max_refine, start = task
    t0, c0 = time.perf_counter(), time.process_time()
    _, att, _ = run_starts(_LAYOUTS[key], label, x_starts=[x0], pareto=pareto, objective=objective, stream=None,
                           max_refine=max_refine)
    a = att[0]
    a.start = start
    a.key = key
    a.cpu = time.process_time() - c0
    a.wall = time.perf_counter() - t0
    return a


def solve_all(tasks, workers: int, stream=sys.stderr):
    """Run ``tasks`` (see :func:`_one`) in ``workers`` forked processes (1: in this one); Attempts in order."""
    out = [None] * len(tasks)
    if workers <= 1 or len(tasks) <= 1:
        for i, t in enumerate(tasks):
            out[i] = _one(t)
            _report(out[i], t, stream)
        return out
    ctx = multiprocessing.get_context("fork")
    with ctx.Pool(min(workers, len(tasks))) as pool:
        for i, a in enumerate(pool.imap(_one, tasks)):
            out[i] = a
            _report(a, tasks[i], stream)
    return out


def _report(a, task, stream):
    if stream is not None:
        print(f"{task[1]}: {a.status} after {a.iterations} iterations, objective {a.objective:.5g}, "
              f"{'feasible' if a.feasible else 'NOT feasible (' + a.worst['name'] + ')'}, {a.wall:.1f} s",
              file=stream, flush=True)


def cpu_children() -> float:
    """CPU seconds of this process and its finished children."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system
