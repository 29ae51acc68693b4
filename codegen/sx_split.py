"""Split a wide SX body into a chain of helper functions to bound its stack.

A body's frame follows the number of values live at once (8 B each for a
double on a Cortex-M4, ``codegen/sx_schedule.py``).  Here the scheduled
order is cut into consecutive *parts*, each printed as a ``static``
non-inlined function ``void <body>_pN(arg, res, x)``; the body itself only
declares ``x`` and calls the parts in turn.  What a part needs from an
earlier part arrives one of two ways:

- *recomputed*: a value whose cone, taken down to the inputs and to the
  passed values, is at most ``recompute_ops`` operations is computed again
  inside every part that reads it.  The function boundary is what makes
  this stick: in one function GCC would merge the copies back into one
  long-lived value.
- *passed*: any other value (an *anchor*) is written to a slot of ``x``
  (the body's array) by the part that makes it and read back where it is
  used.  Slots are reused once a value's last reading part has run.

The worst stack is then the body's frame (``x`` and the calls) plus the
largest part's frame, instead of one frame holding everything.  Cuts are
chosen greedily over the schedule: a part is closed when its own live
values (its computed ones, its recomputed ones and the passed ones it has
read) would exceed ``budget``.  Every operation keeps CasADi's text and
operand order, and a recomputation repeats the same operations on the same
operands, so the results stay bit-identical (``tests/codegen/test_emit_split.py``).

Splitting trades operations for stack, and only pays where the anchors at
a cut are few against the whole body's width: the five-bar's Jacobians
(157/186 values whole, 82/113 split, 3.3x/4.1x the operations) shrink,
while its sliding mode (65 whole, 72 split) would grow, because ``x`` and a
part's frame are not shared and each part saves its own registers.
:func:`split` declines a split above ``max_ratio`` of the whole width.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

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


def _cheap(alg: Algorithm, recompute_ops: int) -> list[bool]:
    """Which values a part recomputes rather than reads from ``x``.

    In order, each value's cone is taken down to the inputs and to the
    *anchors* before it; a value whose cone has more than ``recompute_ops``
    operations becomes an anchor itself (computed once, passed).  So a value
    just past an expensive one (a product of two sines of the dependent
    angles) is cheap again, relative to its anchors."""
    cones: list = []
    cheap: list[bool] = []
    for i, n in enumerate(alg.nodes):
        if n.is_leaf:
            cones.append(frozenset())
            cheap.append(True)
            continue
        s = {i}
        for a in n.args:
            if cheap[a]:
                s |= cones[a]
        ok = len(s) <= recompute_ops
        cheap.append(ok)
        cones.append(frozenset(s) if ok else frozenset())
    return cheap


class _Builder:
    """Builds the graph of one part from a set of scheduled nodes."""

    def __init__(self, alg: Algorithm, cheap: list[bool]):
        self.alg = alg
        self.cheap = cheap
        self.stores_of: dict[int, list] = {}
        for s in alg.stores:
            self.stores_of.setdefault(s.node, []).append(s)
        self.users = alg.uses()

    def build(self, seg: list[int], writes, slot_of: dict[int, int] | None):
        """The part computing ``seg`` (in order).  ``writes``: the values of
        ``seg`` later parts read from ``x`` (None: every anchor of ``seg``
        with a reader outside it, to size a draft); ``slot_of`` maps a
        passed value to its slot (None: slot 0 for all, for a draft).
        Returns the part's Algorithm and the anchors it reads from ``x``."""
        alg = self.alg
        inseg = set(seg)
        nodes: list[Node] = []
        where: dict[int, int] = {}
        reads: set[int] = set()

        def pull(i: int) -> int:
            if i in where:
                return where[i]
            n = alg.nodes[i]
            if i in inseg or self.cheap[i]:
                args = tuple(pull(a) for a in n.args)
                nodes.append(Node(n.op, args, n.pieces))
            else:
                reads.add(i)
                k = 0 if slot_of is None else slot_of[i]
                nodes.append(Node(ca.OP_INPUT, (), (f"x[{k}]",)))
            where[i] = len(nodes) - 1
            return where[i]

        for i in seg:
            pull(i)
        stores: list = []
        for i in seg:
            for s in self.stores_of.get(i, ()):
                stores.append(replace(s, node=where[i]))
            if self.cheap[i]:
                continue
            if (i in writes) if writes is not None else any(u not in inseg for u in self.users[i]):
                k = 0 if slot_of is None else slot_of[i]
                stores.append(SlotStore(k, where[i]))
        return Algorithm(tuple(nodes), tuple(stores)).pruned(), reads


def split(alg: Algorithm, seq: list[int], budget: int, recompute_ops: int = 30,
          max_ratio: float | None = 0.7) -> Split | None:
    """Cut ``alg`` (run in ``seq``) into parts of at most about ``budget``
    live values each.  None when the whole body already fits, or when the
    split would need more than ``max_ratio`` times the whole body's values
    (``x`` plus the largest part): a part's frame carries its own saved
    registers and the caller's ``x`` is not shared with it, so a split that
    saves little costs stack (measured: the five-bar's sliding mode at 72
    values against 65 whole grew by 64-128 B; its inverse-dynamics Jacobian
    at 82 against 157 shrank by 520 B on the M4)."""
    whole = sx_schedule.live_count(alg, seq)
    if whole <= budget:
        return None
    cheap = _cheap(alg, recompute_ops)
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

    # the anchors each part reads from x, then each one's span of parts
    part_of = {i: k for k, sg in enumerate(segs) for i in sg}
    last: dict[int, int] = {}
    for k, sg in enumerate(segs):
        for i in b.build(sg, None, None)[1]:
            last[i] = max(last.get(i, k), k)
    spans = sorted((part_of[i], end, i) for i, end in last.items())
    # interval colouring over parts (closed spans: a slot read and written in
    # the same part would depend on the part's order)
    free_at: list[int] = []          # slot -> first part it is free again
    slot_of: dict[int, int] = {}
    for start, end, i in spans:
        for k, f in enumerate(free_at):
            if f <= start:
                slot_of[i] = k
                free_at[k] = end + 1
                break
        else:
            slot_of[i] = len(free_at)
            free_at.append(end + 1)
    parts = []
    for sg in segs:
        part, _ = b.build(sg, set(last), slot_of)
        parts.append(Part(part, sx_schedule.order(part)))
    sp = Split(tuple(parts), max(len(free_at), 1))
    if max_ratio is not None and needed(sp) > max_ratio * whole:
        return None
    return sp


def needed(sp: Split) -> int:
    """Values the split needs at its worst: all of ``x`` plus the largest part."""
    return sp.slots + max(sx_schedule.live_count(p.alg, p.seq) for p in sp.parts)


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
