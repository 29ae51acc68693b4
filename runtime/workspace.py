"""Where on the torus of its independent angles a geometry works, for any mechanism.

The check samples the independent coordinates on a regular grid and asks
the library itself, through ``<p>_dependent_angles``, whether the loop closes
at each point (``NOT_ASSEMBLED`` / ``SINGULAR`` / OK).  Where it does, the
singularity measure - |det J_dep| over the product of its column norms, the
quantity the library compares with ``singularity_tol`` - is computed from
the dependent coordinates and meta.json's geometry (:mod:`runtime.geometry`).

Warnings (:func:`workspace_warnings`), one line each:

* every connected region of the torus where the loop cannot close, with its
  coordinate ranges and share of the torus;
* if the loop closes everywhere but the measure comes below
  :data:`WARN_MARGIN` somewhere.  The library refuses a configuration only
  below ``singularity_tol`` (1e-4), but long before that the dependent
  velocities grow like 1/measure and the round-off of the closed form like
  eps/measure^2: at 0.1 (links 6 deg from aligned) the velocity gain is
  already 10 and a controller's torques follow.  The shipped parameter files
  stay above 0.22.  0.1 is a warning, not a rule; pass ``margin`` to change
  it.

The grid has :data:`GRID_POINTS` points in all (128 x 128 for two
coordinates, spacing 2 pi / 128 = 0.049 rad; 16384 for one), so a region or
a dip of the measure narrower than one spacing can be missed.

Only angles are sampled: an independent displacement has no natural range,
and a mechanism with one is not checked (:func:`workspace_warnings` says so
in its one warning).
"""

from __future__ import annotations

import ctypes
import math
from dataclasses import dataclass

import numpy as np

from .errors import InvalidParametersError
from .geometry import Geometry

#: Total grid points over the independent torus.
GRID_POINTS = 16384
#: Warn when the singularity measure falls below this on the torus (see above).
WARN_MARGIN = 0.1


def grid_size(nq: int, total: int = GRID_POINTS) -> int:
    """Points per coordinate for ``total`` points over an nq-torus."""
    return max(8, int(round(total ** (1.0 / nq))))


@dataclass(frozen=True)
class Workspace:
    """Grid analysis of one geometry in one assembly mode.

    Attributes
    ----------
    names : tuple of str
        Independent coordinates (axes of the arrays below).
    grid : ndarray, shape (n,)
        Grid angles [rad] per axis, in [-pi, pi).
    status : ndarray of int, shape (n,) * nq
        The library's status at each grid point.
    measure : ndarray, shape (n,) * nq
        Singularity measure (0 where the loop does not close).
    codes : dict
        Status name -> code (meta["status"]).
    tol : float
        The library's singularity threshold.
    """

    names: tuple
    grid: np.ndarray
    status: np.ndarray
    measure: np.ndarray
    codes: dict
    tol: float

    @property
    def assembled(self) -> np.ndarray:
        return self.status == self.codes["OK"]

    @property
    def not_assembled(self) -> np.ndarray:
        return self.status == self.codes["ERR_NOT_ASSEMBLED"]

    @property
    def singular(self) -> np.ndarray:
        return self.status == self.codes["ERR_SINGULAR"]

    def min_measure(self) -> tuple[float, tuple]:
        """(smallest measure where the loop closes, its grid angles)."""
        m = np.where(self.assembled, self.measure, np.inf)
        k = np.unravel_index(np.argmin(m), m.shape)
        return float(m[k]), tuple(float(self.grid[i]) for i in k)


_CACHE: dict = {}


def analyse(lib, p, mode: int = 1, n: int | None = None) -> Workspace:
    """Sample the torus of ``lib``'s independent angles for parameters ``p``.

    Parameters
    ----------
    lib : runtime.binding.Library
        The mechanism's library (its meta.json gives names and geometry).
    p : array_like, shape (np,)
        Parameters [SI]; they must pass the parameter rules.
    mode : int
        Assembly mode, +1 or -1.
    n : int, optional
        Points per coordinate (default :func:`grid_size`).
    """
    p = np.ascontiguousarray(p, dtype=np.float64)
    if p.shape != (lib.np,):
        raise InvalidParametersError(f"workspace: p must have shape ({lib.np},), got {p.shape}")
    broken = lib.parameter_problems(p)
    if broken:
        raise InvalidParametersError("workspace: " + "; ".join(broken))
    nq, ndep = lib.nq, lib.ndep
    n = grid_size(nq) if n is None else int(n)
    key = (str(lib.lib_path), p.tobytes(), int(mode), n)
    if key in _CACHE:
        return _CACHE[key]
    grid = -np.pi + 2.0 * np.pi * np.arange(n) / n
    axes = np.meshgrid(*([grid] * nq), indexing="ij")
    q_ind = np.stack([a.ravel() for a in axes], axis=-1)          # (n^nq, nq)
    q_ind = np.ascontiguousarray(q_ind)
    q_dep = np.zeros((q_ind.shape[0], ndep))
    # The raw C call on addresses into the two arrays, not the checked
    # wrapper: ~1 us a point instead of ~10 us.
    f = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p)(
        ctypes.cast(getattr(lib.lib, f"{lib.prefix}_dependent_angles"), ctypes.c_void_p).value)
    pp, m = p.ctypes.data, int(mode)
    qa, oa = q_ind.ctypes.data, q_dep.ctypes.data
    sq, so = 8 * nq, 8 * ndep
    status = np.array([f(pp, m, qa + sq * k, oa + so * k) for k in range(q_ind.shape[0])], dtype=int)
    ok = status == lib.status_codes["OK"]
    measure = np.zeros(q_ind.shape[0])
    if ok.any():
        geo = Geometry(lib.meta, p)
        measure[ok] = geo.singularity_measure(np.concatenate([q_ind[ok], q_dep[ok]], axis=1))
    shape = (n,) * nq
    ws = Workspace(tuple(lib.q_names), grid, status.reshape(shape), measure.reshape(shape),
                   dict(lib.status_codes), float(lib.meta["singularity_tol"]))
    if len(_CACHE) > 64:
        _CACHE.clear()
    _CACHE[key] = ws
    return ws


