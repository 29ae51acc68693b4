"""Run CasADi's code generator - the only place that does.

All CasADi bodies of one precision go into ``<prefix><suffix>_bodies.inc``,
which the checking layer ``<prefix><suffix>.c`` includes, so the whole
library is one translation unit and every CasADi symbol is ``static``: a
static link exports only the documented API.  Dense outputs, ``int``
indices.  CasADi writes its own version into the file; we prepend our
banner so the file says what generated it.

Each function's body is then re-printed from its SX algorithm in an order
that keeps fewer values live (``codegen/sx_schedule.py``): the same
operations, operands and literals as CasADi's, so the same bits, on a
smaller stack.  The bodies use local variables only, never CasADi's work
vector, so :func:`work_sizes` reports no ``w``.  Each body also gets a
*workspace form* ``<name>_ws`` that keeps every value in a work vector the
caller owns (the library's ``<prefix>_ws_*`` functions pass it), which
bounds the stack of any body to a few registers' worth: on a Cortex-M4 in
double, where every operation is a soft-float call, the largest frames
otherwise follow the number of values live at once.  The workspace forms
are compiled only where ``WORKSPACE_FORM_MACRO`` is defined (the library's
unit defines it unless the build defines
``cbuild.WORKSPACE_FORM_OPT_OUT``): their thousands of volatile
accesses are what a sanitizer build instruments slowest, and a unit that
never calls them (the batch unit) need not parse them.

Before the re-ordering, divisions by a shared denominator become
multiplications by one reciprocal (``codegen/sx_divisions.py``); that
changes results at round-off, so it is a switch: ``SHARED_RECIPROCALS``,
or ``emit(..., shared_reciprocals=False)`` for CasADi's bits.
"""

from __future__ import annotations

import re
import tempfile
from pathlib import Path

import casadi as ca

from . import sx_algorithm, sx_divisions, sx_schedule, sx_split
from .files import write_if_changed

# x/d, y/d -> r = 1./d, x*r, y*r for every denominator used twice or more
SHARED_RECIPROCALS = True

# A body needing more simultaneous values than this is split into a chain of
# non-inlined parts of about this many values each (codegen/sx_split.py),
# where that saves enough; None: never split.  Values whose cone (down to
# the inputs and the passed values) is at most SPLIT_RECOMPUTE_OPS
# operations are recomputed in each part instead of passed.  Off: with 16 and
# 30 (the smallest M4 frames of the five-bar's Jacobians among the settings
# tried, 12-24 values, 8-100 operations) only the Jacobians split, their
# worst M4 stack falls by 488-528 B (double) but stays above 512 B, and they
# take 5-7x the M4 instructions and 4-5x the code; see codegen/sx_split.py.
SPLIT_BUDGET: int | None = None

# Bytes of work vector a Thumb-2 load or store reaches from one base
# register (LDRD/VLDR: an 8-bit word offset); a longer workspace form
# re-reads its base pointer (sx_schedule.render, "reread").
WORKSPACE_REACH = 1020
_SIZE = {"double": 8, "float": 4}
WORKSPACE_FORM_MACRO = "HMGEN_WORKSPACE_FORM"
SPLIT_RECOMPUTE_OPS = 30

CASADI_OPTIONS = {
    "with_header": False,
    "casadi_int": "int",
    "verbose": False,
}

# CasADi defines its small helpers (casadi_sq, ...) without a storage class.
_HELPER = re.compile(r"^(casadi_real|casadi_int|void|int) (casadi_\w+)\(", re.MULTILINE)
# A top-level definition that is neither static nor CasADi's export macro.
_GLOBAL_DEF = re.compile(r"^(?!static |CASADI_SYMBOL_EXPORT |#)[A-Za-z_][\w \*]*\b\w+\([^;{]*\)\s*\{", re.MULTILINE)
# Single precision: CasADi prints every constant as a double literal
# (5.0000000000000000e-01, 1.) and calls the double libm functions; both would
# put double arithmetic into a library meant for a single-precision FPU.
_LITERAL = re.compile(r"(?<![\w.])(\d+\.\d*(?:e[+-]?\d+)?)(?![\w.])")
_MATH = re.compile(r"\b(sin|cos|tan|sqrt|atan2|fabs|fmax|fmin|exp|log|floor|ceil|pow)\(")


