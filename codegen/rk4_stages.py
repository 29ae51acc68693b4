"""An RK4 step emitted as a loop over the library's own bodies, not unrolled.

Unrolled, the four stages of a step are four copies of the forward
dynamics, and CasADi's algorithmic differentiation through them is the
largest body of every library: the five-bar's RK4-step Jacobian was 131 KB
of x86-64 text in the flat form and 465 KB in the bounded-stack form, more
than half of the library and of its compile time, and 194 KB of flash on a
Cortex-M4.  Emitted as a loop, the C calls the forward-dynamics body at
each stage (and, for the Jacobian, the forward-dynamics Jacobian body) -
the same bodies the library exports - and applies the RK4 weights and the
chain rule itself:

    x_s   = x + c_s h k_{s-1},                   c = (0, 1/2, 1/2, 1)
    k_s   = [dq_s, ddq(q_s, dq_s, tau)]
    S_s   = dk_s/dx_s (E + c_s h S_{s-1}) + [0 | dk_s/dtau]
    x_next = x + h/6 (k_1 + 2 k_2 + 2 k_3 + k_4),  J = E + h/6 (S_1 + 2 S_2 + 2 S_3 + S_4)

with E = [I 0] (d x / d[x, tau]) and dk_s/dx_s = [[0 I], [ddq_q ddq_dq]].
The loop does what the unrolled step did per stage: a coordinate beyond
``STAGE_BOUND`` is replaced by 0 before any sine sees it, and the stage's
guard is the forward dynamics' guard with the bound margin (bound -
max |q_s|) inserted before the singularity measure, so the elementwise
minimum over the stages is the step's guard.  The full SX step
(``Exported.casadi``) stays the definition CasADi users get (``casadi/``).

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
    """How to emit an exported RK4 step as a loop over the library's own
    forward-dynamics body (and, for the Jacobian, its Jacobian body)."""

    fd: ca.Function          # (p, sigma, q, dq, tau) -> ddq, guard, inertia_guard
    fd_jacobian: ca.Function | None  # (p, sigma, q, dq, tau) -> d ddq/d[q, dq, tau], guard, inertia_guard
    nq: int
    bound: float             # |q| beyond which a stage is refused

    @property
    def jacobian(self) -> bool:
        return self.fd_jacobian is not None

    @property
    def nx(self) -> int:
        return 2 * self.nq

    @property
    def n_margins(self) -> int:
        """Closure margins in the forward dynamics' guard (its last entry is
        the singularity measure)."""
        return int(self.fd.numel_out(1)) - 1

    def bodies(self) -> list[ca.Function]:
        return [self.fd] + ([self.fd_jacobian] if self.jacobian else [])

    def scratch(self) -> list[tuple[str, int]]:
        """The loop's own arrays, in order: (name, length).  The flat form
        keeps them on its stack; the bounded-stack form in the caller's
        work vector after the bodies' own values.  ``g`` is the forward
        dynamics' guard, ``gs`` the stage's (the bound margin inserted)."""
        n, nx, nz = self.nq, self.nx, 3 * self.nq
        ng = self.n_margins + 2
        parts = [("xs", nx), ("qs", n), ("k", nx), ("acc", nx), ("g", ng - 1), ("gs", ng), ("gmin", ng),
                 ("ig", n + 1), ("igmin", n + 1)]
        if self.jacobian:
            parts += [("jf", n * nz), ("dxc", nx), ("sp", nx * nz), ("sn", nx * nz), ("jacc", nx * nz)]
        return parts

    def scratch_length(self) -> int:
        return sum(n for _, n in self.scratch())

    def step_scratch(self) -> list[tuple[str, int]]:
        """The arrays of a control step's RK4 tail (its first stage comes
        from the controller's body): the start state x0 = [q, dq], then the
        loop's own."""
        return [("x0", self.nx), *self.scratch()]
