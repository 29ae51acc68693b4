"""An RK4 step emitted as a loop over one stage body, not as one unrolled body.

Unrolled, the four stages of a step are four copies of the forward
dynamics, and CasADi's algorithmic differentiation through them is the
largest body of every library: the five-bar's RK4-step Jacobian was 131 KB
of x86-64 text in the flat form and 465 KB in the bounded-stack form, more
than half of the library and of its compile time, and more flash than many
Cortex-M parts have.  Emitted as a loop, the C calls one *stage body* four
times - the state derivative k = [dq, ddq] at a stage state (and, for the
Jacobian, dk/d[x, tau]) - and applies the RK4 weights and the chain rule
itself:

    x_s   = x + c_s h k_{s-1},                   c = (0, 1/2, 1/2, 1)
    S_s   = dk_s/d[x_s, tau] . (E + c_s h S_{s-1}) + [0 | dk_s/dtau]
    x_next = x + h/6 (k_1 + 2 k_2 + 2 k_3 + k_4),  J = E + h/6 (S_1 + 2 S_2 + 2 S_3 + S_4)

with E = [I 0] (d x / d[x, tau]).  The stage body carries what the
unrolled step did per stage: the coordinates beyond ``STAGE_BOUND`` are
replaced by 0 before any sine sees them, and its guard is the forward
dynamics' guard with the stage's bound margin inserted before the
singularity measure, so the loop's elementwise minimum over the stages is
the step's guard.  The full SX step (``Exported.casadi``) stays the
definition: it is what CasADi users get (``casadi/``) and what the gate's
reference is compared with through the C.

Python decides the layout here; the template (``library.c.jinja``) only
prints the loop.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

# The classical RK4 tableau: stage offsets and weights (the step divides by 6).
OFFSETS = ("0.0", "0.5", "0.5", "1.0")
WEIGHTS = ("1.0", "2.0", "2.0", "1.0")


@dataclass(frozen=True)
class Stages:
    """How to emit an exported RK4 step as a loop over ``body``."""

    body: ca.Function   # (p, sigma, x_s, tau) -> k, [dk/d[x_s, tau]], guard, inertia_guard
    jacobian: bool
    nx: int             # state length 2 NQ
    nu: int             # torque length NQ

    @property
    def name(self) -> str:
        return self.body.name()

    def scratch(self) -> list[tuple[str, int]]:
        """The loop's own arrays, in order: (name, length).  The flat form
        keeps them on its stack; the bounded-stack form in the caller's
        work vector after the stage body's own values."""
        ng = int(self.body.numel_out(self.body.n_out() - 2))
        ni = int(self.body.numel_out(self.body.n_out() - 1))
        nx, nz = self.nx, self.nx + self.nu
        parts = [("xs", nx), ("k", nx), ("acc", nx), ("g", ng), ("gmin", ng), ("ig", ni), ("igmin", ni)]
        if self.jacobian:
            parts += [("jk", nx * nz), ("sp", nx * nz), ("sn", nx * nz), ("jacc", nx * nz)]
        return parts

    def scratch_length(self) -> int:
        return sum(n for _, n in self.scratch())

    def step_scratch(self) -> list[tuple[str, int]]:
        """The arrays of a control step's RK4 tail (its first stage comes
        from the controller's body): the start state x0 = [q, dq], then the
        loop's own."""
        return [("x0", self.nx), *self.scratch()]


def stage_bodies(name: str, p, sigma, tau, n: int, fd, bound: float, n_margins: int) -> tuple[Stages, Stages]:
    """The stage body of the RK4 step and of its Jacobian.  ``fd`` is the
    forward dynamics (p, sigma, q, dq, tau) -> ddq, guard, inertia_guard
    whose guard is [``n_margins`` closure margins, the singularity
    measure]."""
    xs = ca.SX.sym("xs", 2 * n)
    # libm would set errno on an infinite argument, and a NaN is as absurd
    q = ca.if_else(ca.fabs(xs[:n]) <= bound, xs[:n], 0)
    ddq, g, ig = fd(p, sigma, q, xs[n:], tau)
    k = ca.vertcat(xs[n:], ddq)
    guard = ca.vertcat(g[:n_margins], bound - ca.mmax(ca.fabs(xs[:n])), ca.fabs(g[n_margins]))
    ins, in_names = [p, sigma, xs, tau], ["p", "sigma", "xs", "tau"]
    plain = ca.Function(f"{name}_stage", ins, ca.cse([k, guard, ig]), in_names, ["k", "guard", "inertia_guard"])
    # dense: the loop indexes it as a full column-major matrix
    jk = ca.densify(ca.jacobian(k, ca.vertcat(xs, tau)))
    with_jacobian = ca.Function(f"{name}_stage_jacobian", ins, ca.cse([k, jk, guard, ig]), in_names,
                                ["k", "jk", "guard", "inertia_guard"])
    return Stages(plain, False, 2 * n, n), Stages(with_jacobian, True, 2 * n, n)
