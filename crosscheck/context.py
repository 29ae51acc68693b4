"""The context of one cross-check run: the derived model, compiled once, and what is derived from it.

:func:`build` makes one :class:`Context`; every check method receives it.  It
owns everything that used to be a module-level cache: the lambdified model,
the compiled paper expressions, the sampling sizes, and a memo for results
that several checks share (the property grids, the sliding-mode states).
Two contexts share nothing they could disagree on, so a test can run a
check with perturbed transcriptions (:meth:`Context.with_equations`) next
to the real ones.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import sympy as sp
from hmgen.verify.inertia_bounds import DEFAULT_GRID

from . import paper as P
from .core import State
from .meta import META_PATH, Meta, MetaError, load_meta
from .tables import PARAMS_DIR, paper_tables

Q_ALL = (P.q1, P.q2, P.q3, P.q4)
DQ_ALL = (P.dq1, P.dq2, P.dq3, P.dq4)

# The model quantities every state carries, in the order the truth function returns them.
TRUTH_KEYS = ("D", "dD1", "dD2", "Ddot", "C", "G", "tau", "K", "P", "J", "com", "vcom", "sing", "phi", "Y", "theta")
CLOSURE_TOL = 1e-12   # loop residual [m] a consistent state must meet


class LoopDoesNotClose(ValueError):
    """A state was requested where the loop does not close (or closes badly)."""


@dataclass(frozen=True)
class Sizes:
    """How much is sampled.  The verdicts do not depend on it; the reported worst values do.

    n_per_mode : random states per parameter set and assembly mode
    n_random : random parameter sets besides Tables 1 and 2
    grid : points per independent angle of the grid of properties (c), (d)
    inertia_grid : points per independent angle for d_m, d_M (``verify.inertia_bounds``)
    sm : plant states for the sliding-mode claims
    symbolic : run the SymPy simplifications (slow; informative, they decide no verdict)
    """

    n_per_mode: int
    n_random: int
    grid: int
    inertia_grid: int
    sm: int
    symbolic: bool = True


FULL = Sizes(n_per_mode=10, n_random=4, grid=24, inertia_grid=DEFAULT_GRID, sm=400)
FAST = Sizes(n_per_mode=2, n_random=2, grid=10, inertia_grid=10, sm=80, symbolic=False)


class Context:
    """The model and its compiled functions for one run (see the module docstring).

    Attributes
    ----------
    model : derive.model.DerivedModel
    meta : Meta
        Parameter names and order (``generated/fivebar/fivebar_meta.json``).
    tables : dict
        ``{"Table 1": p, "Table 2": p}`` from ``params/``.
    sizes : Sizes
    equations : dict
        id -> :class:`paper.Printed`, the transcriptions being judged.
    """

    def __init__(self, model, meta: Meta, tables: dict, sizes: Sizes, equations: dict):
        self.model, self.meta, self.tables, self.sizes, self.equations = model, meta, tables, sizes, equations
        got = tuple(str(s) for s in model.params)
        if got != meta.names:
            raise MetaError(f"{meta.path}: parameters {meta.names} but the derivation has {got}; run `make derive`")
        self.base_syms = tuple(model.params) + Q_ALL + DQ_ALL + (P.ddq1, P.ddq2)
        self._truth = self._truth_fn()
        kin = model.kinematics
        self._dep = sp.lambdify(tuple(model.params) + (model.mode, P.q1, P.q2),
                                [kin.q_dep_solution, sp.Matrix(list(kin.closure_margins))], modules="numpy")
        self._compiled: dict = {}   # id(expr) -> (expr, function); holding expr keeps its id unique
        self._memo: dict = {}

    def _truth_fn(self):
        m = self.model
        dyn, kin, phys = m.dynamics, m.kinematics, m.physical
        com = sp.Matrix.vstack(*[kin.com[f"link{i}"] for i in range(1, 5)])          # x1 y1 x2 y2 ...
        out = [phys(dyn.mass_matrix), phys(dyn.mass_matrix_partials[0]), phys(dyn.mass_matrix_partials[1]),
               phys(dyn.mass_matrix_dot), phys(dyn.coriolis_matrix), phys(dyn.gravity_vector),
               phys(dyn.inverse_dynamics), sp.Matrix([phys(dyn.kinetic_energy)]),
               sp.Matrix([phys(dyn.potential_energy)]), kin.dep_jacobian, com, com.jacobian(Q_ALL) * sp.Matrix(DQ_ALL),
               sp.Matrix([kin.singularity_measure]), kin.holonomic_constraints, phys(m.base.regressor),
               phys(m.base.theta_std)]
        return sp.lambdify(self.base_syms, out, modules="numpy", cse=True)

    def with_equations(self, equations: dict) -> "Context":
        """The same model and compiled functions, judging other transcriptions (fresh memo)."""
        other = copy.copy(self)
        other.equations = equations
        other._memo = {}
        return other

    # -------------------------------------------------------- parameters
    def param(self, p, name: str) -> float:
        """The value of parameter ``name`` in ``p`` (a State or a parameter tuple)."""
        p = p.p if isinstance(p, State) else p
        return p[self.meta.index(name)]

    def params_with(self, p, **values) -> tuple:
        """``p`` with the named parameters replaced."""
        out = list(p)
        for name, v in values.items():
            out[self.meta.index(name)] = v
        return tuple(out)

    def parameter_order(self) -> str:
        """The meta's parameter order in words, runs of one stem compressed: 'L1..L5, Lc1..Lc4, ..., g'."""
        runs = []
        for name in self.meta.names:
            stem, num = name.rstrip("0123456789"), name[len(name.rstrip("0123456789")):]
            if runs and num and runs[-1][0] == stem and runs[-1][2] and int(num) == int(runs[-1][2]) + 1:
                runs[-1][2] = num
            else:
                runs.append([stem, num, num])
        return ", ".join(f"{s}{a}..{s}{b}" if a != b else f"{s}{a}" for s, a, b in runs)

    # -------------------------------------------------------- states
    def solve_loop(self, p, mode, q):
        """(q3, q4, margin) by the model's closed form; q3 = q4 = nan if the loop does not close."""
        with np.errstate(invalid="ignore"):   # sqrt of a negative margin: the loop does not close
            sol, marg = self._dep(*p, mode, *q)
        w2 = float(marg[0, 0])
        if w2 <= 0:
            return math.nan, math.nan, w2
        return float(sol[0, 0]), float(sol[1, 0]), w2

    def state(self, p, mode, q, dq=(0.0, 0.0), ddq=(0.0, 0.0), label="") -> State:
        """A consistent state: the loop solved, the dependent rates from the velocity map, the model evaluated."""
        p, q, dq, ddq = tuple(p), tuple(q), tuple(dq), tuple(ddq)
        q3, q4, _ = self.solve_loop(p, mode, q)
        pre = list(p) + [*q, q3, q4, *dq, 0.0, 0.0, *ddq]
        J = np.array(self._truth(*pre)[TRUTH_KEYS.index("J")], dtype=float)
        dq34 = tuple(float(x) for x in J @ np.array(dq))
        st = State(label, p, mode, q, dq, ddq, (q3, q4), dq34)
        t = {k: np.array(v, dtype=float) for k, v in zip(TRUTH_KEYS, self._truth(*st.values()))}
        resid = float(np.max(np.abs(t["phi"])))
        if not resid < CLOSURE_TOL:
            raise LoopDoesNotClose(f"loop does not close at {label!r} mode {mode} q = {q}: residual {resid}")
        return replace(st, t=t)

    def state_from_json(self, d) -> State:
        return self.state(d["p"], int(d["mode"]), d["q"], d["dq"], d["ddq"], d["set"])

    def closes(self, p, mode, q) -> bool:
        return self.solve_loop(p, mode, q)[2] > 0

    # -------------------------------------------------------- paper expressions
    def eq(self, id_: str, part: str):
        """Part ``part`` of the transcription of item ``id_``."""
        return self.equations[id_].parts[part]

    def compile(self, expr):
        """``expr`` lambdified over (p, q1..q4, dq1..dq4, ddq, placeholders); ``expr`` should be long-lived."""
        hit = self._compiled.get(id(expr))
        if hit is None:
            hit = self._compiled[id(expr)] = (expr, sp.lambdify(self.base_syms + P.PLACEHOLDERS, expr,
                                                                 modules="numpy", cse=True))
        return hit[1]

    def placeholders(self, st: State, **over) -> dict:
        """Correct values of the placeholder symbols at a state."""
        t = st.t
        J = t["J"]
        ph = {P.P31: J[0, 0], P.P41: J[1, 0], P.P32: J[0, 1], P.P42: J[1, 1],
              P.d11: t["D"][0, 0], P.d12: t["D"][0, 1], P.d22: t["D"][1, 1],
              P.d11_1: t["dD1"][0, 0], P.d11_2: t["dD2"][0, 0], P.d12_1: t["dD1"][0, 1], P.d12_2: t["dD2"][0, 1],
              P.d22_1: t["dD1"][1, 1], P.d22_2: t["dD2"][1, 1]}
        for ph_m, of in ((P.Ad12, P.A12), (P.Ad34, P.A34), (P.Ads, P.As), (P.Adc, P.Ac), (P.Ads34, P.As34),
                         (P.Adc34, P.Ac34)):
            val = self.ev(self.time_derivative(of), st, {})
            for s, v in zip(ph_m, np.asarray(val, dtype=float).ravel()):
                ph[s] = v
        v = t["vcom"].ravel()
        for i, (xs, ys) in enumerate(zip((P.Xd1, P.Xd2, P.Xd3, P.Xd4), (P.Yd1, P.Yd2, P.Yd3, P.Yd4))):
            ph[xs], ph[ys] = v[2 * i], v[2 * i + 1]
        for M, val in ((P.Dm, t["D"]), (P.Cm, t["C"]), (P.Gm, t["G"])):
            for s, x in zip(M, np.asarray(val).ravel()):
                ph[s] = x
        ph.update(over)
        return ph

    def ev(self, expr, st: State, ph=None):
        """Evaluate a paper expression at a state (placeholders from ``ph``; default: correct values)."""
        if ph is None:
            ph = self.placeholders(st)
        out = self.compile(expr)(*(st.values() + [ph.get(s, math.nan) for s in P.PLACEHOLDERS]))
        return np.array(out, dtype=float) if not np.isscalar(out) else float(out)

    def time_derivative(self, A):
        """d/dt of a matrix of q1..q4 (chain rule with dq1..dq4)."""
        return self.memo(("d/dt", id(A)), lambda: (A, sum((sp.diff(A, q) * dq for q, dq in zip(Q_ALL, DQ_ALL)),
                                                           sp.zeros(*A.shape))))[1]

    def lambdify_model(self, key, expr_fn, cse=True):
        """A model expression (built by ``expr_fn(model)``) lambdified over (p, q1..q4, dq1..dq4, ddq), once."""
        return self.memo(("model fn", key), lambda: sp.lambdify(self.base_syms, expr_fn(self.model),
                                                                 modules="numpy", cse=cse))

    def memo(self, key, build):
        """``build()`` once per context under ``key``."""
        if key not in self._memo:
            self._memo[key] = build()
        return self._memo[key]

    # -------------------------------------------------------- symbolic
    def dep_jacobian(self):
        return self.model.kinematics.dep_jacobian

    def dq34_sym(self):
        return self.dep_jacobian() * P.Q12d


def build(sizes: Sizes = FULL, meta_path: str | Path = META_PATH, params_dir: str | Path = PARAMS_DIR,
          equations: dict | None = None) -> Context:
    """Derive the model (SymPy) and compile it: the expensive part of a run, done once."""
    from hmgen.derive.model import fivebar_model

    meta = load_meta(meta_path)
    return Context(fivebar_model(), meta, paper_tables(meta, Path(params_dir)), sizes,
                   P.EQUATIONS if equations is None else equations)

