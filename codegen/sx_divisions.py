"""Shared reciprocals: x/d and y/d become r = 1/d, x*r, y*r.

A division costs several multiplications (x86-64: ~4x the latency and a
fraction of the throughput; a Cortex-M4 without a double FPU: libgcc's
``__aeabi_ddiv`` against ``__aeabi_dmul``), and the dynamics bodies divide
by the same few denominators many times (the five-bar's inverse dynamics:
23 divisions by 6 values).  CasADi folds ``x*(1/d)`` back into ``x/d`` when
it builds an expression, so the rewrite is done here, on the algorithm
read back from its C, just before printing.

Where both e and e^2 are shared denominators, 1/e^2 is formed as (1/e)^2.
It changes bits: x*(1/d) is x/d rounded twice, so each rewritten division
moves by up to about one unit in the last place.  The pass is optional
(``casadi_emit.emit(..., shared_reciprocals=...)``).
"""

from __future__ import annotations

import casadi as ca

from .sx_algorithm import Algorithm, Node, Store

_INV = ("(1./", ")")
_MUL = ("(", "*", ")")


def shared_reciprocals(alg: Algorithm, min_uses: int = 2) -> tuple[Algorithm, int]:
    """The algorithm with every denominator used ``min_uses`` times or more
    (counting an existing ``1./d``) inverted once; returns it and the number
    of divisions replaced by multiplications."""
    nodes = alg.nodes
    divisions: dict[int, int] = {}
    inverse: dict[int, int] = {}
    for i, n in enumerate(nodes):
        if n.op == ca.OP_DIV:
            divisions[n.args[1]] = divisions.get(n.args[1], 0) + 1
        elif n.op == ca.OP_INV and n.args[0] not in inverse:
            inverse[n.args[0]] = i
    shared = {d for d, k in divisions.items() if k + (d in inverse) >= min_uses}
    if not shared:
        return alg, 0

    new: list[Node] = []
    where: dict[int, int] = {}       # old index -> new index
    recip: dict[int, int] = {}       # denominator (new index) -> its reciprocal (new index)
    moved = {inverse[d] for d in shared if d in inverse}
    replaced = 0
    for i, n in enumerate(nodes):
        if i in moved:
            continue                  # placed right after its denominator
        args = tuple(where[a] for a in n.args)
        if n.op == ca.OP_DIV and n.args[1] in shared:
            new.append(Node(ca.OP_MUL, (args[0], recip[args[1]]), _MUL))
            replaced += 1
        else:
            new.append(Node(n.op, args, n.pieces))
        where[i] = len(new) - 1
        if i in shared:
            base = n.args[0] if n.op == ca.OP_SQ else None
            if base is not None and where[base] in recip:
                # 1/e^2 as (1/e)^2 when 1/e is at hand: one division fewer
                new.append(Node(ca.OP_SQ, (recip[where[base]],), n.pieces))
            else:
                # reuse CasADi's own 1./d (same text) where it printed one
                pieces = nodes[inverse[i]].pieces if i in inverse else _INV
                new.append(Node(ca.OP_INV, (where[i],), pieces))
            recip[where[i]] = len(new) - 1
            if i in inverse:
                where[inverse[i]] = len(new) - 1
    stores = tuple(Store(s.out, s.nz, where[s.node]) for s in alg.stores)
    return Algorithm(tuple(new), stores).pruned(), replaced


def operation_mix(alg: Algorithm) -> dict[str, int]:
    """How many of each operation the body runs (input reads and constants
    left out), for pricing it with measured per-operation costs."""
    names = {getattr(ca, k): k[3:].lower() for k in dir(ca) if k.startswith("OP_")}
    mix: dict[str, int] = {}
    for n in alg.nodes:
        if n.op in (ca.OP_INPUT, ca.OP_CONST):
            continue
        key = names.get(n.op, str(n.op))
        mix[key] = mix.get(key, 0) + 1
    return dict(sorted(mix.items()))
