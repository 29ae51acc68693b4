"""Consistent states of the closed chain, and the shared approx-assert.

Only states where the loop closes are ever sampled: pick (q1, q2), reject it
unless |P1P2| lies strictly inside (|L3 - L4|, L3 + L4) and the links 3, 4 are
at least ``min_sin`` away from alignment, then solve the loop.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import numeric as R

# |sin(q3 - q4)| below which a state counts as near-singular.  The dependent
# velocities scale like 1/sin, D like 1/sin^2 and C, Ddot like 1/sin^3, so at
# 0.05 the forward-error amplification of any double-precision evaluation is
# at most 0.05^-3 = 8e3 (see TOLERANCE_REL).
MIN_SIN = 0.05

# Normwise relative tolerance of every C-vs-reference comparison.  Both sides
# evaluate in double precision: the reference is accurate to a few ulp times
# the amplification (<= 8e3 above), the C likewise; with some 100 operations
# on the longest path that is <= 100 * 8e3 * 1.1e-16 ~ 1e-10.  We allow 1e-9.
# A wrong sign or constant changes an output by O(1e-3 .. 1) relative, so the
# gate keeps six or more orders of margin in sensitivity.
TOLERANCE_REL = 1e-9


@dataclass
class Sample:
    p: np.ndarray
    mode: int
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    tau: np.ndarray
    sin34: float
    label: str


def parameter_sets(rng: np.random.Generator, n_random: int = 4, n_boundary: int = 2):
    """[(label, p)]: Table 1, Table 2, random sets, random sets whose loop
    does not close everywhere on the torus."""
    sets = [("table1", R.TABLE1.copy()), ("table2", R.TABLE2.copy())]
    sets += [(f"random{i}", R.random_parameters(rng)) for i in range(n_random)]
    sets += [(f"boundary{i}", R.random_parameters(rng, reachable_boundary=True)) for i in range(n_boundary)]
    return sets


def sample_q(rng, p, mode, min_sin=MIN_SIN, q1_range=2 * np.pi, q2_range=np.pi):
    """(q, sin34): q1 over two full turns, |q2| <= pi, assembled, not near-singular."""
    for _ in range(10000):
        q = np.array([rng.uniform(-q1_range, q1_range), rng.uniform(-q2_range, q2_range)])
        if not R.assembles(p, *q):
            continue
        s = R.singularity_measure(p, mode, *q)
        if s >= min_sin:
            return q, s
    raise RuntimeError("no consistent state found")


def sample_states(rng, p, n, label="", min_sin=MIN_SIN, vel=8.0, acc=40.0):
    """n consistent samples per assembly mode (2n in total).

    Velocities up to ``vel`` rad/s (the CV motor and servo run at a few rad/s),
    accelerations and torques drawn at matching scales.
    """
    out = []
    for mode in (1, -1):
        for _ in range(n):
            q, s = sample_q(rng, p, mode, min_sin)
            out.append(Sample(p, mode, q, rng.uniform(-vel, vel, 2), rng.uniform(-acc, acc, 2),
                              rng.uniform(-2.0, 2.0, 2), s, label))
    return out


def closure_residual_of(p, q, q34):
    """Max |loop-closure residual| [m] at (q, q34)."""
    return float(np.max(np.abs(R.closure_residual(p, q[0], q[1], q34[0], q34[1]))))


def wrap(a):
    """Angle difference mapped to (-pi, pi]."""
    return np.arctan2(np.sin(a), np.cos(a))


def rel_error(actual, expected, scale):
    """Normwise (max-abs) error of ``actual`` divided by ``scale`` (> 0)."""
    a, e = np.asarray(actual, float), np.asarray(expected, float)
    return float(np.max(np.abs(a - e))) / float(scale)


def assert_approx(actual, expected, rtol=TOLERANCE_REL, scale=None, what="", atol=0.0):
    """Assert max|actual - expected| <= atol + rtol * scale.

    ``scale`` defaults to max|expected|.  On failure the message prints both
    arrays, their difference and the achieved relative error.
    """
    a, e = np.asarray(actual, float), np.asarray(expected, float)
    if a.shape != e.shape:
        raise AssertionError(f"{what}: shape {a.shape} != {e.shape}")
    if scale is None:
        scale = float(np.max(np.abs(e))) if e.size else 0.0
    err = float(np.max(np.abs(a - e))) if a.size else 0.0
    bound = atol + rtol * scale
    if not (np.all(np.isfinite(a)) and err <= bound):
        with np.printoptions(precision=17, linewidth=120):
            raise AssertionError(
                f"{what}: max|actual - expected| = {err:.3e} > {bound:.3e} "
                f"(rtol={rtol:g}, scale={scale:.3e}, atol={atol:g}, rel={err / scale if scale else float('inf'):.3e})\n"
                f"actual   = {a!r}\nexpected = {e!r}\ndiff     = {a - e!r}")
