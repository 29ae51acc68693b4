"""The grid of configurations the property checks scan, and the mass-matrix eigenvalue bounds d_m, d_M.

:func:`inertia_bounds` is the one definition of d_m and d_M in the
cross-check.  It has the signature of the project's shared
``verify.inertia_bounds.inertia_bounds`` (being written); when that lands,
import it here instead and delete this one (see :func:`inertia_bounds`).
"""

from __future__ import annotations

import itertools
import math

import numpy as np

MODES = (1, -1)


def grid_points(n: int) -> list:
    """``n`` cell-centred angles over one turn: q = -pi + 2 pi (k + 1/2) / n, k = 0..n-1 (never +-pi)."""
    return [-math.pi + 2 * math.pi * (k + 0.5) / n for k in range(n)]


def grid_configurations(nq: int, n: int):
    """Every (mode, q) of the grid: both assembly modes, the first angle outermost."""
    for mode in MODES:
        for q in itertools.product(grid_points(n), repeat=nq):
            yield mode, q


def inertia_bounds(mass_matrix, nq: int, grid: int = 24) -> dict:
    """Smallest and largest eigenvalue of the mass matrix over the grid.

    Sampling: the cell-centred grid of :func:`grid_points` with ``grid`` points per
    independent angle (``grid**nq`` configurations per mode), both assembly modes;
    ``mass_matrix(q, mode)`` returns None where the loop does not close or the
    configuration is singular, and those points are skipped.

    Parameters
    ----------
    mass_matrix : callable
        ``(q tuple of nq angles [rad], mode) -> (nq, nq) array [kg m^2] or None``.
    nq : int
        Number of independent angles.
    grid : int

    Returns
    -------
    dict
        ``d_m``, ``d_M`` [kg m^2] and ``states``, the number of configurations used.
    """
    lo, hi, n = math.inf, -math.inf, 0
    for mode, q in grid_configurations(nq, grid):
        D = mass_matrix(q, mode)
        if D is None:
            continue
        ev = np.linalg.eigvalsh(np.asarray(D, dtype=float))
        lo, hi, n = min(lo, float(ev[0])), max(hi, float(ev[-1])), n + 1
    return {"d_m": lo, "d_M": hi, "states": n}


def configuration(ctx, p, mode, q):
    """The state at rest at (p, mode, q), or None if the loop does not close or is singular there (memoised)."""
    def build():
        q3, q4, w2 = ctx.solve_loop(p, mode, q)
        if not (w2 > 0 and abs(math.sin(q4 - q3)) >= ctx.meta.singularity_tol):
            return None
        return ctx.state(p, mode, q, label="")
    return ctx.memo(("configuration", tuple(p), mode, tuple(q)), build)


def grid_states(ctx, label: str) -> list:
    """The assembled, non-singular grid states of parameter set ``label`` (a table)."""
    p = ctx.tables[label]
    out = (configuration(ctx, p, mode, q) for mode, q in grid_configurations(len(ctx.model.q_ind), ctx.sizes.grid))
    return [s for s in out if s is not None]


def table_bounds(ctx, label: str) -> dict:
    """d_m, d_M of a table on this context's grid."""
    p = ctx.tables[label]

    def mass_matrix(q, mode):
        s = configuration(ctx, p, mode, q)
        return None if s is None else s.t["D"]
    return inertia_bounds(mass_matrix, len(ctx.model.q_ind), grid=ctx.sizes.grid)
