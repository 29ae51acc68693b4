"""The one definition of the mass-matrix eigenvalue bounds d_m, d_M.

d_m I <= D(q) <= d_M I is the property the controllers' proofs assume.  The
numbers depend on how q is sampled, so every consumer (the gate, the paper
cross-check, the README) takes them from :func:`inertia_bounds`, whose
result says in one sentence how it sampled.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

DEFAULT_GRID = 72


def inertia_bounds(mass_matrix, nq: int, grid: int = DEFAULT_GRID, skip: tuple = (), modes=(1, -1)) -> dict:
    """Extreme eigenvalues of D over a uniform grid of the independent angles.

    Parameters
    ----------
    mass_matrix : callable
        ``mass_matrix(mode, q) -> D`` with q of shape (nq,) [rad] and D of
        shape (nq, nq) [kg m^2 for angles]; it raises one of ``skip`` where
        the loop does not close or the configuration is singular.
    nq : int
        Number of independent coordinates (all angles).
    grid : int
        Points per angle on [-pi, pi) (endpoint excluded: the angles are periodic).
    skip : tuple of exception classes
        Raised by ``mass_matrix`` for states outside the assembled,
        non-singular set; those states are left out and counted.

    Returns
    -------
    dict with d_m, d_M [kg m^2], the states used (n_states), the grid
    states tried (n_grid), where each extreme occurs (at_d_m, at_d_M as
    (mode, q)), and ``sampling``, one sentence saying how it sampled.
    """
    axis = np.linspace(-math.pi, math.pi, grid, endpoint=False)
    lo, hi, at_lo, at_hi, used, tried = math.inf, -math.inf, None, None, 0, 0
    for mode in modes:
        for q in itertools.product(axis, repeat=nq):
            tried += 1
            try:
                D = np.asarray(mass_matrix(mode, np.array(q)), float).reshape(nq, nq)
            except skip:
                continue
            used += 1
            ev = np.linalg.eigvalsh(0.5 * (D + D.T))
            if ev[0] < lo:
                lo, at_lo = float(ev[0]), (mode, tuple(float(x) for x in q))
            if ev[-1] > hi:
                hi, at_hi = float(ev[-1]), (mode, tuple(float(x) for x in q))
    if not used:
        raise ValueError(f"no assembled, non-singular state on the {grid}^{nq} grid")
    sampling = (f"eigenvalues of D on a uniform {grid}^{nq} grid of the independent angles over [-pi, pi), "
                f"modes {', '.join(f'{m:+d}' for m in modes)}, assembled non-singular states only "
                f"({used} of {tried})")
    return {"d_m": lo, "d_M": hi, "n_states": used, "n_grid": tried, "at_d_m": at_lo, "at_d_M": at_hi,
            "sampling": sampling}
