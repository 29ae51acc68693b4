"""What an adaptive (Slotine-Li) run says about its estimate, and what the path lets it learn.

The law (``<p>_adaptive``) is ``tau = Y(q, dq, v, dv) theta_hat - KD s`` with
``theta_hat' = -Gamma Y^T s``: its Lyapunov argument makes ``s`` (hence the
tracking error) go to zero whatever the path, but ``theta_hat`` goes to the
plant's theta only along the directions the path excites persistently.
:func:`excitation` measures those directions on the desired path: with
``s`` fast next to the adaptation (``s`` settles in D/KD, milliseconds),
``s ~ KD^-1 Y theta~`` and the estimate error obeys, on average,
``theta~' ~ -Gamma W theta~`` with ``W = mean(Y^T KD^-1 Y)`` over the path
(Y at v = dq_des, dv = ddq_des).  The eigenvalues of
``Gamma^1/2 W Gamma^1/2`` are then the rates [1/s] at which the estimate
error decays in its eigen-directions; a zero is a combination of base
parameters the path cannot teach, a small one a combination it teaches
slowly.
"""

from __future__ import annotations

import numpy as np

from .cloop import Run
from .scenario import Case, Scenario

#: Tenths of the horizon over which the rms error is tabulated.
WINDOWS = 10


def windowed_rms(t: np.ndarray, e: np.ndarray, horizon: float, windows: int = WINDOWS) -> list[list[float]]:
    """rms of ``e`` (n, m) over each of ``windows`` equal parts of [0, horizon]; an empty part gives None."""
    edges = np.linspace(0.0, horizon, windows + 1)
    out = []
    for j in range(windows):
        m = (t >= edges[j]) & ((t < edges[j + 1]) if j < windows - 1 else (t <= edges[j + 1]))
        out.append(np.sqrt(np.mean(e[m] ** 2, axis=0)).tolist() if m.any() else None)
    return out


def estimate_metrics(scenario: Scenario, case: Case, run: Run, theta_true, theta_names) -> dict:
    """The estimate's start, end and bound against the plant's base parameters ``theta_true``.

    All theta quantities are in the units of each base parameter; ``relative``
    ones are divided by ``|theta_true_i|``.
    """
    th = np.asarray(theta_true, float)
    est = run.theta_hat
    out = {"theta_names": list(theta_names), "theta_true": th.tolist(),
           "geometry": case.geometry or case.model,
           "rms_error_by_tenth": windowed_rms(run.t, run.error, scenario.horizon)}
    if est is None or len(est) == 0:
        return out
    first, last = est[0], est[-1]
    out.update({
        "theta_hat0": first.tolist(),
        "theta_hat_final": last.tolist(),
        "theta_error_initial": (first - th).tolist(),
        "theta_error_final": (last - th).tolist(),
        "relative_error_initial": ((first - th) / np.abs(th)).tolist(),
        "relative_error_final": ((last - th) / np.abs(th)).tolist(),
        "theta_hat_max_abs": np.max(np.abs(est), axis=0).tolist(),
    })
    return out


def path_period(scenario: Scenario) -> float | None:
    """The desired path's slowest period [s]: of its slowest sine or its slowest turning joint
    (2 pi / |rate|); None for a path with neither."""
    tr = scenario.trajectory
    omegas = [abs(w) for ws in tr.omega for w in ws if w] + [abs(r) for r in tr.rate if r]
    return 2.0 * np.pi / min(omegas) if omegas else None


def excitation(fb, scenario: Scenario, case: Case, n: int = 2001) -> dict:
    """How persistently the desired path excites each base parameter for this case's gains.

    Returns ``W`` (ntheta, ntheta), the per-parameter rates ``Gamma_i W_ii``
    [1/s], the eigen-rates of ``Gamma^1/2 W Gamma^1/2`` (ascending) with the
    base parameter that dominates each eigen-direction, and the parameters
    whose regressor column vanishes along the whole path.
    """
    g = case.gains
    p = case.p_geometry if case.p_geometry is not None else case.p_model
    t = np.linspace(0.0, scenario.horizon, n)
    q, dq, ddq = scenario.trajectory.evaluate(t)
    kd_inv = np.array([1.0 / k if k > 0 else 0.0 for k in g["KD"]])
    ntheta = fb.ntheta
    W = np.zeros((ntheta, ntheta))
    col = np.zeros(ntheta)
    for k in range(n):
        Y = np.asarray(fb.regressor(p, scenario.mode, q[k], dq[k], ddq[k])).reshape(scenario.nq, ntheta)
        W += Y.T @ (kd_inv[:, None] * Y)
        col = np.maximum(col, np.max(np.abs(Y), axis=0))
    W /= n
    gamma = np.asarray(g["Gamma"], float)
    root = np.sqrt(gamma)
    rates, vecs = np.linalg.eigh(root[:, None] * W * root[None, :])
    names = list(fb.theta_names)
    # Round-off leaves a vanishing column at ~1e-16 of the others.
    dead = [names[i] for i in range(ntheta) if col[i] <= 1e-12 * max(col.max(), 1e-300)]
    return {
        "points": n,
        "path_period": path_period(scenario),
        "W": W.tolist(),
        "diagonal_rates": (gamma * np.diag(W)).tolist(),
        "eigen_rates": np.clip(rates, 0.0, None).tolist(),
        "eigen_dominant": [names[int(np.argmax(np.abs(vecs[:, j])))] for j in range(ntheta)],
        "not_excited": dead,
    }
