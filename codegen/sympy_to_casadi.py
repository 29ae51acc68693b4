"""Explicit SymPy -> CasADi SX converter.

Only the node types the derivation produces are accepted; anything else
raises :class:`UnsupportedExpression` naming the node, so a new construct in
``derive/`` cannot slip into the C as something silently different.
Conversion is memoised on the SymPy node: SymPy shares identical subtrees,
so each distinct subexpression becomes one SX node and CasADi's code
generator emits it once.
"""

from __future__ import annotations

import casadi as ca
import sympy as sp


class UnsupportedExpression(TypeError):
    """A SymPy node has no explicit CasADi counterpart here."""


_UNARY = {
    sp.sin: ca.sin,
    sp.cos: ca.cos,
    sp.tan: ca.tan,
    sp.exp: ca.exp,
    sp.Abs: ca.fabs,
}


def _sqrt(x):
    # A square root in the closed form is of a loop-closure margin, negative
    # where the loop cannot close; the guard reports that margin and the C
    # layer refuses the call.  Clamping keeps libm from ever seeing a
    # negative argument, which would set errno (EDOM), global state on
    # newlib.  For x >= 0 the result is bit for bit sqrt(x).
    return ca.sqrt(ca.fmax(x, 0))


class Converter:
    """Convert SymPy expressions to SX given values for their free symbols.

    Parameters
    ----------
    symbols : dict Symbol -> SX
        Value of every free symbol that may appear.  A symbol missing from
        the dict raises :class:`UnsupportedExpression`.
    """

    def __init__(self, symbols: dict):
        self._memo: dict = dict(symbols)

    def bind(self, symbol: sp.Symbol, value) -> None:
        """Give ``symbol`` a value (an SX built from already-bound symbols)."""
        self._memo[symbol] = value

    def __call__(self, expr):
        if isinstance(expr, sp.MatrixBase):
            rows, cols = expr.shape
            out = ca.SX(rows, cols)
            for i in range(rows):
                for j in range(cols):
                    out[i, j] = self(expr[i, j])
            return out
        return self._convert(sp.sympify(expr))

    def _convert(self, e):
        hit = self._memo.get(e)
        if hit is not None:
            return hit
        out = self._node(e)
        self._memo[e] = out
        return out

    def _node(self, e):
        if e.is_Symbol:
            raise UnsupportedExpression(f"free symbol {e} has no bound value")
        if e.is_Integer or e.is_Rational or e.is_Float:
            return ca.SX(float(e))
        if e is sp.pi:
            return ca.SX(float(sp.pi))
        if e.is_Add:
            terms = [self._convert(a) for a in e.args]
            acc = terms[0]
            for t in terms[1:]:
                acc = acc + t
            return acc
        if e.is_Mul:
            return self._mul(e)
        if e.is_Pow:
            return self._pow(e.base, e.exp)
        if isinstance(e, sp.atan2):
            return ca.atan2(self._convert(e.args[0]), self._convert(e.args[1]))
        fn = _UNARY.get(type(e))
        if fn is not None:
            return fn(self._convert(e.args[0]))
        raise UnsupportedExpression(f"no CasADi conversion for {type(e).__name__}: {e}")

    def _mul(self, e):
        # Reciprocals are ordinary memoised factors: a quotient by the same
        # determinant appears dozens of times in D, C and G, and one division
        # plus multiplications is several times cheaper than a division each
        # (at the cost of one extra rounding per use).
        factors = [self._convert(a) for a in e.args]
        acc = factors[0]
        for t in factors[1:]:
            acc = acc * t
        return acc

    def _pow(self, base, exp):
        b = self._convert(base)
        if exp.is_Integer:
            n = int(exp)
            if n == 0:
                return ca.SX(1.0)
            if n < 0:
                return 1 / self._pow(base, -exp)
            if n == 1:
                return b
            if n == 2:
                return b * b
            if n <= 4:
                half = self._pow(base, sp.Integer(n // 2))
                return half * half * (b if n % 2 else 1)
            return ca.constpow(b, n)
        if exp == sp.Rational(1, 2):
            return _sqrt(b)
        if exp == sp.Rational(-1, 2):
            return 1 / _sqrt(b)
        if exp == sp.Rational(3, 2):
            return b * _sqrt(b)
        raise UnsupportedExpression(f"no CasADi conversion for power {base}**{exp}")
