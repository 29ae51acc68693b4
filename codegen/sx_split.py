"""Split a wide SX body into a chain of helper functions to bound its stack.

A body's frame follows the number of values live at once (8 B each for a
double on a Cortex-M4, ``codegen/sx_schedule.py``).  Here the scheduled
order is cut into consecutive *parts*, each printed as a ``static``
non-inlined function ``void <body>_pN(arg, res, x)``; the body itself only
declares ``x`` and calls the parts in turn.  What a part needs from an
earlier part arrives one of two ways:

- *recomputed*: a value whose whole cone down to the inputs is at most
  ``recompute_ops`` operations (input reads, constants, sin/cos of an input)
  is computed again inside every part that reads it.  The function boundary
  is what makes this stick: in one function GCC would merge the copies back
  into one long-lived value.
- *passed*: any other value is written to a slot of ``x`` (the body's
  array) by the part that makes it and read back where it is used.  Slots
  are reused once a value's last reading part has run.

The worst stack is then the body's frame (``x`` and the calls) plus the
largest part's frame, instead of one frame holding everything.  Cuts are
chosen greedily over the schedule: a part is closed when its own live
values (its computed ones, its recomputed ones and the passed ones it has
read) would exceed ``budget``.  Every operation keeps CasADi's text and
operand order, and a recomputation repeats the same operations on the same
operands, so the results stay bit-identical (``tests/test_emit_split.py``).

Splitting cannot go below what the passed values need at one cut: a value
with a large cone that many later terms read (the dependent angles, the
velocity map, the inertia terms) is passed, and costs its slot for as long
as it is read.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from . import sx_schedule
from .sx_algorithm import Algorithm, Node


@dataclass(frozen=True)
class SlotStore:
    """``x[slot] = node`` (duck-types :class:`sx_algorithm.Store`)."""

    slot: int
    node: int

    def text(self, name: str) -> str:
        return f"x[{self.slot}]={name};"


@dataclass(frozen=True)
class Part:
    alg: Algorithm          # the part's own graph: passed values are leaves reading x[slot]
    seq: list               # its order


@dataclass(frozen=True)
class Split:
    parts: tuple
    slots: int              # length of x


def _cone_ops(alg: Algorithm, cap: int = 64) -> list[int]:
    """Operations (leaves left out) in each node's cone; ``cap + 1`` for any
    larger cone, which keeps this linear."""
    cones: list = []
    for i, n in enumerate(alg.nodes):
        if n.is_leaf:
            cones.append(frozenset())
        elif any(cones[a] is None for a in n.args):
            cones.append(None)
        else:
            s = {i}.union(*(cones[a] for a in n.args))
            cones.append(frozenset(s) if len(s) <= cap else None)
    return [cap + 1 if c is None else len(c) for c in cones]


class _Builder:
    """Builds the graph of one part from a set of scheduled nodes."""

    def __init__(self, alg: Algorithm, cheap: list[bool]):
        self.alg = alg
        self.cheap = cheap
        self.stores_of: dict[int, list] = {}
        for s in alg.stores:
            self.stores_of.setdefault(s.node, []).append(s)
        self.users = alg.uses()

    def build(self, seg: list[int], later: set[int] | None, slot_of: dict[int, int] | None):
        """The part computing ``seg`` (in order).  ``later``: nodes of later
        parts (None: every node after ``seg`` is later); ``slot_of`` maps a
        passed value to its slot (None: slot 0 for all, to size a draft).
        Returns (Algorithm, order of its nodes, values it must pass on)."""
        alg = self.alg
        inseg = set(seg)
        nodes: list[Node] = []
        where: dict[int, int] = {}

        def pull(i: int) -> int:
            """Local index of original node i, recomputing or reading x as needed."""
            if i in where:
                return where[i]
            n = alg.nodes[i]
            if i in inseg or self.cheap[i]:
                args = tuple(pull(a) for a in n.args)
                nodes.append(Node(n.op, args, n.pieces))
            else:
                k = 0 if slot_of is None else slot_of[i]
                nodes.append(Node(ca.OP_INPUT, (), (f"x[{k}]",)))
            where[i] = len(nodes) - 1
            return where[i]

        for i in seg:
            pull(i)
        stores: list = []
        passed = []
        for i in seg:
            for s in self.stores_of.get(i, ()):
                stores.append(type(s)(s.out, s.nz, where[i]))
            if self.cheap[i]:
                continue
            out = [u for u in self.users[i] if u not in inseg and (later is None or u in later)]
            if out:
                passed.append(i)
                k = 0 if slot_of is None else slot_of[i]
                stores.append(SlotStore(k, where[i]))
        part = Algorithm(tuple(nodes), tuple(stores)).pruned()
        return part, passed


def split(alg: Algorithm, seq: list[int], budget: int, recompute_ops: int = 1) -> Split | None:
    """Cut ``alg`` (run in ``seq``) into parts of at most about ``budget``
    live values each; None when the whole body already fits."""
    if sx_schedule.live_count(alg, seq) <= budget:
        return None
    sizes = _cone_ops(alg)
    cheap = [s <= recompute_ops for s in sizes]
    b = _Builder(alg, cheap)
    segs: list[list[int]] = []
    cur: list[int] = []
    for i in seq:
        trial = cur + [i]
        part, _ = b.build(trial, None, None)
        if cur and sx_schedule.live_count(part, list(range(len(part.nodes)))) > budget:
            segs.append(cur)
            cur = [i]
        else:
            cur = trial
    segs.append(cur)
    if len(segs) == 1:
        return None

    # which part each node runs in, then each passed value's span of parts
    part_of = {i: k for k, s in enumerate(segs) for i in s}
    users = alg.uses()
    spans = []
    for k, s in enumerate(segs):
        for i in s:
            if cheap[i]:
                continue
            last = max((part_of[u] for u in users[i] if part_of[u] != k), default=None)
            if last is not None:
                spans.append((k, last, i))
    # interval colouring over parts (closed spans: a slot read and written in
    # the same part would depend on the part's order)
    free_at: list[int] = []          # slot -> first part it is free again
    slot_of: dict[int, int] = {}
    for start, end, i in sorted(spans):
        for k, f in enumerate(free_at):
            if f <= start:
                slot_of[i] = k
                free_at[k] = end + 1
                break
        else:
            slot_of[i] = len(free_at)
            free_at.append(end + 1)
    parts = []
    for k, s in enumerate(segs):
        later = {i for t in segs[k + 1:] for i in t}
        part, _ = b.build(s, later, slot_of)
        parts.append(Part(part, sx_schedule.order(part)))
    return Split(tuple(parts), max(len(free_at), 1))


NOINLINE = ("#if defined(__GNUC__)\n#define HMGEN_NOINLINE __attribute__((noinline))\n#else\n"
            "#define HMGEN_NOINLINE\n#endif\n")


def render(body: str, sp: Split) -> tuple[list[str], list[str]]:
    """(helper definitions to print before the body, the body's statements)."""
    helpers = []
    for k, p in enumerate(sp.parts):
        lines, _ = sx_schedule.render(p.alg, p.seq)
        helpers.append(f"static HMGEN_NOINLINE void {body}_p{k}(const casadi_real** arg, casadi_real** res, "
                       f"casadi_real* x) {{")
        helpers.append("  (void)arg; (void)res; (void)x;")    # a part may not read or write each
        helpers += lines
        helpers.append("}")
        helpers.append("")
    calls = [f"  casadi_real x[{sp.slots}];"]
    calls += [f"  {body}_p{k}(arg, res, x);" for k in range(len(sp.parts))]
    return helpers, calls
