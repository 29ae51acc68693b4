"""The mechanism's geometry for meta.json, in the schema of docs/contract.md.

An outside engine (MuJoCo, a CAD tool, the numeric reference in verify/)
rebuilds the machine from this plus a parameter file.  Every quantity is an
expression string over parameter names, printed by SymPy's C printer;
anything beyond numbers, names, + - * / and parentheses is refused here
rather than emitted in a form an outside tool could not read.
"""

from __future__ import annotations

import sympy as sp

from hmgen.derive.mechanism import Mechanism, RRPDyad, RRRDyad, Slider


def _expr(e) -> str:
    e = sp.sympify(e)
    if e.atoms(sp.Function) or e.atoms(sp.Pow):
        raise ValueError(f"geometry expression {e} is outside the meta.json schema (+ - * / only)")
    # Constants such as pi/2 become numbers: C's M_PI_2 is not a parameter.
    if not e.free_symbols:
        return repr(float(e))
    return sp.ccode(e.evalf(17) if e.atoms(sp.NumberSymbol) else e)


def _link(ln) -> dict:
    return {
        "type": "link", "name": ln.name, "coordinate": str(ln.angle), "proximal": ln.proximal,
        "points": [{"name": ln.distal, "along": _expr(ln.length), "across": "0"}],
        "com": {"along": _expr(ln.com_offset), "across": "0"},
        "mass": _expr(ln.mass), "inertia": _expr(ln.inertia),
    }


def _slider(sl: Slider) -> dict:
    return {
        "type": "slider", "name": sl.name, "coordinate": str(sl.displacement), "origin": sl.origin,
        "direction": _expr(sl.direction),
        "points": [{"name": sl.pin, "along": "0", "across": "0"}],
        "com": {"along": "0", "across": "0"},
        "mass": _expr(sl.mass), "inertia": "0",
    }


def _solver(s, mode_index: int) -> dict:
    if isinstance(s, RRRDyad):
        return {"type": "RRR", "links": [s.link_a, s.link_b], "mode": mode_index}
    if isinstance(s, RRPDyad):
        return {"type": "RRP", "link": s.link, "slider": s.slider, "mode": mode_index}
    raise TypeError(f"no meta.json schema for solver {type(s).__name__}")


def geometry(mech: Mechanism) -> dict:
    return {
        "name": mech.name,
        "gravity": {"parameter": str(mech.gravity), "direction": [0, -1]},
        # Solver j takes its branch from sign mode_symbols[solvers[j].mode].
        "mode": {"symbols": [str(m) for m in mech.mode_symbols]},
        "ground": [{"name": g.name, "x": _expr(g.x), "y": _expr(g.y)} for g in mech.ground],
        "bodies": [_slider(ln) if isinstance(ln, Slider) else _link(ln) for ln in mech.links],
        "loops": [{"a": lp.a, "b": lp.b} for lp in mech.loops],
        "solvers": [_solver(s, j if len(mech.mode_symbols) > 1 else 0) for j, s in enumerate(mech.solvers)],
    }
