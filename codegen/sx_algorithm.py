"""A CasADi SX body as a graph of operations, read back from CasADi's own C.

CasADi prints one C statement per instruction of an SX function's
algorithm (``aNN=RHS;`` for an operation, an input read or a constant,
``if (res[i]!=0) res[i][k]=aNN;`` for an output).  This module pairs each
statement with its instruction (``Function.instruction_id`` /
``instruction_input`` / ``instruction_output``) and rewrites the work
variables ``aNN`` - which CasADi reuses - as edges between single-assignment
nodes.  Each node keeps CasADi's own text for its right-hand side with the
operands cut out, so re-printing a node with other operand names prints
exactly the operation CasADi printed: the same operation, the same
operands in the same order, the same literal.  That is what lets a
re-ordered body compute bit-identical results.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, replace

import casadi as ca

_VAR = re.compile(r"\ba\d+\b")
_ASSIGN = re.compile(r"^\s*(a\d+)=(.*);$")
_STORE = re.compile(r"^\s*if \(res\[(\d+)\]!=0\) res\[(\d+)\]\[(\d+)\]=(a\d+);$")
_DECL = re.compile(r"^\s*casadi_real a\d+(, a\d+)*;$")


class AlgorithmError(RuntimeError):
    """CasADi's printed body does not match its instruction list."""


@dataclass(frozen=True)
class Node:
    """One value: ``pieces`` interleaved with the operand names prints it.

    ``pieces`` has ``len(args) + 1`` strings; ``"".join`` of
    ``pieces[0], name(args[0]), pieces[1], ...`` is the right-hand side.
    """

    op: int
    args: tuple[int, ...]
    pieces: tuple[str, ...]

    def rhs(self, names) -> str:
        out = [self.pieces[0]]
        for a, tail in zip(self.args, self.pieces[1:]):
            out += [names[a], tail]
        return "".join(out)

    @property
    def is_leaf(self) -> bool:
        """An input read or a constant: no operands, free to re-read."""
        return not self.args


@dataclass(frozen=True)
class Store:
    """``res[out][nz] = node``."""

    out: int
    nz: int
    node: int

    def text(self, name: str) -> str:
        return f"if (res[{self.out}]!=0) res[{self.out}][{self.nz}]={name};"


@dataclass(frozen=True)
class Algorithm:
    nodes: tuple[Node, ...]     # in CasADi's order, operands before users
    stores: tuple[Store, ...]   # in CasADi's order

    def pruned(self) -> "Algorithm":
        """Without the nodes no output depends on (a rewrite can leave some)."""
        keep = [False] * len(self.nodes)
        stack = [s.node for s in self.stores]
        while stack:
            i = stack.pop()
            if not keep[i]:
                keep[i] = True
                stack.extend(self.nodes[i].args)
        where, nodes = {}, []
        for i, n in enumerate(self.nodes):
            if keep[i]:
                nodes.append(Node(n.op, tuple(where[a] for a in n.args), n.pieces))
                where[i] = len(nodes) - 1
        return Algorithm(tuple(nodes), tuple(replace(s, node=where[s.node]) for s in self.stores))

    def uses(self) -> list[list[int]]:
        """For each node, the nodes that read it (repeats kept)."""
        users: list[list[int]] = [[] for _ in self.nodes]
        for i, n in enumerate(self.nodes):
            for a in n.args:
                users[a].append(i)
        return users


def _split(rhs: str, slots: list[int], where: str) -> tuple[str, ...]:
    found = _VAR.findall(rhs)
    if [int(v[1:]) for v in found] != slots:
        raise AlgorithmError(f"{where}: operands {found} in {rhs!r} are not the instruction's work slots {slots}")
    return tuple(_VAR.split(rhs))


def body_statements(c_body: str) -> list[str]:
    """The statements of one ``casadi_fN`` body, declarations and return left out."""
    out = []
    for line in c_body.splitlines():
        s = line.strip()
        if not s or _DECL.match(s) or s == "return 0;":
            continue
        out.append(s)
    return out


def read(f: ca.Function, c_body: str) -> Algorithm:
    """The graph of ``f`` from the body CasADi printed for it."""
    stmts = body_statements(c_body)
    n = f.n_instructions()
    if len(stmts) != n:
        raise AlgorithmError(f"{f.name()}: {len(stmts)} statements for {n} instructions")
    nodes: list[Node] = []
    stores: list[Store] = []
    slot: dict[int, int] = {}      # work variable -> the node it holds now
    for k, s in enumerate(stmts):
        op = f.instruction_id(k)
        where = f"{f.name()} instruction {k}"
        if op == ca.OP_OUTPUT:
            m = _STORE.match(s)
            out, nz = f.instruction_output(k)
            (src,) = f.instruction_input(k)
            if not m or (int(m[1]), int(m[2]), int(m[3]), int(m[4][1:])) != (out, out, nz, src):
                raise AlgorithmError(f"{where}: {s!r} is not the store res[{out}][{nz}] = a{src}")
            stores.append(Store(out, nz, slot[src]))
            continue
        m = _ASSIGN.match(s)
        (dst,) = f.instruction_output(k)
        if not m or int(m[1][1:]) != dst:
            raise AlgorithmError(f"{where}: {s!r} does not assign work slot {dst}")
        operands = [] if op in (ca.OP_INPUT, ca.OP_CONST) else list(f.instruction_input(k))
        pieces = _split(m[2], operands, where)
        try:
            args = tuple(slot[a] for a in operands)
        except KeyError as e:
            raise AlgorithmError(f"{where}: reads work slot {e} before any write") from None
        nodes.append(Node(op, args, pieces))
        slot[dst] = len(nodes) - 1
    return Algorithm(tuple(nodes), tuple(stores))
