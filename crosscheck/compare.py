"""Compare every transcription of :mod:`crosscheck.paper` with the derived model.

Each check judges one paper item on its own: quantities the item uses but
another equation defines are filled with their *correct* values (the
model's), so an error is reported where it is made, not where it is
inherited.  Comparisons are numerical at consistent states (the loop is
solved in closed form before anything is evaluated) of Table 1, Table 2 and
random parameter sets, both assembly modes - Table 1 is symmetric in links 3
and 4 and hides index typos, so every verdict also rests on the others - and
symbolic where SymPy decides it quickly.

Every random draw is seeded and rounded to six decimals, so a counterexample
printed in the report is the exact state that was evaluated, and the report
is byte-identical on rerun.

Entry points: :func:`run` (all checks -> list of result dicts) and
:func:`recheck` (re-evaluate one reported counterexample).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
import sympy as sp

from . import paper as P

TOL = 1e-9        # relative discrepancy below which exact formulas agree (double precision, ~1e4 amplification)
TOL_FD = 2e-6     # ... for comparisons against a finite difference (central, h = 1e-5)
FD_H = 1e-5

# Yu (2006) Tables 1 and 2, in the parameter order of derive (L1..L5, Lc1..Lc4, m1..m4, I1..I4, g).
TABLE1 = (0.08, 0.1, 0.25, 0.25, 0.25, 0.006, 0.028, 0.125, 0.125, 0.91, 0.28, 0.38, 0.38,
          0.000847, 0.00063, 0.004002, 0.004002, 9.81)
TABLE2 = (0.08, 0.11, 0.24, 0.26, 0.25, 0.006, 0.025, 0.12, 0.13, 0.90, 0.29, 0.39, 0.37,
          0.0008, 0.0006, 0.004, 0.0035, 9.81)
PARAM_NAMES = ("L1", "L2", "L3", "L4", "L5", "Lc1", "Lc2", "Lc3", "Lc4", "m1", "m2", "m3", "m4",
               "I1", "I2", "I3", "I4", "g")
SEED = 2006

# The state every counterexample is taken at when the error shows there:
# Table 2 (asymmetric), the paper's assembly branch, moderate motion.
CANONICAL = dict(set="Table 2", p=TABLE2, mode=1, q=(0.4, 0.3), dq=(1.5, -0.8), ddq=(0.5, 1.2))


# ---------------------------------------------------------------- the model
@functools.lru_cache(maxsize=None)
def model():
    from derive.model import fivebar_model

    return fivebar_model()


Q_ALL = (P.q1, P.q2, P.q3, P.q4)
DQ_ALL = (P.dq1, P.dq2, P.dq3, P.dq4)
PARAMS = None  # filled lazily (the model's parameter tuple; same symbols as paper.py)


def _base_syms():
    return tuple(model().params) + Q_ALL + DQ_ALL + (P.ddq1, P.ddq2)


@functools.lru_cache(maxsize=None)
def _truth_fn():
    """One lambdified function: (params, q1..q4, dq1..dq4, ddq) -> model quantities."""
    m = model()
    dyn, kin = m.dynamics, m.kinematics
    phys = m.physical
    com = sp.Matrix.vstack(*[kin.com[f"link{i}"] for i in range(1, 5)])          # x1 y1 x2 y2 ...
    com_jac = com.jacobian(Q_ALL)
    dqa = sp.Matrix(DQ_ALL)
    out = [phys(dyn.mass_matrix), phys(dyn.mass_matrix_partials[0]), phys(dyn.mass_matrix_partials[1]),
           phys(dyn.mass_matrix_dot), phys(dyn.coriolis_matrix), phys(dyn.gravity_vector),
           phys(dyn.inverse_dynamics), sp.Matrix([phys(dyn.kinetic_energy)]), sp.Matrix([phys(dyn.potential_energy)]),
           kin.dep_jacobian, com, com_jac * dqa, sp.Matrix([kin.singularity_measure]),
           kin.holonomic_constraints, phys(m.base.regressor), phys(m.base.theta_std)]
    return sp.lambdify(_base_syms(), out, modules="numpy", cse=True)


TRUTH_KEYS = ("D", "dD1", "dD2", "Ddot", "C", "G", "tau", "K", "P", "J", "com", "vcom", "sing", "phi", "Y", "theta")


@functools.lru_cache(maxsize=None)
def _dep_fn():
    m = model()
    kin = m.kinematics
    args = tuple(m.params) + (m.mode, P.q1, P.q2)
    return sp.lambdify(args, [kin.q_dep_solution, sp.Matrix(list(kin.closure_margins))], modules="numpy")


def solve_loop(p, mode, q):
    """(q3, q4, margin) by the model's closed form; q3 = q4 = nan if the loop does not close."""
    with np.errstate(invalid="ignore"):   # sqrt of a negative margin: the loop does not close
        sol, marg = _dep_fn()(*p, mode, *q)
    w2 = float(marg[0, 0])
    if w2 <= 0:
        return math.nan, math.nan, w2
    return float(sol[0, 0]), float(sol[1, 0]), w2