def _single_precision(body: str) -> str:
    body = _LITERAL.sub(r"\1f", body)
    return _MATH.sub(r"\1f(", body)


def _all_static(body: str) -> str:
    body = _HELPER.sub(r"static \1 \2(", body)
    stray = _GLOBAL_DEF.findall(body)
    if stray:
        raise RuntimeError(f"CasADi emitted a definition with external linkage: {stray[:3]}")
    return body


# CasADi's entry point for a function and the static body it calls.
_ENTRY = re.compile(r"^CASADI_SYMBOL_EXPORT int (\w+)\(const casadi_real\*\* arg, casadi_real\*\* res, "
                    r"casadi_int\* iw, casadi_real\* w, int mem\)\{\n  return (casadi_f\d+)\(", re.MULTILINE)
_BODY = "static int {}(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem) {{\n"


def work_sizes(f: ca.Function) -> dict:
    # w: a re-printed SX body keeps every value in a local variable
    w = 0 if f.is_a("SXFunction") else int(f.sz_w())
    return {"arg": int(f.sz_arg()), "res": int(f.sz_res()), "iw": int(f.sz_iw()), "w": w}


def _workspace_body(name: str, alg, seq, nbytes: int) -> tuple[str, int]:
    """The body again, every value in the caller's work vector
    (``sx_schedule.render``; ``nbytes``: the values' size in bytes, which
    decides whether the base pointer is re-read): ``static int
    <name>_ws(...)``, and its length."""
    mode = "reread" if nbytes > WORKSPACE_REACH else "fixed"
    lines, nvars = sx_schedule.render(alg, seq, workspace=mode)
    head = _BODY.format(f"{name}_ws")
    text = head + "\n".join(lines + ["  return 0;"]) + "\n}\n"
    return f"#if defined({WORKSPACE_FORM_MACRO})\n{text}#endif\n", nvars


def _reschedule(text: str, functions: dict, shared_reciprocals: bool = False,
                split_budget: int | None = None, recompute_ops: int = SPLIT_RECOMPUTE_OPS,
                max_ratio: float | None = 0.7, real_size: int = 8) -> tuple[str, dict]:
    """Replace the body of every function in ``functions`` (name -> SX
    Function) by its re-ordered algorithm (with shared reciprocals if asked),
    split into parts when it needs more than ``split_budget`` values, and add
    its workspace form ``<name>_ws``; return the text and each workspace
    form's length (name -> values)."""
    entries = dict(_ENTRY.findall(text))
    split_any = False
    workspace = {}
    for name, f in functions.items():
        if not f.is_a("SXFunction"):
            continue                  # only an SX body prints one statement per instruction
        head = _BODY.format(entries[name])
        start = text.index(head) + len(head)
        end = text.index("\n}\n", start)
        alg = sx_algorithm.read(f, text[start:end])
        if shared_reciprocals:
            alg, _ = sx_divisions.shared_reciprocals(alg)
        seq = sx_schedule.order(alg)
        lines, nvars = sx_schedule.render(alg, seq)
        ws_text, workspace[name] = _workspace_body(name, alg, seq, nvars * real_size)
        sp = None if split_budget is None else sx_split.split(alg, seq, split_budget, recompute_ops, max_ratio)
        helpers = []
        if sp is not None:
            helpers, lines = sx_split.render(entries[name], sp)
            split_any = True
        text = text[:start] + "\n".join(lines + ["  return 0;"]) + text[end:]
        at = text.index(head)
        text = text[:at] + ws_text + "".join(h + "\n" for h in helpers) + text[at:]
    if split_any:
        at = _first_body(text)
        text = text[:at] + sx_split.NOINLINE + "\n" + text[at:]
    return text, workspace


