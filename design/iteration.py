"""IPOPT's iteration callback for the design tools: ``report(k, f)`` after
each iteration (k from 1).  It only reads the iterate and returns 0 (go
on), so a solve is the same with or without it."""

from __future__ import annotations

import casadi as ca


class IterationCallback(ca.Callback):
    """Pass as ``nlpsol``'s ``iteration_callback`` and keep it alive until the solve ends."""

    def __init__(self, nx: int, ng: int, report):
        ca.Callback.__init__(self)
        self.nx, self.ng, self.report, self.k = nx, ng, report, 0
        self.construct("design_progress", {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        name = ca.nlpsol_out(i)
        if name == "f":
            return ca.Sparsity.scalar()
        if name in ("x", "lam_x"):
            return ca.Sparsity.dense(self.nx)
        if name in ("g", "lam_g"):
            return ca.Sparsity.dense(self.ng)
        return ca.Sparsity(0, 0)

    def eval(self, arg):
        self.k += 1
        self.report(self.k, float(arg[ca.nlpsol_out().index("f")]))
        return [0]