@dataclass
class State:
    """One consistent state of the closed chain (numbers only)."""

    set: str
    p: tuple
    mode: int
    q: tuple
    dq: tuple
    ddq: tuple
    q34: tuple = ()
    dq34: tuple = ()
    t: dict = field(default_factory=dict)   # model quantities, see TRUTH_KEYS

    def __post_init__(self):
        q3, q4, _ = solve_loop(self.p, self.mode, self.q)
        self.q34 = (q3, q4)
        pre = list(self.p) + [*self.q, q3, q4, *self.dq, 0.0, 0.0, *self.ddq]
        J = np.array(_truth_fn()(*pre)[TRUTH_KEYS.index("J")], dtype=float)
        self.dq34 = tuple(float(x) for x in J @ np.array(self.dq))
        vals = _truth_fn()(*self.values())
        self.t = {k: np.array(v, dtype=float) for k, v in zip(TRUTH_KEYS, vals)}
        resid = float(np.max(np.abs(self.t["phi"])))
        assert resid < 1e-12, f"loop does not close at {self}: residual {resid}"

    def values(self):
        return list(self.p) + [*self.q, *self.q34, *self.dq, *self.dq34, *self.ddq]

    def as_json(self):
        return {"set": self.set, "p": list(self.p), "mode": self.mode, "q": list(self.q), "dq": list(self.dq),
                "ddq": list(self.ddq), "q34": [_fmt(x) for x in self.q34]}

    @classmethod
    def from_json(cls, d):
        return cls(d["set"], tuple(d["p"]), int(d["mode"]), tuple(d["q"]), tuple(d["dq"]), tuple(d["ddq"]))


def state_at(p, mode, q, dq=(0.0, 0.0), ddq=(0.0, 0.0), label=""):
    return State(label, tuple(p), mode, tuple(q), tuple(dq), tuple(ddq))


# ------------------------------------------------------- paper expressions
@functools.lru_cache(maxsize=None)
def _paper_fn(key):
    expr = _EXPR_REGISTRY[key]
    return sp.lambdify(_base_syms() + P.PLACEHOLDERS, expr, modules="numpy", cse=True)


_EXPR_REGISTRY: dict = {}


def _key(expr):
    # Expressions are long-lived (module constants or cached), and the
    # registry holds a reference, so an id is never reused for another one.
    _EXPR_REGISTRY.setdefault(id(expr), expr)
    return id(expr)


def placeholders(st: State, **over) -> dict:
    """Correct values of the placeholder symbols at a state."""
    t = st.t
    J = t["J"]
    ph = {P.P31: J[0, 0], P.P41: J[1, 0], P.P32: J[0, 1], P.P42: J[1, 1],
          P.d11: t["D"][0, 0], P.d12: t["D"][0, 1], P.d22: t["D"][1, 1],
          P.d11_1: t["dD1"][0, 0], P.d11_2: t["dD2"][0, 0], P.d12_1: t["dD1"][0, 1], P.d12_2: t["dD2"][0, 1],
          P.d22_1: t["dD1"][1, 1], P.d22_2: t["dD2"][1, 1]}
    for ph_m, of in ((P.Ad12, P.A12), (P.Ad34, P.A34), (P.Ads, P.As), (P.Adc, P.Ac), (P.Ads34, P.As34),
                     (P.Adc34, P.Ac34)):
        val = ev(time_derivative(of), st, {})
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


def ev(expr, st: State, ph=None):
    """Evaluate a paper expression at a state (placeholders from ``ph``; default: correct values)."""
    if ph is None:
        ph = placeholders(st)
    f = _paper_fn(_key(expr))
    vals = st.values() + [ph.get(s, math.nan) for s in P.PLACEHOLDERS]
    out = f(*vals)
    return np.array(out, dtype=float) if not np.isscalar(out) else float(out)


