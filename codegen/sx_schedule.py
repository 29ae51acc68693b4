"""Order an SX body's operations to keep few values live, and name them.

The stack a compiled body needs is set by how many of its values are live
at once: on a Cortex-M4 in double every arithmetic operation is a call into
libgcc's soft-float, which leaves only r4-r11 across the call, so almost
every live value sits in its own 8-byte stack slot (the five-bar's frames
there follow 8 B per live value to within a few slots).  CasADi emits its
algorithm in depth-first order from the outputs.  Here a bottom-up list
scheduler places, from the last statement backwards, the value that adds
the fewest live values, with a few tie-breaks; the order with the fewest
simultaneous values wins, CasADi's own order included, so no body needs
more values than before.  The compiler makes the final frame: on the M4
(both precisions) every five-bar frame shrank or stayed, on x86-64, where
GCC re-orders more itself, they moved by -32 % to +36 %
(``embedded/stack_compare.py``).  Only the order changes: every operation,
operand order and literal stays CasADi's, so the results are bit-identical
(``tests/codegen/test_emit_schedule.py``).

The order cannot go below the graph's own width: values shared by many
terms (the velocity map, the sines and cosines) stay live across most of a
body, so the large bodies (sliding mode, adaptive, the Jacobians) keep
48-186 values live.  Going lower needs recomputation, which a C compiler
merges back unless it sits behind a function boundary.
"""

from __future__ import annotations

import re

from .sx_algorithm import Algorithm

# ready values of equal cost: earliest in CasADi's order first, latest first,
# or the most recently readied first (keeps one expression's pieces together)
_TIE_BREAKS = ("index", "reverse", "recent")


def _remaining(alg: Algorithm) -> list[int]:
    rem = [0] * len(alg.nodes)
    for n in alg.nodes:
        for a in n.args:
            rem[a] += 1
    for s in alg.stores:
        rem[s.node] += 1
    return rem


def live_count(alg: Algorithm, order: list[int]) -> int:
    """Most values live at once when the nodes run in ``order`` and each
    output is stored as soon as its value exists."""
    rem = _remaining(alg)
    stores = [0] * len(alg.nodes)
    for s in alg.stores:
        stores[s.node] += 1
    live = peak = 0
    for i in order:
        for a in alg.nodes[i].args:
            rem[a] -= 1
            if rem[a] == 0:
                live -= 1
        live += 1
        peak = max(peak, live)
        rem[i] -= stores[i]
        if rem[i] == 0:
            live -= 1
    return peak


def _bottom_up(alg: Algorithm, tie: str) -> list[int]:
    users = alg.uses()
    unplaced = [len(set(u)) for u in users]
    stored = {s.node for s in alg.stores}
    live = set(stored)
    ready = {i: 0 for i in range(len(alg.nodes)) if unplaced[i] == 0 and (i in stored or users[i])}
    rev: list[int] = []
    step = 0

    def cost(n: int):
        added = sum(1 for a in set(alg.nodes[n].args) if a not in live) - 1
        if tie == "index":
            return (added, n)
        if tie == "reverse":
            return (added, -n)
        return (added, -ready[n], n)

    while ready:
        n = min(ready, key=cost)
        del ready[n]
        rev.append(n)
        live.discard(n)
        step += 1
        for a in set(alg.nodes[n].args):
            live.add(a)
            unplaced[a] -= 1
            if unplaced[a] == 0:
                ready[a] = step
    return rev[::-1]


def order(alg: Algorithm) -> list[int]:
    """The candidate order with the fewest simultaneous values (ties: the
    earlier candidate, CasADi's own order first)."""
    n = len(alg.nodes)
    if len(alg.pruned().nodes) != n:
        raise ValueError("the algorithm has values no output needs; prune it first")
    candidates = [list(range(n))]
    candidates += [_bottom_up(alg, t) for t in _TIE_BREAKS]
    for c in candidates[1:]:
        if sorted(c) != candidates[0]:
            raise AssertionError("a schedule lost or duplicated a value")
    return min(candidates, key=lambda c: live_count(alg, c))


def render(alg: Algorithm, seq: list[int], indent: str = "  ",
           workspace: str | None = None) -> tuple[list[str], int]:
    """C statements for ``seq`` and the number of variables they use.

    A variable is reused once its value has no reader left; an operation
    may write the variable one of its operands held (as CasADi does).
    Stores follow the value they store.

    ``workspace=None`` keeps every value in a local variable, where the
    compiler's register allocator decides what goes on the stack.  With
    ``"fixed"`` or ``"reread"`` every value lives in the caller's work vector
    ``w`` instead, through a volatile pointer: each read is a load and each
    write a store, so no value can be held in a register - and spilled to the
    stack - across the body.  ``"reread"`` also makes the pointer itself
    volatile, for work vectors beyond a load's immediate-offset reach: there
    the compiler would otherwise keep every slot's computed address live
    (GCC's global CSE on the Cortex-M4 put about a kilobyte of addresses on
    the stack of the RK4 Jacobian).
    """
    if workspace not in (None, "fixed", "reread"):
        raise ValueError(f"workspace must be None, 'fixed' or 'reread', not {workspace!r}")
    rem = _remaining(alg)
    stores_of: dict[int, list] = {}
    for s in alg.stores:
        stores_of.setdefault(s.node, []).append(s)
    free: list[int] = []
    var: dict[int, int] = {}
    nvars = 0
    plan: list[tuple] = []
    for i in seq:
        node = alg.nodes[i]
        operands = {a: f"@{var[a]}" for a in node.args}
        for a in dict.fromkeys(node.args):
            rem[a] -= node.args.count(a)
            if rem[a] == 0:
                free.append(var.pop(a))
        if free:
            free.sort()
            v = free.pop(0)
        else:
            v = nvars
            nvars += 1
        var[i] = v
        plan.append(("set", v, node.rhs(operands)))
        for s in stores_of.get(i, ()):
            plan.append(("store", s, v))
            rem[i] -= 1
        if rem[i] == 0:
            free.append(var.pop(i))
    width = len(str(max(nvars - 1, 0)))
    if workspace is None:
        name = [f"a{k:0{width}d}" for k in range(max(nvars, 1))]
    else:
        name = [f"wv[{k}]" for k in range(nvars)]
    lines = []
    for item in plan:
        if item[0] == "set":
            _, v, rhs = item
            lines.append(f"{indent}{name[v]}={_fill(rhs, name)};")
        else:
            _, s, v = item
            lines.append(indent + s.text(name[v]))
    decl = []
    if workspace is None:
        for k in range(0, nvars, 12):
            decl.append(f"{indent}casadi_real {', '.join(name[k:k + 12])};")
    elif nvars:
        base = "volatile " if workspace == "reread" else ""
        decl.append(f"{indent}casadi_real volatile *{base}const wv = w;")
    return decl + lines, nvars


_SLOT = re.compile(r"@(\d+)")


def _fill(rhs: str, name: list[str]) -> str:
    return _SLOT.sub(lambda m: name[int(m[1])], rhs)
