"""d_m, d_M for property (a), and the grid the other property checks scan.

The mass-matrix eigenvalue bounds have one definition in the project,
:func:`verify.inertia_bounds.inertia_bounds` (a uniform grid of the
independent angles, both modes, assembled non-singular states only); the
cross-check hands it the derived model's D and reports its sampling
sentence.  Properties (c) and (d) keep their own, coarser cell-centred grid
(:func:`grid_states`): each point costs a full model evaluation there.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from hmgen.verify.inertia_bounds import inertia_bounds

MODES = (1, -1)


class NotAssembled(ValueError):
    """The loop does not close at this configuration, or it is singular (|sin(q4 - q3)| below the meta's tol)."""


def mass_matrix_of(ctx, p):
    """``mass_matrix(mode, q) -> D`` of the derived model at parameters ``p``; raises :class:`NotAssembled`."""
    D_fn = ctx.lambdify_model("mass matrix", lambda m: m.physical(m.dynamics.mass_matrix))
    rest = [0.0] * 6   # dq1..dq4, ddq1, ddq2: D depends on the configuration only

    def mass_matrix(mode, q):
        q3, q4, w2 = ctx.solve_loop(p, mode, (float(q[0]), float(q[1])))
        if not w2 > 0:
            raise NotAssembled(f"the loop does not close at mode {mode}, q = {tuple(q)}")
        if abs(math.sin(q4 - q3)) < ctx.meta.singularity_tol:
            raise NotAssembled(f"singular at mode {mode}, q = {tuple(q)}")
        return np.array(D_fn(*p, float(q[0]), float(q[1]), q3, q4, *rest), dtype=float)
    return mass_matrix


def table_bounds(ctx, label: str) -> dict:
    """The project's d_m, d_M of a table (``verify.inertia_bounds``), on this context's inertia grid."""
    return inertia_bounds(mass_matrix_of(ctx, ctx.tables[label]), len(ctx.model.q_ind), grid=ctx.sizes.inertia_grid,
                          skip=(NotAssembled,))


# ------------------------------------------------------------ the grid of properties (c), (d)
def grid_points(n: int) -> list:
    """``n`` cell-centred angles over one turn: q = -pi + 2 pi (k + 1/2) / n, k = 0..n-1 (never +-pi)."""
    return [-math.pi + 2 * math.pi * (k + 0.5) / n for k in range(n)]


def grid_configurations(nq: int, n: int):
    """Every (mode, q) of the grid: both assembly modes, the first angle outermost."""
    for mode in MODES:
        for q in itertools.product(grid_points(n), repeat=nq):
            yield mode, q


def configuration(ctx, p, mode, q):
    """The state at rest at (p, mode, q), or None if the loop does not close or is singular there."""
    q3, q4, w2 = ctx.solve_loop(p, mode, q)
    if not (w2 > 0 and abs(math.sin(q4 - q3)) >= ctx.meta.singularity_tol):
        return None
    return ctx.state(p, mode, q)


def grid_states(ctx, label: str) -> list:
    """The assembled, non-singular states of table ``label`` on the cell-centred grid (``Sizes.grid``)."""
    p = ctx.tables[label]
    out = (configuration(ctx, p, mode, q) for mode, q in grid_configurations(len(ctx.model.q_ind), ctx.sizes.grid))
    return [s for s in out if s is not None]


def grid_words(ctx) -> str:
    """How :func:`grid_states` samples, in words."""
    n = ctx.sizes.grid
    return (f"the cell-centred {n} x {n} grid q_i = -pi + 2 pi (k + 1/2)/{n}, k = 0..{n - 1}, both assembly "
            f"modes, every point where the loop closes and |sin(q4 - q3)| >= {ctx.meta.singularity_tol:g}")