@functools.lru_cache(maxsize=None)
def _tdiff_cached(k):
    A = _EXPR_REGISTRY[k]
    return sum((sp.diff(A, q) * dq for q, dq in zip(Q_ALL, DQ_ALL)), sp.zeros(*A.shape))


def time_derivative(A):
    """d/dt of a matrix of q1..q4 (chain rule with dq1..dq4); ``A`` must be long-lived."""
    return _tdiff_cached(_key(A))


# ------------------------------------------------------------ sampling
def _round(x, nd=6):
    return float(round(float(x), nd))


def parameter_sets(n_random: int, rng: np.random.Generator):
    sets = [("Table 1", TABLE1), ("Table 2", TABLE2)]
    for i in range(n_random):
        f = rng.uniform(0.75, 1.25, 17)
        p = tuple(_round(v * fi) for v, fi in zip(TABLE2[:17], f)) + (9.81,)
        sets.append((f"random {i + 1}", p))
    return sets


def sample_states(n_per_mode: int, n_random: int, seed: int = SEED, min_sin: float = 0.2):
    rng = np.random.default_rng(seed)
    states = [State(CANONICAL["set"], CANONICAL["p"], CANONICAL["mode"], CANONICAL["q"], CANONICAL["dq"],
                    CANONICAL["ddq"])]
    for label, p in parameter_sets(n_random, rng):
        for mode in (1, -1):
            k = 0
            for _ in range(2000):
                if k == n_per_mode:
                    break
                q = (_round(rng.uniform(-math.pi, math.pi)), _round(rng.uniform(-math.pi, math.pi)))
                dq = (_round(rng.uniform(-3, 3)), _round(rng.uniform(-3, 3)))
                ddq = (_round(rng.uniform(-10, 10)), _round(rng.uniform(-10, 10)))
                q3, q4, w2 = solve_loop(p, mode, q)
                if not (w2 > 0 and abs(math.sin(q4 - q3)) > min_sin):
                    continue
                states.append(State(label, p, mode, q, dq, ddq))
                k += 1
    return states


# ------------------------------------------------------------ formatting
def _fmt(x, digits=7):
    """A float rounded to ``digits`` significant digits (stable JSON)."""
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


def _wrap(a):
    return (np.asarray(a, dtype=float) + math.pi) % (2 * math.pi) - math.pi


# ------------------------------------------------------------ generic numeric check
@dataclass
class Part:
    """One printed quantity vs its correct value at one state."""

    name: str
    printed: object
    correct: object
    scale: float | None = None
    angle: bool = False

    def error(self):
        pr = np.atleast_1d(np.asarray(self.printed, dtype=float))
        co = np.atleast_1d(np.asarray(self.correct, dtype=float))
        if pr.shape != co.shape:
            return math.inf, None
        d = _wrap(pr - co) if self.angle else pr - co
        d = np.abs(d)
        if not np.all(np.isfinite(d)):
            return math.inf, int(np.argmax(~np.isfinite(d.ravel())))
        scale = self.scale if self.scale is not None else max(float(np.max(np.abs(co))), 1e-300)
        i = int(np.argmax(d.ravel()))
        return float(d.ravel()[i]) / scale, i


