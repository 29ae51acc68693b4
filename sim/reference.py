"""Slow pure-Python closed loop over :mod:`runtime.binding`, one library call at a time.

It exists only to check the C loop (``sim/csrc/hmsim.c``): same
discretisation (ZOH controller at dt, RK4 plant, or the law at every RK4
stage), written independently in numpy.  Use short horizons: it makes about
five ctypes calls per step.
"""

from __future__ import annotations

import numpy as np

from hmgen.runtime.binding import Library
from hmgen.runtime.errors import LibraryStatusError, SimulationFault
from .scenario import Case, Scenario


def control(fb: Library, scenario: Scenario, case: Case, t: float, x: np.ndarray) -> np.ndarray:
    qd, dqd, ddqd = scenario.trajectory.evaluate(t)
    g, n = case.gains, fb.nq
    if case.controller == "computed_torque":
        return fb.computed_torque(case.p_model, scenario.mode, g["Kp"], g["Kv"], x[:n], x[n:], qd, dqd, ddqd)
    return fb.sliding_mode(case.p_model, scenario.mode, g["P"], g["Ks"], g["phi"], x[:n], x[n:], qd, dqd, ddqd)


def simulate(fb: Library, scenario: Scenario, case: Case, nsteps: int | None = None):
    """Return ``(t, x, tau)`` for the first ``nsteps`` periods (default: the whole horizon)."""
    n = scenario.nsteps if nsteps is None else nsteps
    dt, m = scenario.dt, scenario.substeps
    h = dt / m
    cont = case.control == "continuous"
    x = scenario.initial_state()
    ts, xs, us = [], [], []

    nq = fb.nq

    def f(t, x, u):
        if cont:
            u = control(fb, scenario, case, t, x)
        return np.concatenate([x[nq:], fb.forward_dynamics(scenario.p_plant, scenario.mode, x[:nq], x[nq:], u)])

    for k in range(n + 1):
        tk = k * dt
        try:
            u = control(fb, scenario, case, tk, x)
        except LibraryStatusError as exc:
            raise SimulationFault(exc.status, str(exc), tk, k, x) from exc
        ts.append(tk)
        xs.append(x.copy())
        us.append(u)
        if k == n:
            break
        for j in range(m):
            t0 = tk + j * h
            try:
                k1 = f(t0, x, u)
                k2 = f(t0 + 0.5 * h, x + 0.5 * h * k1, u)
                k3 = f(t0 + 0.5 * h, x + 0.5 * h * k2, u)
                k4 = f(t0 + h, x + h * k3, u)
            except LibraryStatusError as exc:
                raise SimulationFault(exc.status, str(exc), t0, k, x) from exc
            x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return np.array(ts), np.array(xs), np.array(us)
