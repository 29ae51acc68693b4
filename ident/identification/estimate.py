"""Weighted least squares for the base parameters and joint friction.

Model, per sample and joint j:

    tau_j = (Y(q, dq, ddq) theta)_j + fv_j dq_j + fc_j tanh(dq_j / eps)

theta are the library's base parameters (``<p>_regressor``), fv viscous and
fc smooth-Coulomb coefficients of every independent (actuated) joint; eps is
the smoothing velocity, fixed, not estimated (the model is linear only for
fixed eps).

Weights: each joint's rows are divided by that joint's noise level, estimated
from the residuals of the previous pass (ordinary least squares first, then
:data:`WLS_PASSES` reweighted passes).  The covariance of the estimate is
``s^2 (A_w^T A_w)^-1`` with ``s^2`` the weighted residual variance per degree
of freedom.

Rank: the columns are scaled to unit norm first (so units do not decide), and
a direction whose singular value is below :data:`RANK_TOL` of the largest is
declared unidentifiable from these data.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass

import numpy as np

from hmgen.runtime.errors import HmgenError

#: Default smoothing velocity of the Coulomb model [rad/s].
COULOMB_EPS = 0.01
WLS_PASSES = 3
#: Relative singular value below which a direction counts as not excited.
RANK_TOL = 1e-6


class RankDeficientError(HmgenError, ValueError):
    """The data do not excite every parameter; no estimate is given."""

    def __init__(self, message, rank, ncols, combinations):
        super().__init__(message)
        self.rank, self.ncols, self.combinations = rank, ncols, combinations


class LoopError(HmgenError, ValueError):
    """The library refused a sample (loop cannot close, singular, ...)."""


@dataclass
class Estimate:
    names: list
    value: np.ndarray
    std: np.ndarray
    covariance: np.ndarray
    ntheta: int
    condition_number: float
    residual_rms: np.ndarray
    noise_sigma: np.ndarray
    samples_used: int
    predicted: np.ndarray
    measured: np.ndarray
    coulomb_eps: float


def friction_names(q_names) -> list[str]:
    return [f"fv_{n}" for n in q_names] + [f"fc_{n}" for n in q_names]


def _batch_regressor(lib):
    # The library's own batch call <p>_batch_regressor (generated/<p>_batch.h):
    # one call for every sample, vectorised across states, a status per state.
    # (the binding's own handle: ctypes keeps the function object, and its
    # argtypes, on it across calls)
    fn = getattr(lib.lib, f"{lib.prefix}_batch_regressor")
    fn.restype = ctypes.c_int
    fn.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_size_t] + [ctypes.c_void_p] * 5
    return fn


def regressor_rows(lib, p, mode, q, dq, ddq, eps: float = COULOMB_EPS, rows=None) -> np.ndarray:
    """Stacked (n, nq, ntheta + 2 nq) regressor with friction columns.

    ``rows`` maps sample k to the spreadsheet row named in errors.
    """
    n, nq = q.shape
    nt = lib.ntheta
    p = np.ascontiguousarray(p, dtype=np.float64)
    q, dq, ddq = (np.ascontiguousarray(a, dtype=np.float64) for a in (q, dq, ddq))
    raw = np.zeros((n, nt, nq))  # per row: Y in the library's column-major order
    status = np.zeros(n, dtype=np.intc)
    st = _batch_regressor(lib)(p.ctypes.data, int(mode), n, q.ctypes.data, dq.ctypes.data, ddq.ctypes.data,
                               raw.ctypes.data, status.ctypes.data)
    if st != 0:
        bad = np.flatnonzero(status != 0)
        if bad.size == 0:   # refused as a whole: the parameters or the mode
            raise LoopError(f"{lib.status_message(st)} (assembly mode {int(mode):+d}; check the geometry file)")
        k = int(bad[0])
        where = f"row {rows[k]}" if rows is not None else f"sample {k}"
        more = f" (and {bad.size - 1} more samples)" if bad.size > 1 else ""
        raise LoopError(f"{where}: q = {np.array2string(q[k], precision=6)}: {lib.status_message(int(status[k]))}"
                        f"{more} (assembly mode {int(mode):+d}; check the geometry file's lengths and the mode)")
    out = np.zeros((n, nq, nt + 2 * nq))
    out[:, :, :nt] = raw.transpose(0, 2, 1)
    for j in range(nq):
        out[:, j, nt + j] = dq[:, j]
        out[:, j, nt + nq + j] = np.tanh(dq[:, j] / eps)
    return out


def _combination(v, names, tol=1e-3) -> str:
    v = v / np.max(np.abs(v))
    terms = [f"{c:+.3g} {n}" for c, n in zip(v, names) if abs(c) > tol]
    return " ".join(terms)


def solve(Y: np.ndarray, tau: np.ndarray, names, ntheta: int) -> Estimate:
    """Weighted least squares on stacked Y (n, nq, ncols) and tau (n, nq)."""
    n, nq, ncols = Y.shape
    if n * nq <= ncols:
        raise RankDeficientError(f"{n * nq} equations for {ncols} unknowns", 0, ncols, [])
    A = Y.reshape(n * nq, ncols)
    b = tau.reshape(n * nq)
    scale = np.linalg.norm(A, axis=0)
    dead = scale == 0.0
    scale[dead] = 1.0
    sv_u, sv, vt = np.linalg.svd(A / scale, full_matrices=False)
    small = (sv < RANK_TOL * sv[0]) | np.zeros_like(sv, dtype=bool)
    if small.any():
        null = vt[small]
        combos = [_combination(v / scale, names) for v in null]
        rank = int(np.sum(~small))
        raise RankDeficientError(
            f"the data excite only {rank} of {ncols} parameter directions (rank {rank}); "
            f"not identifiable from these data: " + "; ".join(f"[{c}]" for c in combos)
            + " - excite the joints more (see python -m hmgen.ident.excite), no estimate given",
            rank, ncols, combos)
    sigma = np.ones(nq)
    for _ in range(1 + WLS_PASSES):
        w = np.repeat(1.0 / sigma[None, :], n, axis=0).reshape(n * nq)
        Aw, bw = A * w[:, None] / scale, b * w
        beta, *_ = np.linalg.lstsq(Aw, bw, rcond=None)
        x = beta / scale
        r = (b - A @ x).reshape(n, nq)
        sigma = np.sqrt(np.sum(r ** 2, axis=0) / (n - ncols / nq))
    rw = bw - Aw @ beta
    s2 = float(rw @ rw) / (n * nq - ncols)
    cov_beta = s2 * np.linalg.inv(Aw.T @ Aw)
    cov = cov_beta / np.outer(scale, scale)
    cond = float(np.linalg.cond(Aw))
    return Estimate(names=list(names), value=x, std=np.sqrt(np.diag(cov)), covariance=cov, ntheta=ntheta,
                    condition_number=cond, residual_rms=np.sqrt(np.mean(r ** 2, axis=0)), noise_sigma=sigma,
                    samples_used=n, predicted=(A @ x).reshape(n, nq), measured=tau, coulomb_eps=0.0)