class Check:
    """Base class: one paper item."""

    id: str = ""
    compared: str = ""
    method: str = "numeric"
    tol: float = TOL
    corrected: str = ""
    condition: str = ""
    finding_agree: str = ""
    finding_disagree: str = ""
    library: str = ""     # C-library function that gives the correct value, if any
    cex_part: str = ""    # part to show in the counterexample when it is wrong there

    def parts(self, st: State) -> list[Part]:
        raise NotImplementedError

    def symbolic(self) -> str | None:
        return None

    def extra(self, states) -> dict:
        return {}

    def run(self, states):
        worst = 0.0
        by_set, by_part = {}, {}
        cex_state = None
        for st in states:
            e_st, part_st = 0.0, None
            for pt in self.parts(st):
                e, i = pt.error()
                by_part[pt.name] = max(by_part.get(pt.name, 0.0), e)
                if e >= e_st:
                    e_st, part_st = e, (pt, i)
            by_set[st.set] = max(by_set.get(st.set, 0.0), e_st)
            if e_st > worst:
                worst = e_st
            if cex_state is None and e_st > self.tol:
                pref = [(pt, i) for pt in self.parts(st) for (e, i) in [pt.error()]
                        if pt.name == self.cex_part and e > self.tol]
                cex_state = (st, pref[0] if pref else part_st)
        status = "disagrees" if worst > self.tol else "agrees"
        show = lambda v: fmt_err(v, self.tol) if math.isfinite(v) else "shape mismatch"  # noqa: E731
        res = {"status": status, "compared": self.compared, "method": self.method,
               "worst_discrepancy": show(worst),
               "worst_by_set": {k: show(v) for k, v in by_set.items()},
               "states": len(states)}
        if len(by_part) > 1:
            res["worst_by_part"] = {k: show(v) for k, v in by_part.items()}
        sym = self.symbolic()
        if sym is not None:
            res["symbolic"] = sym
            res["method"] = "symbolic + numeric"
        if status == "disagrees":
            st, (pt, i) = cex_state
            res["counterexample"] = self.counterexample(st, pt, i)
        res.update(self.extra(states))
        return res

    def counterexample(self, st, pt, i):
        pr = np.atleast_1d(np.asarray(pt.printed, dtype=float))
        co = np.atleast_1d(np.asarray(pt.correct, dtype=float))
        d = {"state": st.as_json(), "quantity": pt.name}
        if pr.shape != co.shape:
            d.update(component=None, printed_shape=list(pr.shape), correct_shape=list(co.shape))
            return d
        idx = np.unravel_index(i, co.shape)
        d.update(component=[int(j) for j in idx], printed=_fmt(pr[idx]), correct=_fmt(co[idx]))
        return d

    def recheck(self, cex):
        """Re-evaluate a counterexample: (printed, correct) of its quantity and component."""
        st = State.from_json(cex["state"])
        pt = next(p for p in self.parts(st) if p.name == cex["quantity"])
        pr = np.atleast_1d(np.asarray(pt.printed, dtype=float))
        co = np.atleast_1d(np.asarray(pt.correct, dtype=float))
        if cex.get("component") is None:
            return list(pr.shape), list(co.shape)
        idx = tuple(cex["component"])
        return float(pr[idx]), float(co[idx])


CHECKS: dict[str, Check] = {}


def register(cls):
    CHECKS[cls.id] = cls()
    return cls


def E(id_, part):
    return P.EQUATIONS[id_].parts[part]


def _simplify_zero(diff) -> str:
    """'0' if SymPy reduces ``diff`` to zero, else the simplified difference."""
    diff = sp.Matrix(diff) if isinstance(diff, sp.MatrixBase) else sp.Matrix([diff])
    out = diff.applyfunc(lambda e: sp.simplify(sp.trigsimp(sp.expand(e))))
    if all(e == 0 for e in out):
        return "0"
    return "printed - correct = " + sp.sstr(out if out.shape != (1, 1) else out[0, 0])


def _dep_jac_sym():
    return model().kinematics.dep_jacobian


def _dq34_sym():
    return _dep_jac_sym() * P.Q12d


# ------------------------------------------------------------ the whole run
FULL = dict(n_per_mode=10, n_random=4)
FAST = dict(n_per_mode=2, n_random=2)


def run(fast: bool = False, ids=None):
    """Run every check; returns the list of result dicts in the paper's order."""
    from . import checks  # noqa: F401  (registers the checks)

    states = sample_states(**(FAST if fast else FULL))
    checks.configure(fast)
    out = []
    for id_ in (ids or P.IDS):
        chk = CHECKS[id_]
        pr = P.EQUATIONS[id_]
        res = chk.run(states)
        entry = {"id": id_, "cite": pr.cite, "printed": pr.printed}
        if pr.reading:
            entry["reading"] = pr.reading
        entry["status"] = res.pop("status")
        entry["finding"] = chk.finding_disagree if entry["status"] == "disagrees" else chk.finding_agree
        if chk.condition:
            entry["condition"] = chk.condition
        if entry["status"] == "disagrees" and chk.corrected:
            entry["corrected"] = chk.corrected
        if chk.library:
            entry["library_function"] = chk.library
        entry.update(res)
        out.append(entry)
    return out


def recheck(id_: str, cex: dict, fb=None):
    """Re-evaluate the counterexample ``cex`` of item ``id_``: returns (printed, correct) as recomputed."""
    from . import checks  # noqa: F401

    chk = CHECKS[id_]
    try:
        return chk.recheck(cex, fb=fb)
    except TypeError:
        return chk.recheck(cex)
