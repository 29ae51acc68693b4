"""Point positions of any generated mechanism, from meta.json's ``mechanism``.

The generator records the geometry as expression strings over the parameter
names (docs/contract.md, "mechanism").  This module evaluates them for one
parameter vector and places every named point for given coordinates
(independent then dependent, as the library stores them), vectorised over
any number of configurations.  It needs numpy only: the workspace check
uses it for the singularity measure, and a figure can use it to draw the
machine.
"""

from __future__ import annotations

import ast
import operator

import numpy as np

_OPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv}


def evaluate(expr: str, values: dict[str, float]) -> float:
    """Value of a meta.json expression: numbers, parameter names, + - * / and parentheses.

    Anything else raises ValueError (the schema allows nothing else, and
    ``eval`` on a file's text would run whatever it says)."""

    def ev(node):
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) and not isinstance(node.value,
                                                                                                     bool):
            return float(node.value)
        if isinstance(node, ast.Name):
            if node.id not in values:
                raise ValueError(f"geometry expression {expr!r}: unknown name {node.id!r}")
            return float(values[node.id])
        if isinstance(node, ast.BinOp) and type(node.op) in _OPS:
            return _OPS[type(node.op)](ev(node.left), ev(node.right))
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            v = ev(node.operand)
            return -v if isinstance(node.op, ast.USub) else v
        raise ValueError(f"geometry expression {expr!r}: {ast.dump(node)} is outside the schema (+ - * /)")

    return ev(ast.parse(str(expr), mode="eval"))


class Geometry:
    """One mechanism's geometry at one parameter vector.

    Parameters
    ----------
    meta : dict
        The library's meta.json (needs ``mechanism``, ``parameters``,
        ``q_ind`` and ``q_dep``).
    p : array_like, shape (np,)
        Parameters in storage order [SI].
    """

    def __init__(self, meta: dict, p):
        if "mechanism" not in meta:
            raise ValueError("meta.json has no 'mechanism' record (regenerate with `make derive`)")
        self.mech = meta["mechanism"]
        names = [s["name"] for s in meta["parameters"]]
        p = np.asarray(p, dtype=float)
        if p.shape != (len(names),):
            raise ValueError(f"p must have shape ({len(names)},), got {p.shape}")
        self.values = dict(zip(names, p.tolist()))
        self.coords = list(meta["q_ind"]) + list(meta["q_dep"])
        self.nq, self.ndep = len(meta["q_ind"]), len(meta["q_dep"])
        self.index = {c: i for i, c in enumerate(self.coords)}
        ev = lambda e: evaluate(e, self.values)  # noqa: E731
        self.ground = {g["name"]: (ev(g["x"]), ev(g["y"])) for g in self.mech["ground"]}
        self.bodies = []
        for b in self.mech["bodies"]:
            pts = [(pt["name"], ev(pt["along"]), ev(pt["across"])) for pt in b["points"]]
            com = (ev(b["com"]["along"]), ev(b["com"]["across"]))
            if b["type"] == "link":
                self.bodies.append(("link", b["name"], self.index[b["coordinate"]], b["proximal"], pts, com))
            elif b["type"] == "slider":
                self.bodies.append(("slider", b["name"], self.index[b["coordinate"]], b["origin"],
                                    pts, ev(b["direction"])))
            else:
                raise ValueError(f"unknown body type {b['type']!r} in meta.json")

    def points(self, q_all) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Every named point (ground, joints, and each body's ``<name>.com``) [m].

        ``q_all`` has shape (..., nq + ndep): independent then dependent
        coordinates [rad; m for a slider].  Complex input is allowed (the
        complex-step derivative below relies on it)."""
        q = np.asarray(q_all)
        if q.shape[-1] != len(self.coords):
            raise ValueError(f"q_all must end in {len(self.coords)} coordinates, got shape {q.shape}")
        zero = np.zeros(q.shape[:-1], dtype=q.dtype)
        pts = {k: (zero + x, zero + y) for k, (x, y) in self.ground.items()}
        for kind, name, j, base, body_pts, extra in self.bodies:
            ox, oy = pts[base]
            if kind == "link":
                c, s = np.cos(q[..., j]), np.sin(q[..., j])
                for pname, along, across in body_pts:
                    pts[pname] = (ox + along * c - across * s, oy + along * s + across * c)
                pts[f"{name}.com"] = (ox + extra[0] * c - extra[1] * s, oy + extra[0] * s + extra[1] * c)
            else:  # a slider's block translates along its line and does not rotate
                d = q[..., j]
                bx, by = ox + d * np.cos(extra), oy + d * np.sin(extra)
                for pname, _, _ in body_pts:
                    pts[pname] = (bx, by)
                pts[f"{name}.com"] = (bx, by)
        return pts

    def loop_residual(self, q_all) -> np.ndarray:
        """Loop-closure residuals, shape (..., 2 nloops) [m]; 0 on the manifold."""
        pts = self.points(q_all)
        res = []
        for lp in self.mech["loops"]:
            (ax, ay), (bx, by) = pts[lp["a"]], pts[lp["b"]]
            res += [ax - bx, ay - by]
        return np.stack(res, axis=-1)

    def dependent_jacobian(self, q_all) -> np.ndarray:
        """d(residual)/d(q_dep), shape (..., 2 nloops, ndep), by complex step
        (exact to round-off: positions are analytic in the coordinates)."""
        q = np.asarray(q_all, dtype=float)
        h = 1e-30
        cols = []
        for k in range(self.nq, self.nq + self.ndep):
            qc = q.astype(complex)
            qc[..., k] += 1j * h
            cols.append(self.loop_residual(qc).imag / h)
        return np.stack(cols, axis=-1)

    def singularity_measure(self, q_all) -> np.ndarray:
        """|det J_dep| / product of J_dep's column norms, shape (...,).

        1 for orthogonal columns, 0 at a singular configuration: the quantity
        the library compares with ``singularity_tol`` (for the five-bar,
        |sin(q4 - q3)|)."""
        J = self.dependent_jacobian(q_all)
        norms = np.prod(np.linalg.norm(J, axis=-2), axis=-1)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.abs(np.linalg.det(J)) / norms
