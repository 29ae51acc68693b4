"""The derived model as Python ``casadi.Function`` objects.

The same CasADi bodies the C library is generated from (built by
:func:`codegen.declarations.build`), without the C layer: for optimisers
(IPOPT through ``casadi.nlpsol``), algorithmic differentiation and
embedding in CasADi-based tools (acados, rockit).

>>> m = casadi_model("fivebar")
>>> f = m.function("inverse_dynamics")      # (p, mode, q, dq, ddq) -> tau
>>> f(p, m.sigma(+1), q, dq, ddq)

Every Function takes the mode as ``sigma``, one sign per independent
assembly mode (what the C layer derives from its int ``mode``: for one
dyad sigma = mode; for several, bit j of mode set puts dyad j on its -1
branch, see :meth:`CasadiModel.sigma`).  Outputs are the C function's
outputs without the ``guard`` vector; :meth:`CasadiModel.raw` gives the
body with its guard (loop-closure margins and singularity measure; for
forward dynamics also the inertia guard), which the C layer checks before
it writes any output - the Python Functions do not check it, so a caller
evaluating outside the workspace gets NaN or a wrong branch, not an error.
``sliding_mode`` is left out: its body is only the model part of the law,
the C layer adds the switching term (``raw("sliding_mode")`` has it).
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from functools import lru_cache

import casadi as ca

from hmgen.derive.mechanisms import REGISTRY
from hmgen.derive.model import derive_model

from . import declarations

# outputs of the generated bodies that only the C layer's checks read
GUARD_OUTPUTS = ("guard", "inertia_guard", "s")


class UnknownFunctionError(KeyError):
    """No exported function of that name (names the mechanism and the choices)."""


@dataclass(frozen=True)
class CasadiModel:
    mechanism: str
    nq: int
    nmodes: int
    functions: dict   # short name -> casadi.Function without guard outputs
    raws: dict        # short name -> the generated body (with its guard)

    def function(self, name: str) -> ca.Function:
        try:
            return self.functions[name]
        except KeyError:
            raise UnknownFunctionError(f"{self.mechanism} has no function {name!r}; "
                                       f"choose from {', '.join(sorted(self.functions))}") from None

    def raw(self, name: str) -> ca.Function:
        self.function(name)
        return self.raws[name]

    def sigma(self, mode: int) -> list[float]:
        """The sign vector of the C library's int ``mode``."""
        if self.nmodes == 1:
            if mode not in (1, -1):
                raise ValueError(f"{self.mechanism}: mode must be +1 or -1, got {mode}")
            return [float(mode)]
        if not 0 <= mode < 2 ** self.nmodes:
            raise ValueError(f"{self.mechanism}: mode must be a bit mask in [0, {2 ** self.nmodes}), got {mode}")
        return [-1.0 if (mode >> j) & 1 else 1.0 for j in range(self.nmodes)]


def _without_guard(short: str, body: ca.Function, out_names) -> ca.Function:
    ins = [ca.SX.sym(body.name_in(i), body.sparsity_in(i)) for i in range(body.n_in())]
    outs = body.call(ins)  # a list even for one output (body(*ins) would return the bare SX)
    keep = [i for i in range(body.n_out()) if body.name_out(i) not in GUARD_OUTPUTS]
    return ca.Function(short, ins, [outs[i] for i in keep], [body.name_in(i) for i in range(body.n_in())],
                       list(out_names))


def functions_of(exported, prefix: str) -> dict:
    """short name -> Function without guard outputs, for every exported
    function but sliding mode (the C adds its switching term)."""
    funcs = {}
    for e in exported:
        if e.kind == "sliding_mode":
            continue
        short = e.name.removeprefix(prefix + "_")
        funcs[short] = _without_guard(short, e.casadi, [a.name for a in e.outputs])
    return funcs


@lru_cache(maxsize=None)
def casadi_model(mechanism: str = "fivebar") -> CasadiModel:
    """Derive ``mechanism`` (a name of derive.mechanisms.REGISTRY) and build
    its Functions; cached per process (the seven-bar takes ~25 s)."""
    if mechanism not in REGISTRY:
        raise UnknownFunctionError(f"unknown mechanism {mechanism!r}; choose from {', '.join(REGISTRY)}")
    mod, attr = REGISTRY[mechanism].split(":")
    mech = getattr(importlib.import_module(mod), attr)
    exported = declarations.casadi_interop(declarations.build(derive_model(mech), mechanism))
    raws = {e.name.removeprefix(mechanism + "_"): e.casadi for e in exported}
    funcs = functions_of(exported, mechanism)
    return CasadiModel(mechanism, len(mech.q_ind), len(mech.mode_symbols), funcs, raws)
