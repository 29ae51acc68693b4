"""Central finite differences of the reduced Lagrangian, with the loop re-solved at every point.

The Lagrangian items ((1), (4), (A1)) are judged against these rather than
against the model's own derivatives, so they do not check the model with
itself.
"""

from __future__ import annotations

import numpy as np

FD_H = 1e-5   # step in q [rad] and in t [s]; the error O(h^2) stays below verdict.TOL_FD


def reduced(ctx, p, mode, q, dq):
    """(D, P) at q (loop re-solved): the reduced Lagrangian's ingredients."""
    st = ctx.state(p, mode, q, dq)
    return st.t["D"], float(st.t["P"][0, 0])


def lagrangian(ctx, p, mode, q, dq):
    D, Pot = reduced(ctx, p, mode, q, dq)
    dq = np.asarray(dq)
    return 0.5 * dq @ D @ dq - Pot


def dL_dq(ctx, st):
    """dL/dq_k at fixed dq12."""
    out = []
    for k in range(2):
        h = np.zeros(2)
        h[k] = FD_H
        qp, qm = np.array(st.q) + h, np.array(st.q) - h
        out.append((lagrangian(ctx, st.p, st.mode, qp, st.dq) - lagrangian(ctx, st.p, st.mode, qm, st.dq))
                   / (2 * FD_H))
    return np.array(out)


def path(st, t):
    """q(t) = q + dq t + ddq t^2/2 and its rate."""
    q = np.array(st.q) + np.array(st.dq) * t + 0.5 * np.array(st.ddq) * t * t
    dq = np.array(st.dq) + np.array(st.ddq) * t
    return q, dq


def ddt_dL_ddq(ctx, st):
    """d/dt (dL/dqdot) = d/dt (D qdot) along :func:`path`."""
    vals = []
    for t in (FD_H, -FD_H):
        q, dq = path(st, t)
        D, _ = reduced(ctx, st.p, st.mode, q, dq)
        vals.append(D @ dq)
    return (vals[0] - vals[1]) / (2 * FD_H)


def dH_dt(ctx, st):
    """d/dt (K + P) along :func:`path`."""
    vals = []
    for t in (FD_H, -FD_H):
        q, dq = path(st, t)
        D, Pot = reduced(ctx, st.p, st.mode, q, dq)
        vals.append(0.5 * dq @ D @ dq + Pot)
    return (vals[0] - vals[1]) / (2 * FD_H)


def dK_dq(ctx, st):
    """Partial of the reduced kinetic energy K(q12, qdot12) in q_k."""
    out = []
    dq = np.array(st.dq)
    for k in range(2):
        h = np.zeros(2)
        h[k] = FD_H
        Kp = 0.5 * dq @ reduced(ctx, st.p, st.mode, np.array(st.q) + h, st.dq)[0] @ dq
        Km = 0.5 * dq @ reduced(ctx, st.p, st.mode, np.array(st.q) - h, st.dq)[0] @ dq
        out.append((Kp - Km) / (2 * FD_H))
    return np.array(out)


def dK_dq_model(st):
    """The same partial from the model: 1/2 qdot^T (dD/dq_k) qdot."""
    dq = np.array(st.dq)
    return np.array([0.5 * dq @ st.t["dD1"] @ dq, 0.5 * dq @ st.t["dD2"] @ dq])
