"""Where on the (q1, q2) torus a five-bar geometry works (pure numpy).

The loop closes at (q1, q2) iff the distance between the crank tips,

    r = |P1 P2|,  P1 = L1 (cos q1, sin q1),  P2 = (L5 + L2 cos q2, L2 sin q2),

satisfies |L3 - L4| < r < L3 + L4.  Links 3 and 4 then meet at P3 with the
angle gamma between them given by the law of cosines, and

    |sin(q4 - q3)| = sin(gamma) = sqrt(1 - c^2),  c = (L3^2 + L4^2 - r^2) / (2 L3 L4),

the same on both assembly branches.  It goes to 0 exactly on the assembly
boundary, so the library's FIVEBAR_ERR_SINGULAR band lies just inside every
boundary of a non-assembling region.  sin(gamma) is unimodal in r, so its
minimum over the torus is at r_min or r_max, both in closed form.

This module needs only the geometry and ``singularity_tol`` from
``generated/fivebar_meta.json``; it never calls the C library.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import InvalidParametersError

META = Path(__file__).resolve().parent.parent / "generated" / "fivebar_meta.json"
#: Grid points per angle (the torus grid is n x n, spacing 2 pi / n).
DEFAULT_N = 180


def singularity_tol(meta_path: Path | str = META) -> float:
    """FIVEBAR_SINGULARITY_TOL, read from the generated metadata."""
    import json

    with open(meta_path, encoding="utf-8") as fh:
        return float(json.load(fh)["singularity_tol"])


def _lengths(p) -> tuple[float, float, float, float, float]:
    p = np.asarray(p, dtype=float)
    if p.shape != (18,):
        raise InvalidParametersError(f"workspace: p must have shape (18,), got {p.shape}")
    L = p[:5]
    for i, x in enumerate(L, start=1):
        if not (math.isfinite(x) and x > 0.0):
            raise InvalidParametersError(f"workspace: L{i}: non-positive or non-finite length {x!r} m")
    return tuple(float(x) for x in L)  # type: ignore[return-value]


def crank_distance_range(p) -> tuple[float, float]:
    """(r_min, r_max) [m] of |P1P2| over the whole torus (closed form)."""
    L1, L2, _, _, L5 = _lengths(p)
    r_max = L5 + L1 + L2
    r_min = max(0.0, L5 - L1 - L2, L1 - L5 - L2, L2 - L5 - L1)
    return r_min, r_max


def sin_gamma(L3: float, L4: float, r):
    """|sin(q4 - q3)| for crank distance r (0 where the loop cannot close)."""
    r = np.asarray(r, dtype=float)
    c = (L3 * L3 + L4 * L4 - r * r) / (2.0 * L3 * L4)
    return np.sqrt(np.clip(1.0 - c * c, 0.0, None))


def assembles_everywhere(p) -> bool:
    """True iff the loop closes at every (q1, q2) (strict inequalities).

    Closed form: |L3 - L4| < r_min and r_max < L3 + L4.  A geometry can
    assemble everywhere and still come within the singularity threshold;
    :func:`workspace_warnings` reports that separately.
    """
    _, _, L3, L4, _ = _lengths(p)
    r_min, r_max = crank_distance_range(p)
    return abs(L3 - L4) < r_min and r_max < L3 + L4


@dataclass(frozen=True)
class Workspace:
    """Grid analysis of one geometry.

    Attributes
    ----------
    q1, q2 : ndarray, shape (n,)
        Grid angles [rad], in [-pi, pi).
    r : ndarray, shape (n, n)
        |P1P2| [m], indexed [i1, i2].
    too_far : ndarray of bool, shape (n, n)
        r >= L3 + L4: links 3 and 4 cannot reach each other.
    too_close : ndarray of bool, shape (n, n)
        r <= |L3 - L4|: the shorter coupler cannot reach around.
    sin34 : ndarray, shape (n, n)
        |sin(q4 - q3)| (0 where the loop does not close).
    tol : float
        The library's singularity threshold.
    """

    q1: np.ndarray
    q2: np.ndarray
    r: np.ndarray
    too_far: np.ndarray
    too_close: np.ndarray
    sin34: np.ndarray
    tol: float

    @property
    def assembled(self) -> np.ndarray:
        return ~(self.too_far | self.too_close)

    @property
    def singular(self) -> np.ndarray:
        """Assembled grid points within the library's threshold."""
        return self.assembled & (self.sin34 < self.tol)


def analyse(p, n: int = DEFAULT_N, tol: float | None = None) -> Workspace:
    """Evaluate the geometry on an n x n grid of the (q1, q2) torus."""
    L1, L2, L3, L4, L5 = _lengths(p)
    tol = singularity_tol() if tol is None else float(tol)
    q = -np.pi + 2.0 * np.pi * np.arange(n) / n
    c1, s1 = np.cos(q)[:, None], np.sin(q)[:, None]
    c2, s2 = np.cos(q)[None, :], np.sin(q)[None, :]
    r = np.hypot(L1 * c1 - L5 - L2 * c2, L1 * s1 - L2 * s2)
    too_far = r >= L3 + L4
    too_close = r <= abs(L3 - L4)
    s = np.where(too_far | too_close, 0.0, sin_gamma(L3, L4, r))
    return Workspace(q.copy(), q.copy(), r, too_far, too_close, s, tol)


