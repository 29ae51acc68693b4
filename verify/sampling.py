"""Consistent states of the closed chain, and the gate's tolerance.

Only states where the loop closes are ever sampled: draw the independent
coordinates, reject them unless every dyad of the reference assembles and
is at least ``min_measure`` away from its singularity, then solve the loop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .reference import RANK_GAP, NotAssembled, Reference, Singular

# Smallest dyad measure (|sin| between RRR arms, |cos| between an RRP link and
# its slider line) of a sampled state.  Dependent velocities scale like
# 1/measure, D like 1/measure^2 and C, Ddot like 1/measure^3, so at 0.05 the
# forward-error amplification of any double evaluation is <= 0.05^-3 = 8e3.
MIN_MEASURE = 0.05

# Normwise relative tolerance of every C-vs-reference comparison.  Both sides
# evaluate in double: each is accurate to a few ulp times the amplification
# (<= 8e3 above); with ~100 operations on the longest path that is
# <= 100 * 8e3 * 1.1e-16 ~ 1e-10.  We allow 1e-9.  A wrong sign or constant
# changes an output by O(1e-3 .. 1) relative: six orders of margin.
TOLERANCE_REL = 1e-9


@dataclass
class Sample:
    p: np.ndarray
    mode: int
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    tau: np.ndarray
    measure: float
    label: str


def coordinate_ranges(ref: Reference, p) -> list[float]:
    """Half-width of the sampling interval of each independent coordinate:
    two full turns for an angle, the mechanism's length scale for a slider."""
    M = ref.machine(p)
    kinds = {b.coordinate: b.kind for b in M.bodies}
    return [2 * math.pi if kinds[i] == "link" else M.length_scale for i in range(M.nq)]


def sample_q(ref: Reference, rng, p, mode, min_measure=MIN_MEASURE, tries=20000):
    """(q, measure): assembled, not near-singular."""
    half = np.array(coordinate_ranges(ref, p))
    for _ in range(tries):
        q = rng.uniform(-half, half)
        try:
            s = ref.singularity_measure(p, mode, q)
        except (NotAssembled, Singular):
            continue
        if s >= min_measure:
            return q, s
    raise RuntimeError(f"no consistent state with measure >= {min_measure} in {tries} draws (mode {mode:+d})")


def sample_states(ref: Reference, rng, p, n, label="", min_measure=MIN_MEASURE, vel=8.0, acc=40.0, torque=2.0):
    """n consistent samples per assembly mode (2n in total for one dyad,
    n 2^k for k independently chosen dyads).

    Velocities up to ``vel`` (rad/s or m/s), accelerations and torques drawn
    at matching scales.
    """
    nq = ref.nq
    out = []
    for mode in ref.mode_values:
        for _ in range(n):
            q, s = sample_q(ref, rng, p, mode, min_measure)
            out.append(Sample(np.asarray(p, float), mode, q, rng.uniform(-vel, vel, nq), rng.uniform(-acc, acc, nq),
                              rng.uniform(-torque, torque, nq), s, label))
    return out


def wrap(a):
    """Angle difference mapped to (-pi, pi]."""
    return np.arctan2(np.sin(a), np.cos(a))


def base_parameter_count(ref: Reference, p, rng, nstates=30, min_measure=0.2):
    """Numerical rank of the column-normalised standard regressor stacked
    over random consistent states, and its scaled singular values."""
    rows = [ref.standard_regressor(s.p, s.mode, s.q, s.dq, s.ddq)
            for s in sample_states(ref, rng, p, (nstates + 1) // 2, "rank", min_measure=min_measure)]
    Y = np.vstack(rows)
    n = np.linalg.norm(Y, axis=0)
    # Zero columns (a mass on a fixed pivot, a slider's MX) stay zero.
    Y = Y / np.where(n > 0, n, 1.0)
    s = np.linalg.svd(Y, compute_uv=False)
    s = s / s[0]
    return int(np.sum(s > RANK_GAP)), s
