"""What every check is made of: the state, the compared part, the check base class, the registry, formatting.

This module knows no paper item and imports no check.  A check module
defines :class:`Check` subclasses and registers them with :func:`register`;
:mod:`crosscheck.compare` imports the check modules and runs them with one
:class:`crosscheck.context.Context`, which every method receives as ``ctx``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import sympy as sp

from . import verdict as V


# ------------------------------------------------------------ formatting
def fmt(x, digits=7):
    """A float rounded to ``digits`` significant digits (stable JSON); None if not finite."""
    x = float(x)
    if not math.isfinite(x):
        return None
    return float(f"{x:.{digits}g}") if x != 0 else 0.0


def fmt_err(e, tol=None):
    """A discrepancy for the report.  Below ``tol`` only the bound is printed: round-off and
    finite-difference noise differ between machines, and the report must not."""
    if e is None:
        return None
    if e < 1e-12:
        return "<1e-12"
    if tol is not None and e <= tol:
        return f"<{tol:.0e}"
    return f"{e:.3g}"


def fmt_signed(x):
    """A signed margin; round-off-sized values print as 0."""
    return "0 (round-off)" if abs(x) < 1e-12 else f"{x:.3g}"


def simplify_zero(diff) -> str:
    """'0' if SymPy reduces ``diff`` to zero, else the simplified difference."""
    diff = sp.Matrix(diff) if isinstance(diff, sp.MatrixBase) else sp.Matrix([diff])
    out = diff.applyfunc(lambda e: sp.simplify(sp.trigsimp(sp.expand(e))))
    if all(e == 0 for e in out):
        return "0"
    return "printed - correct = " + sp.sstr(out if out.shape != (1, 1) else out[0, 0])


# ------------------------------------------------------------ state
@dataclass(frozen=True)
class State:
    """One consistent state of the closed chain (numbers only; built by ``Context.state``).

    Attributes
    ----------
    set : str
        Label of the parameter set ("Table 1", "random 3", ...).
    p : tuple
        Parameters in the meta's ``p[]`` order.
    mode : int
        Assembly branch, +1 (the paper's) or -1.
    q, dq, ddq : tuple
        Independent angles [rad], rates [rad/s], accelerations [rad/s^2].
    q34, dq34 : tuple
        Dependent angles and rates from the loop.
    t : dict
        The model's quantities at this state (``Context.TRUTH_KEYS``); empty for a
        configuration computed by the paper's own formulas.
    """

    set: str
    p: tuple
    mode: int
    q: tuple
    dq: tuple
    ddq: tuple
    q34: tuple = ()
    dq34: tuple = ()
    t: dict = field(default_factory=dict, compare=False)

    def values(self):
        """Arguments of every lambdified function: p, q1..q4, dq1..dq4, ddq1, ddq2."""
        return list(self.p) + [*self.q, *self.q34, *self.dq, *self.dq34, *self.ddq]

    def as_json(self):
        return {"set": self.set, "p": list(self.p), "mode": self.mode, "q": list(self.q), "dq": list(self.dq),
                "ddq": list(self.ddq), "q34": [fmt(x) for x in self.q34]}


# ------------------------------------------------------------ one compared quantity
@dataclass
class Part:
    """One printed quantity vs its correct value at one state."""

    name: str
    printed: object
    correct: object
    scale: float | None = None
    angle: bool = False

    def error(self):
        return V.discrepancy(self.printed, self.correct, self.scale, self.angle)

    def component(self, i):
        """(printed, correct) at flat component ``i``, or their shapes if they differ."""
        pr = np.atleast_1d(np.asarray(self.printed, dtype=float))
        co = np.atleast_1d(np.asarray(self.correct, dtype=float))
        if pr.shape != co.shape or i is None:
            return list(pr.shape), list(co.shape), None
        idx = np.unravel_index(i, co.shape)
        return float(pr[idx]), float(co[idx]), [int(j) for j in idx]


# ------------------------------------------------------------ the check base class
class Check:
    """One paper item.

    A subclass sets the texts and either ``parts`` (the printed and correct values at
    one state; the generic :meth:`run` judges them with :func:`verdict.aggregate`) or
    its own :meth:`run`.  Every method takes the run's context first.
    """

    id: str = ""
    compared: str = ""
    method: str = "numeric"
    tol: float = V.TOL
    corrected: str = ""
    condition: str = ""
    finding_agree: str = ""
    finding_disagree: str = ""
    library: str = ""     # C-library function that gives the correct value, if any
    cex_part: str = ""    # part to show in the counterexample when it is wrong there

    def parts(self, ctx, st: State) -> list[Part]:
        raise NotImplementedError

    def symbolic(self, ctx) -> str | None:
        return None

    def extra(self, ctx, states) -> dict:
        """Further report entries; a ``corrected`` key here replaces :attr:`corrected`."""
        return {}

    def show(self, e):
        return fmt_err(e, self.tol) if math.isfinite(e) else "shape mismatch"

    def run(self, ctx, states) -> dict:
        table = [self.parts(ctx, st) for st in states]
        errors = [[pt.error() for pt in parts] for parts in table]
        agg = V.aggregate(errors, [st.set for st in states], [[pt.name for pt in parts] for parts in table],
                          self.tol, self.cex_part)
        res = {"status": agg["status"], "compared": self.compared, "method": self.method,
               "worst_discrepancy": self.show(agg["worst"]),
               "worst_by_set": {k: self.show(v) for k, v in agg["by_set"].items()},
               "states": len(states)}
        if len(agg["by_part"]) > 1:
            res["worst_by_part"] = {k: self.show(v) for k, v in agg["by_part"].items()}
        sym = self.symbolic(ctx) if ctx.sizes.symbolic else None
        if sym is not None:
            res["symbolic"] = sym
            res["method"] = "symbolic + numeric"
        if agg["status"] == V.DISAGREES:
            k, j, i = agg["counterexample"]
            res["counterexample"] = self.counterexample(ctx, states[k], table[k][j], i)
        res.update(self.extra(ctx, states))
        return res

    def counterexample(self, ctx, st, pt, i):
        printed, correct, comp = pt.component(i)
        d = {"state": st.as_json(), "quantity": pt.name}
        if comp is None:
            d.update(component=None, printed_shape=printed, correct_shape=correct)
        else:
            d.update(component=comp, printed=fmt(printed), correct=fmt(correct))
        return d

    def recheck(self, ctx, cex, fb=None):
        """Re-evaluate a reported counterexample: (printed, correct) of its quantity and component.

        ``fb``, a compiled library (``runtime.binding.Library``), is used by the checks whose
        counterexample is a simulation; the others ignore it.
        """
        st = ctx.state_from_json(cex["state"])
        pt = next(p for p in self.parts(ctx, st) if p.name == cex["quantity"])
        if cex.get("component") is None:
            printed, correct, _ = pt.component(None)
            return printed, correct
        pr = np.atleast_1d(np.asarray(pt.printed, dtype=float))
        co = np.atleast_1d(np.asarray(pt.correct, dtype=float))
        idx = tuple(cex["component"])
        return float(pr[idx]), float(co[idx])


# ------------------------------------------------------------ registry
class DuplicateCheckError(ValueError):
    pass


CHECKS: dict[str, Check] = {}


def register(cls):
    """Class decorator: one instance of ``cls`` is the check of item ``cls.id``."""
    if cls.id in CHECKS:
        raise DuplicateCheckError(f"two checks for item {cls.id!r}: {type(CHECKS[cls.id]).__name__}, "
                                  f"{cls.__name__}")
    CHECKS[cls.id] = cls()
    return cls


# ------------------------------------------------------------ helpers shared by several check modules
def corrected_check(ctx, expr, states, truth) -> str:
    """Worst relative discrepancy of a *corrected* form ``expr`` from ``truth(st)`` over ``states``."""
    w = 0.0
    for st in states:
        val = np.asarray(ctx.ev(expr, st), dtype=float).ravel()
        want = np.asarray(truth(st), dtype=float).ravel()
        w = max(w, float(np.max(np.abs(val - want))) / max(float(np.max(np.abs(want))), V.TINY))
    return fmt_err(w)
