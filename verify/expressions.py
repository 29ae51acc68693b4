"""Evaluate the geometry expressions of meta.json without ``eval``.

docs/contract.md allows a bare parameter name, a number, ``+ - * /``, unary
minus and parentheses.  Anything else (calls, attributes, powers, names that
are not parameters) is refused with the offending text, so a meta.json from
an untrusted or newer generator can never run code here.
"""

from __future__ import annotations

import ast
import math
from typing import Mapping


class ExpressionError(ValueError):
    """A geometry expression is outside the meta.json schema or names an
    unknown parameter."""


_BINOPS = {ast.Add: lambda a, b: a + b, ast.Sub: lambda a, b: a - b,
           ast.Mult: lambda a, b: a * b, ast.Div: lambda a, b: a / b}


def evaluate(text: str, values: Mapping[str, float], where: str = "expression") -> float:
    """Value of ``text`` with parameter values ``values`` (name -> float).

    ``where`` names the meta.json field in error messages.
    """
    if not isinstance(text, str):
        raise ExpressionError(f"{where}: expected an expression string, got {type(text).__name__} {text!r}")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise ExpressionError(f"{where}: cannot parse {text!r}: {exc.msg}") from None

    def ev(node) -> float:
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.Constant) and type(node.value) in (int, float):
            return float(node.value)
        if isinstance(node, ast.Name):
            if node.id not in values:
                raise ExpressionError(f"{where}: {text!r} names {node.id!r}, which is not a parameter")
            return float(values[node.id])
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            v = ev(node.operand)
            return -v if isinstance(node.op, ast.USub) else v
        if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
            a, b = ev(node.left), ev(node.right)
            if isinstance(node.op, ast.Div) and b == 0:
                raise ExpressionError(f"{where}: {text!r} divides by zero")
            return _BINOPS[type(node.op)](a, b)
        raise ExpressionError(f"{where}: {text!r} uses {ast.dump(node)[:40]}..., outside the schema "
                              "(names, numbers, + - * /, unary minus, parentheses)")

    out = ev(tree)
    if not math.isfinite(out):
        raise ExpressionError(f"{where}: {text!r} evaluates to {out}")
    return out


def names_in(text: str) -> set[str]:
    """The parameter names an expression mentions (for dependency checks)."""
    return {n.id for n in ast.walk(ast.parse(text.strip(), mode="eval")) if isinstance(n, ast.Name)}