def components(mask: np.ndarray) -> list[np.ndarray]:
    """Connected components of ``mask`` (face neighbours, periodic in every
    axis) as index arrays of shape (k, ndim)."""
    label = np.full(mask.shape, -1, dtype=int)
    shape = mask.shape
    comps = []
    for start in zip(*np.nonzero(mask)):
        if label[start] >= 0:
            continue
        k = len(comps)
        stack, members = [start], []
        label[start] = k
        while stack:
            idx = stack.pop()
            members.append(idx)
            for ax in range(len(shape)):
                for step in (1, -1):
                    nb = list(idx)
                    nb[ax] = (nb[ax] + step) % shape[ax]
                    nb = tuple(nb)
                    if mask[nb] and label[nb] < 0:
                        label[nb] = k
                        stack.append(nb)
        comps.append(np.array(members))
    return comps


def circular_range(idx: np.ndarray, grid: np.ndarray) -> tuple[float, float, bool]:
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
    best_len = min(best_len, n)
    start = (best_end + 1) % n
    width = n - best_len
    step = 2 * math.pi / n
    lo = float(grid[start]) - 0.5 * step
    return lo, lo + width * step, False


def _fmt_range(name: str, lo: float, hi: float, full: bool) -> str:
    if full:
        return f"all {name}"
    return f"{name} in [{lo:.3f}, {hi:.3f}] rad" + (" (through +-pi)" if hi > math.pi else "")


def _at(names, angles) -> str:
    return ", ".join(f"{n} = {a:.3f} rad" for n, a in zip(names, angles))


def _mode_warnings(ws: Workspace, margin: float, singular_text: str) -> list[str]:
    out = []
    # SINGULAR grid points belong to the region they border: the library
    # refuses them as it refuses the points beyond.
    for comp in components(ws.not_assembled | ws.singular):
        ranges = ", ".join(_fmt_range(name, *circular_range(comp[:, i], ws.grid)) for i, name in enumerate(ws.names))
        share = 100.0 * len(comp) / ws.status.size
        out.append(f"the loop cannot close for {ranges} ({share:.1f}% of the torus): the library returns "
                   f"NOT_ASSEMBLED there and SINGULAR (measure < {ws.tol:g}) along its edge")
    if not out and ws.assembled.any():
        m, where = ws.min_measure()
        if m < margin:
            out.append(f"the geometry comes within {m:.3g} of singular (margin {margin:g}; {singular_text}) near "
                       f"{_at(ws.names, where)}; the library refuses below {ws.tol:g}, and dependent velocities "
                       f"grow like 1/{m:.3g} = {1.0 / m:.3g} there")
    return out


def workspace_warnings(lib, p, n: int | None = None, margin: float = WARN_MARGIN) -> list[str]:
    """One-line warnings on where the geometry fails, for both assembly modes.

    Parameters
    ----------
    lib : runtime.binding.Library
        The mechanism's library.
    p : array_like, shape (np,)
        Parameters [SI].
    n : int, optional
        Grid points per coordinate (default :func:`grid_size`).
    margin : float
        Warn when the singularity measure falls below this (:data:`WARN_MARGIN`).

    Returns
    -------
    list of str
        Empty when the loop closes everywhere, in both modes, with the
        measure at or above ``margin``.  When the two modes give different
        warnings each is prefixed with its mode.

    Raises
    ------
    InvalidParametersError
        If ``p`` breaks a parameter rule.
    """
    kinds = {c["name"]: c["kind"] for c in lib.meta.get("coordinates", [])}
    shifted = [q for q in lib.q_names if kinds.get(q, "angle") != "angle"]
    if shifted:
        return [f"workspace not checked: independent coordinate(s) {', '.join(shifted)} are displacements "
                "(only a torus of angles is sampled)"]
    text = lib.meta.get("status_messages", {}).get(str(lib.status_codes["ERR_SINGULAR"]), "singular configuration")
    text = text.removeprefix("singular configuration: ")
    per_mode = {mode: _mode_warnings(analyse(lib, p, mode, n), margin, text) for mode in (1, -1)}
    if per_mode[1] == per_mode[-1]:
        return per_mode[1]
    return [f"mode {mode:+d}: {w}" for mode, ws in per_mode.items() for w in ws]