def _components(mask: np.ndarray) -> list[np.ndarray]:
    """Connected components (4-neighbour, periodic in both axes) as index arrays (k, 2)."""
    n1, n2 = mask.shape
    label = np.full(mask.shape, -1, dtype=int)
    comps = []
    for start in zip(*np.nonzero(mask)):
        if label[start] >= 0:
            continue
        k = len(comps)
        stack, members = [start], []
        label[start] = k
        while stack:
            i, j = stack.pop()
            members.append((i, j))
            for a, b in ((i + 1) % n1, j), ((i - 1) % n1, j), (i, (j + 1) % n2), (i, (j - 1) % n2):
                if mask[a, b] and label[a, b] < 0:
                    label[a, b] = k
                    stack.append((a, b))
        comps.append(np.array(members))
    return comps


def _circular_range(idx: np.ndarray, grid: np.ndarray) -> tuple[float, float, bool]:
    """(lo, hi, full) [rad] of the smallest arc covering the grid indices.

    hi may exceed pi when the arc wraps through +-pi; full is True when every
    grid angle is covered.
    """
    n = grid.size
    occ = np.zeros(n, dtype=bool)
    occ[np.unique(idx)] = True
    if occ.all():
        return -math.pi, math.pi, True
    # the arc starts just after the longest run of unoccupied indices
    free = ~occ
    best_len, best_end, run = 0, 0, 0
    for k in range(2 * n):
        if free[k % n]:
            run += 1
            if run > best_len:
                best_len, best_end = run, k % n
        else:
            run = 0
    start = (best_end + 1) % n
    width = n - best_len
    step = 2 * math.pi / n
    lo = float(grid[start]) - 0.5 * step
    return lo, lo + width * step, False


def _fmt_range(name: str, lo: float, hi: float, full: bool) -> str:
    if full:
        return f"all {name}"
    return f"{name} in [{lo:.3f}, {hi:.3f}] rad" + (" (through +-pi)" if hi > math.pi else "")


def workspace_warnings(p, n: int = DEFAULT_N, tol: float | None = None) -> list[str]:
    """Human-readable warnings on where the geometry fails.

    Parameters
    ----------
    p : array_like, shape (18,)
        Parameters in the library's order (only L1..L5 are used) [m].
    n : int
        Grid points per angle (resolution 2 pi / n rad).
    tol : float, optional
        Singularity threshold on |sin(q4 - q3)|; default
        ``singularity_tol`` from ``generated/fivebar_meta.json``.

    Returns
    -------
    list of str
        Empty when the loop closes everywhere and stays clear of the
        threshold.  Otherwise one warning per region of the torus where the
        loop cannot close (with its q1, q2 ranges and share of the torus; the
        library returns FIVEBAR_ERR_NOT_ASSEMBLED there and
        FIVEBAR_ERR_SINGULAR along its edge), and one if the geometry comes
        within the singularity threshold.

    Raises
    ------
    InvalidParametersError
        If a length is non-positive or non-finite.
    """
    L1, L2, L3, L4, L5 = _lengths(p)
    ws = analyse(p, n, tol)
    r_min, r_max = crank_distance_range(p)
    out: list[str] = []
    for mask, why in ((ws.too_far, f"|P1P2| >= L3 + L4 = {L3 + L4:.6g} m: links 3 and 4 cannot reach each other"),
                      (ws.too_close, f"|P1P2| <= |L3 - L4| = {abs(L3 - L4):.6g} m: "
                                     "the shorter coupler cannot reach around")):
        for comp in _components(mask):
            a = _fmt_range("q1", *_circular_range(comp[:, 0], ws.q1))
            b = _fmt_range("q2", *_circular_range(comp[:, 1], ws.q2))
            share = 100.0 * len(comp) / mask.size
            out.append(f"the loop cannot close for {a}, {b} ({share:.1f}% of the torus; {why}); the library "
                       f"returns NOT_ASSEMBLED there and SINGULAR (|sin(q4 - q3)| < {ws.tol:g}, links 3 and 4 "
                       "aligned) along the edge of this region")
    s_min = float(min(sin_gamma(L3, L4, r_min), sin_gamma(L3, L4, r_max)))
    if not out and s_min < ws.tol:
        i1, i2 = np.unravel_index(np.argmin(np.where(ws.assembled, ws.sin34, np.inf)), ws.sin34.shape)
        out.append(f"links 3 and 4 come within the singularity threshold (min |sin(q4 - q3)| = {s_min:.3g} < "
                   f"{ws.tol:g}) near q1 = {ws.q1[i1]:.3f} rad, q2 = {ws.q2[i2]:.3f} rad; the library returns "
                   "SINGULAR there")
    return out
