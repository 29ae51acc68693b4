"""The decisions of the cross-check, as pure functions of numbers.

Everything that turns computed values into "agrees" or "disagrees" is here,
so it can be tested (and mutation-tested) without SymPy or the model: the
checks compute numbers, these functions judge them.
"""

from __future__ import annotations

import math

import numpy as np

AGREES, DISAGREES, NOT_CHECKABLE = "agrees", "disagrees", "not-checkable"
STATUSES = (AGREES, DISAGREES, NOT_CHECKABLE)

TOL = 1e-9        # relative discrepancy below which exact formulas agree (double precision, ~1e4 amplification)
TOL_FD = 2e-6     # ... for comparisons against a finite difference (central, h = 1e-5)
TOL_LYAPUNOV = 1e-9   # relative excess of Vdot over -sum eta |s| that counts as a violation
TOL_SIGN = 1e-12      # absolute: a margin this small is round-off, not a sign

TINY = 1e-300     # guards a division by a scale that may be exactly zero


def wrap_angle(a):
    """Angles mapped to [-pi, pi)."""
    return (np.asarray(a, dtype=float) + math.pi) % (2 * math.pi) - math.pi


def discrepancy(printed, correct, scale=None, angle=False):
    """Largest relative discrepancy of ``printed`` from ``correct`` and the flat index where it occurs.

    Parameters
    ----------
    printed, correct : array_like
        Same shape, or the shapes differ (then the discrepancy is infinite, index None).
    scale : float, optional
        What the absolute difference is divided by; default the largest |correct|.
    angle : bool
        Compare mod 2 pi.

    Returns
    -------
    (float, int or None)
        ``inf`` also when a difference is not finite (index of the first such entry).
    """
    pr = np.atleast_1d(np.asarray(printed, dtype=float))
    co = np.atleast_1d(np.asarray(correct, dtype=float))
    if pr.shape != co.shape:
        return math.inf, None
    d = np.abs(wrap_angle(pr - co) if angle else pr - co)
    if not np.all(np.isfinite(d)):
        return math.inf, int(np.argmax(~np.isfinite(d.ravel())))
    if scale is None:
        scale = max(float(np.max(np.abs(co))), TINY)
    i = int(np.argmax(d.ravel()))
    return float(d.ravel()[i]) / scale, i


def exceeds(error: float, tol: float) -> bool:
    """A discrepancy above the tolerance: the printed form is wrong there."""
    return error > tol


def numeric_verdict(worst: float, tol: float) -> str:
    """The status of an item from its worst discrepancy over all states."""
    return DISAGREES if exceeds(worst, tol) else AGREES


def aggregate(errors, labels, names, tol, preferred=""):
    """Summarise a check's discrepancies over the sampled states.

    Parameters
    ----------
    errors : list of list of (float, int or None)
        ``errors[k][j]``: discrepancy and component of part ``j`` at state ``k``.
    labels : list of str
        Parameter-set label of state ``k``.
    names : list of list of str
        Name of part ``j`` at state ``k``.
    tol : float
    preferred : str
        Part to show in the counterexample if it is wrong at that state.

    Returns
    -------
    dict
        ``status``, ``worst``, ``by_set`` {label: worst}, ``by_part`` {name: worst} and
        ``counterexample`` (k, j, component) at the first state whose worst part exceeds
        ``tol`` (None if there is none).
    """
    worst, by_set, by_part, cex = 0.0, {}, {}, None
    for k, (errs, label, nms) in enumerate(zip(errors, labels, names)):
        e_st, j_st = 0.0, None
        for j, ((e, _), name) in enumerate(zip(errs, nms)):
            by_part[name] = max(by_part.get(name, 0.0), e)
            if e >= e_st:   # ties go to the later part, as a table of parts is read
                e_st, j_st = e, j
        by_set[label] = max(by_set.get(label, 0.0), e_st)
        worst = max(worst, e_st)
        if cex is None and exceeds(e_st, tol):
            pref = [j for j, ((e, _), name) in enumerate(zip(errs, nms)) if name == preferred and exceeds(e, tol)]
            j = pref[0] if pref else j_st
            cex = (k, j, errs[j][1])
    return {"status": numeric_verdict(worst, tol), "worst": worst, "by_set": by_set, "by_part": by_part,
            "counterexample": cex}


def lyapunov_violation(vdot: float, bound: float) -> float:
    """(Vdot - bound) / |bound| with bound = -sum eta |s|: > 0 means the claimed decrease fails."""
    return (vdot - bound) / max(abs(bound), TINY)


def decrease_verdict(worst_violation: float, tol: float = TOL_LYAPUNOV) -> str:
    """Whether gains chosen by a condition give Vdot <= -sum eta |s| at every state."""
    return DISAGREES if worst_violation > tol else AGREES


def inequality_verdict(printed_direction: str, worst_gap: float, tol: float = TOL_SIGN) -> str:
    """A printed final inequality ``Vdot (direction) -sum eta |s|`` against the largest gap Vdot - bound.

    Only '<=' can be right, and only if no state has Vdot above the bound.
    """
    return AGREES if (printed_direction == "<=" and worst_gap <= tol) else DISAGREES


def citation_verdict(cited: str, actual: str, hypothesis_status: str) -> str:
    """A theorem: its cited equation must be the right one and its hypothesis must suffice."""
    return AGREES if (cited == actual and hypothesis_status == AGREES) else DISAGREES


def passivity_verdict(work: float) -> str:
    """The claim int qdot^T tau >= 0 against the work of one simulated motion."""
    return DISAGREES if work < 0 else AGREES


def roles_verdict(named: dict, speed_range: dict, tol: float = TOL) -> str:
    """Whether a joint named the CV motor's turns at a constant speed.

    ``named`` maps a joint to its role as printed (``"CV motor"`` or
    ``"servo"``), ``speed_range`` to (max - min) of its prescribed speed
    divided by the largest speed of any joint.  The naming holds only if
    every CV joint's range is within ``tol``.
    """
    cv = [j for j, role in named.items() if role == "CV motor"]
    if not cv:
        return DISAGREES
    return AGREES if all(speed_range[j] <= tol for j in cv) else DISAGREES