# The CasADi external API (casadi.external) reads casadi_int as long long:
# an int-indexed library makes it read sizes out of 32-bit slots as 64-bit
# ones ("cannot create std::vector larger than max_size()").
EXTERNAL_OPTIONS = {**CASADI_OPTIONS, "casadi_int": "long long int", "casadi_real": "double"}


def emit_external(exported, stem: str, banner: str, out_dir: Path) -> str:
    """Generate ``<stem>_bodies.inc`` with CasADi's full external API for
    every body (``<name>``, ``_n_in``, ``_n_out``, ``_sparsity_in/out``,
    ``_work``, ...), long long indices, into ``out_dir``; return its name."""
    name = f"{stem}_bodies"
    cg = ca.CodeGenerator(f"{name}.c", EXTERNAL_OPTIONS)
    for e in exported:
        cg.add(e.casadi)
    with tempfile.TemporaryDirectory() as tmp:
        cg.generate(tmp + "/")
        body = _all_static((Path(tmp) / f"{name}.c").read_text(encoding="utf-8"))
    write_if_changed(out_dir / f"{name}.inc", banner + body)
    return f"{name}.inc"


def save_functions(functions: dict, prefix: str, out_dir: Path) -> list[str]:
    """Serialise each ``casadi.Function`` as ``<prefix>_<short>.casadi``
    (Function.save; the bytes depend only on the expression graph and the
    CasADi version, not on the hash seed or the time); return the names."""
    names = []
    with tempfile.TemporaryDirectory() as tmp:
        for short, f in sorted(functions.items()):
            fname = f"{prefix}_{short}.casadi"
            f.save(str(Path(tmp) / fname))
            write_if_changed(out_dir / fname, (Path(tmp) / fname).read_bytes().decode("ascii"))
            names.append(fname)
    return names


def _first_body(text: str) -> int:
    """Where the first function definition starts (the macro goes before it)."""
    m = re.search(r"^(static )?(HMGEN_NOINLINE void|int|casadi_real) casadi_", text, re.MULTILINE)
    return m.start() if m else 0


def body_of(e) -> ca.Function | None:
    """The CasADi body the library compiles for ``e``: its function, or None
    for an RK4 step, whose C loops over the forward-dynamics bodies
    (codegen/rk4_stages.py).  A control step's body is the controller with
    the first stage; its other stages call the forward dynamics too."""
    return None if e.stages is not None and e.kind != "control_step" else e.casadi


def emit(exported, stem: str, banner: str, out_dir: Path, real: str = "double",
         shared_reciprocals: bool | None = None, split_budget: int | None | str = "default") -> tuple[str, dict]:
    """Generate ``<stem>_bodies.inc`` into ``out_dir``; return its name and
    the workspace length of each body's workspace form (CasADi name of
    :func:`body_of` -> values)."""
    name = f"{stem}_bodies"
    cg = ca.CodeGenerator(f"{name}.c", {**CASADI_OPTIONS, "casadi_real": real})
    bodies = [b for b in map(body_of, exported) if b is not None]
    for b in bodies:
        cg.add(b)
    with tempfile.TemporaryDirectory() as tmp:
        cg.generate(tmp + "/")
        body = (Path(tmp) / f"{name}.c").read_text(encoding="utf-8")
    if shared_reciprocals is None:
        shared_reciprocals = SHARED_RECIPROCALS
    if split_budget == "default":
        split_budget = SPLIT_BUDGET
    body, workspace = _reschedule(body, {b.name(): b for b in bodies}, shared_reciprocals,
                                  split_budget, real_size=_SIZE[real])
    body = _all_static(body)
    if real == "float":
        body = _single_precision(body)
    write_if_changed(out_dir / f"{name}.inc", banner + body)
    return f"{name}.inc", workspace
