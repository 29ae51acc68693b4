"""Write docs/embedded.md from the Cortex-M4F build and its QEMU runs.

Inputs (all produced by ``make embedded``): the library objects and their
``-fcallgraph-info=su`` call graphs, the firmware ELFs, the semihosting
output of the example and of the measurement firmware (bench_main.c), and
the libraries' meta files (the function list).  Everything written is
deterministic for a given toolchain, so ``make check-embedded`` can require
the committed report to be current.

Figures and methods
  flash / RAM   ``<prefix>size`` (Berkeley: text = code + constants, data =
                initialised RAM, also stored in flash, bss = zeroed RAM).
  stack         static: ``-fcallgraph-info=su`` frames of the library's own
                code, worst path through its call graph; measured: painted
                stack under QEMU, so libgcc's soft-double and newlib's libm
                are included, minus the measuring wrapper's frame.
  instructions  QEMU ``-icount shift=0`` + SysTick, calibrated by a loop of
                known length (bench_main.c); exact and repeatable.
  cycles        instructions x CPI_ESTIMATE at F_CPU (see CYCLE_NOTE).
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from gen_calls import libraries

REPO = Path(__file__).resolve().parent.parent
F_CPU = 168e6  # Hz, an STM32F4-class Cortex-M4F
CPI_ESTIMATE = 1.3
REAL_BYTES = {"double": 8, "float": 4}
# Worst stack per function the embedded issue asks of the library, per precision.
STACK_TARGET = {"double": 512, "float": 320}
CPI_RANGE = (1.1, 1.6)
CYCLE_NOTE = (
    f"QEMU counts instructions, not cycles.  The estimate multiplies by a CPI of {CPI_ESTIMATE} "
    f"(plausible range {CPI_RANGE[0]}-{CPI_RANGE[1]}): on a Cortex-M4 most data-processing and "
    "multiply instructions (including UMULL/UMLAL, the core of libgcc's soft double) take 1 cycle, "
    "loads 2 (1 when pipelined), taken branches 2-4, VDIV/VSQRT 14; it assumes flash reads hit the "
    "prefetch/ART cache (zero wait states effective) and no interrupts.  Time = cycles / 168 MHz.")


class ReportError(RuntimeError):
    """An input is missing or malformed (names the file)."""


def _run(cmd: list[str]) -> str:
    try:
        return subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError) as exc:
        raise ReportError(f"{' '.join(cmd)}: {exc}") from exc


# ---------------------------------------------------------------- sizes

@dataclass(frozen=True)
class Size:
    text: int
    data: int
    bss: int

    @property
    def flash(self) -> int:
        return self.text + self.data

    @property
    def ram(self) -> int:
        return self.data + self.bss


def sizes(size_tool: str, files: list[Path]) -> dict[Path, Size]:
    out = {}
    lines = _run([size_tool, "-B", *map(str, files)]).splitlines()[1:]
    for f, line in zip(files, lines):
        text, data, bss = (int(x) for x in line.split()[:3])
        out[f] = Size(text, data, bss)
    return out


def symbol_sizes(nm_tool: str, objs: list[Path]) -> dict[str, int]:
    """Code/data bytes per defined symbol of the library objects."""
    out: dict[str, int] = {}
    for obj in objs:
        for line in _run([nm_tool, "-S", "--defined-only", str(obj)]).splitlines():
            parts = line.split()
            if len(parts) == 4:
                out[parts[3]] = out.get(parts[3], 0) + int(parts[1], 16)
    return out


# ---------------------------------------------------------------- call graph

_NODE = re.compile(r'node: \{ title: "([^"]+)" label: "([^"]*)"')
_EDGE = re.compile(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"')
_FRAME = re.compile(r"\\n(\d+) bytes \((static|dynamic|dynamic,bounded)\)")


@dataclass
class CallGraph:
    frame: dict[str, int]         # own-code functions: stack frame [B]
    dynamic: set[str]             # frames GCC could not bound statically
    calls: dict[str, set[str]]

    def short(self, title: str) -> str:
        return title.rsplit(":", 1)[-1]

    def worst(self, fn: str) -> tuple[int, list[str], set[str]]:
        """Worst stack over call paths from fn through own code, the path,
        and the external callees (libgcc, libm, libc) met on the way."""
        memo: dict[str, tuple[int, list[str]]] = {}
        external: set[str] = set()

        def visit(n: str, on_path: frozenset) -> tuple[int, list[str]]:
            if n in on_path:
                raise ReportError(f"recursion through {n}: the stack is unbounded")
            if n not in self.frame:
                external.add(self.short(n))
                return 0, []
            if n not in memo:
                best, path = 0, []
                for m in sorted(self.calls.get(n, ())):
                    d, p = visit(m, on_path | {n})
                    if d > best:
                        best, path = d, p
                memo[n] = (self.frame[n] + best, [self.short(n)] + path)
            return memo[n]

        d, p = visit(fn, frozenset())
        return d, p, external


def parse_callgraphs(paths: list[Path]) -> CallGraph:
    g = CallGraph({}, set(), {})
    for path in paths:
        if not path.exists():
            raise ReportError(f"{path}: missing (built with -fcallgraph-info=su?)")
        for line in path.read_text().splitlines():
            m = _NODE.search(line)
            if m:
                f = _FRAME.search(m.group(2))
                if f:
                    g.frame[m.group(1)] = int(f.group(1))
                    if f.group(2) != "static":
                        g.dynamic.add(m.group(1))
                continue
            m = _EDGE.search(line)
            if m:
                g.calls.setdefault(m.group(1), set()).add(m.group(2))
    return g


def wrapper_frames(su: Path) -> dict[str, int]:
    out = {}
    for line in su.read_text().splitlines():
        loc, size, _kind = line.split("\t")
        out[loc.rsplit(":", 1)[-1]] = int(size)
    return out


# ---------------------------------------------------------------- QEMU output

@dataclass(frozen=True)
class Measured:
    status: int
    stack: int           # bytes below the caller's SP, wrapper included
    insn_x100: int       # instructions per call x 100


def parse_bench(text: str, where: str):
    cal = None
    funcs: dict[str, Measured] = {}
    errnos: dict[str, tuple[int, int]] = {}
    for line in text.splitlines():
        f = line.split()
        if not f:
            continue
        if f[0] == "CAL":
            cal = (int(f[1]), int(f[2]))
        elif f[0] == "FUNC":
            funcs[f[1]] = Measured(int(f[2]), int(f[3]), int(f[4]))
        elif f[0] == "ERRNO":
            errnos[f[1]] = (int(f[2]), int(f[3]))
    if cal is None or not funcs:
        raise ReportError(f"{where}: no CAL/FUNC lines (did the measurement firmware run?)")
    return cal, funcs, errnos


# ---------------------------------------------------------------- rendering

def _versions(prefix: str, qemu: str, cflags: str) -> dict[str, str]:
    gcc = _run([prefix + "gcc", "--version"]).splitlines()[0]
    defs = _run([prefix + "gcc", *cflags.split(), "-dM", "-E", "-include", "newlib.h", "-x", "c", "/dev/null"])
    m = re.search(r'#define _NEWLIB_VERSION "([^"]+)"', defs)
    q = _run([qemu, "--version"]).splitlines()[0]
    return {"gcc": gcc, "newlib": m.group(1) if m else "unknown", "qemu": q}


def _input_hash(metas: list[dict]) -> str:
    for meta in metas:
        for line in meta.get("generator", []):
            m = re.search(r"Inputs sha256: ([0-9a-f]+)", line)
            if m:
                return m.group(1)
    return "unknown"


def render(args) -> tuple[str, str]:
    metas = []
    for m in args.meta:
        try:
            metas.append(json.loads(Path(m).read_text()))
        except (OSError, json.JSONDecodeError) as exc:
            raise ReportError(f"{m}: {exc}") from exc
    libs = libraries([(Path(m), meta) for m, meta in zip(args.meta, metas)])
    # (flat name, bounded-stack name, workspace bytes, precision) per function
    forms = [(f["name"] + lib.suffix, f["ws_name"] + lib.suffix, f["workspace"] * REAL_BYTES[lib.real], lib.real)
             for lib in libs for f in lib.meta["functions"]]
    functions = [n for fl, ws, _, _ in forms for n in (fl, ws)]
    bdir = Path(args.build_dir)
    lib_objs = [Path(o) for o in args.lib_objs]
    examples = {Path(o).stem.rsplit("_", 1)[-1]: Path(o) for o in args.example_out}
    elfs = {f"example `smc_1khz_{k}.elf` ({k} controller, f64 plant)": o.with_suffix(".elf") for k, o in examples.items()}
    for b in args.bench_out:
        k = Path(b).stem.rsplit("_", 1)[-1]
        elfs[f"measurement `bench_{k}.elf` (every {k} function, both forms)"] = bdir / f"bench_{k}.elf"
    obj_sizes = sizes(args.arm_prefix + "size", lib_objs)
    elf_sizes = sizes(args.arm_prefix + "size", list(elfs.values()))
    syms = symbol_sizes(args.arm_prefix + "nm", lib_objs)
    graph = parse_callgraphs([o.with_suffix(".ci") for o in lib_objs])
    frames, measured, errnos, cals = {}, {}, {}, set()
    for b in args.bench_out:
        k = Path(b).stem.rsplit("_", 1)[-1]
        frames.update(wrapper_frames(bdir / f"bench_calls_{k}.su"))
        cal, m, e = parse_bench(Path(b).read_text(), b)
        cals.add(cal)
        measured.update(m)
        errnos.update(e)
    if len(cals) != 1:
        raise ReportError(f"the measurement firmwares' calibrations differ: {sorted(cals)}")
    (cal_insn, cal_ticks), = cals
    done = {}
    for k, o in examples.items():
        lines = [l for l in o.read_text().splitlines() if l.startswith("DONE")]
        if not lines:
            raise ReportError(f"{o}: no DONE line (the example failed or did not run)")
        done[k] = lines[-1]
    v = _versions(args.arm_prefix, args.qemu, args.cflags)

    L = []
    L.append("# The library on a Cortex-M4F")
    L.append("")
    L.append("Written by `make embedded` (`embedded/report.py`); do not edit.  `make check-embedded` "
             "fails when this file differs from a fresh run.  Every figure is deterministic for the "
             "toolchain below (QEMU's `-icount` counts instructions exactly); a different compiler or "
             "QEMU version changes them, and then the file must be regenerated.")
    L.append("")
    L.append(f"- generated library: inputs sha256 `{_input_hash(metas)}`; sources "
             + ", ".join(f"`{Path(s).as_posix()}`" for s in args.lib_sources_display(lib_objs)))
    L.append(f"- compiler: {v['gcc']}, newlib {v['newlib']}")
    L.append(f"- flags: `{args.cflags}`")
    L.append(f"- QEMU: {v['qemu']}, board `mps2-an386` (Cortex-M4F), semihosting")
    L.append("")
    L.append("## Flash and RAM")
    L.append("")
    L.append("`size` in bytes: text = code and constants (flash), data = initialised variables (flash and "
             "RAM), bss = zeroed RAM.  The library objects are before `--gc-sections`; a firmware keeps "
             "only the functions it calls.  The ELFs include libgcc's soft double, newlib's libm and the "
             "start-up code; stack is not in these figures (see below).")
    L.append("")
    L.append("| item | text | data | bss | flash | RAM |")
    L.append("|---|---:|---:|---:|---:|---:|")
    for o in lib_objs:
        s = obj_sizes[o]
        L.append(f"| `{o.name}` | {s.text} | {s.data} | {s.bss} | {s.flash} | {s.ram} |")
    for label, f in elfs.items():
        s = elf_sizes[f]
        L.append(f"| {label} | {s.text} | {s.data} | {s.bss} | {s.flash} | {s.ram} |")
    L.append("")
    L.append("## Stack and time per call")
    L.append("")
    L.append("- **stack, own code**: worst path through the library's call graph "
             "(`-fstack-usage -fcallgraph-info=su`), frames of the library's functions only.")
    L.append("- **stack, measured**: the stack painted below the caller's SP, one call under QEMU at the "
             "state below, the measuring wrapper's frame subtracted; includes libgcc and newlib, which the "
             "static figure cannot see.  It is the depth of that call's path, a lower bound in general; "
             "take the larger column plus a margin for a budget.")
    L.append("- **instructions**: per call, QEMU `-icount shift=0` with the SysTick as the clock "
             f"(calibration: {cal_insn} instructions = {cal_ticks} ticks), mean of a batch of 64 calls "
             "minus an empty call; includes loading the wrapper's arguments (a few instructions).")
    L.append(f"- **cycles, us**: estimates, not measurements.  {CYCLE_NOTE}")
    L.append("- state: Table 1 parameters, mode +1, q = (pi/8, 0.2) rad, other state vectors (1.5, -0.7), "
             "gains (100, 200), phi = 0.2, step h = 1e-3 s (`embedded/gen_calls.py`).")
    L.append("")
    L.append("- **forms**: each function's flat form (`<p>_<name>`; the validated-model form has the same "
             "body) and its bounded-stack form (`<p>_ws_<name>`), which keeps every intermediate value in a "
             "caller-owned workspace (its size in the last column; one `<p>_workspace` holds the largest) and "
             "so trades loads and stores for stack.")
    L.append("")
    L.append("| function | code [B] | stack, own code [B] | stack, measured [B] | instructions | est. cycles "
             "| est. us @ 168 MHz | bounded-stack form: stack, own code / measured [B] | instructions "
             "| est. us | workspace [B] |")
    L.append("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    externals: set[str] = set()
    summary = []
    row = {}
    for fn in functions:
        if fn not in measured:
            raise ReportError(f"{' '.join(args.bench_out)}: no FUNC line for {fn}")
        if measured[fn].status != 0:
            raise ReportError(f"{fn} returned {measured[fn].status} at the valid state")
        static, path, ext = graph.worst(fn)
        externals |= ext
        code = sum(syms.get(n, 0) for n in _reachable(graph, fn))
        stack = measured[fn].stack - frames.get(f"valid_{fn}", 0)
        insn = measured[fn].insn_x100 / 100.0
        row[fn] = (code, static, stack, insn)
        summary.append(f"{fn:36s} stack own {static:5d} B  measured {stack:5d} B  {insn:9.0f} insn")
    worst_ws: dict[str, tuple[int, str]] = {}
    for fl, ws, wbytes, real in forms:
        code, static, stack, insn = row[fl]
        _, ws_static, ws_stack, ws_insn = row[ws]
        cycles, ws_cycles = insn * CPI_ESTIMATE, ws_insn * CPI_ESTIMATE
        L.append(f"| `{fl}` | {code} | {static} | {stack} | {insn:.0f} | {cycles:.0f} | {cycles / F_CPU * 1e6:.1f} "
                 f"| {ws_static} / {ws_stack} | {ws_insn:.0f} | {ws_cycles / F_CPU * 1e6:.1f} | {wbytes} |")
        worst_ws[real] = max(worst_ws.get(real, (0, "")), (max(ws_static, ws_stack), ws))
    over = [f"{fn}: {b} B > {STACK_TARGET[real]} B" for real, (b, fn) in sorted(worst_ws.items())
            if b > STACK_TARGET[real]]
    L.append("")
    L.append("Deepest bounded-stack form (the larger of its two stack columns): " + "; ".join(
        f"{real}: {b} B (`{fn}`; target {STACK_TARGET[real]} B, "
        f"{'met' if b <= STACK_TARGET[real] else 'NOT met'})" for real, (b, fn) in sorted(worst_ws.items())) + ".")
    if graph.dynamic:
        L.append("")
        L.append("Frames GCC could not bound statically: " + ", ".join(sorted(graph.short(d) for d in graph.dynamic)))
    L.append("")
    L.append("External callees (outside the own-code column): " + ", ".join(f"`{e}`" for e in sorted(externals)) + ".")
    L.append("")
    L.append("## errno")
    L.append("")
    L.append("Each function with a configuration argument, called where the loop cannot close (couplers "
             "shortened to 0.15 m, q = (pi, 0)) with `errno = 0` before the call, on newlib:")
    L.append("")
    L.append("| function | status | errno after |")
    L.append("|---|---:|---:|")
    for fn in functions:
        if fn in errnos:
            st, err = errnos[fn]
            L.append(f"| `{fn}` | {st} | {err} |")
    L.append("")
    L.append("## The example under QEMU")
    L.append("")
    L.append("`examples/smc_1khz.c`: sliding mode with a boundary layer (phi = 2 rad/s) at 1 kHz, Table 2 "
             "model, on a Table 1 plant (RK4, 10 steps per period, always double), 1 s from a 20 mrad "
             "offset.  The last line on the target (ticks, rms tracking error of joints 1 and 2 [urad]) "
             "per controller precision:")
    L.append("")
    for k, line in done.items():
        L.append(f"    {k}: {line}")
    L.append("")
    L.append("`tests/c/test_embedded.py` compares every torque it prints with the same example built for the "
             "host.")
    L.append("")
    return "\n".join(L), "\n".join(summary) + "\n", over


def _reachable(graph: CallGraph, fn: str) -> set[str]:
    seen, todo = set(), [fn]
    while todo:
        n = todo.pop()
        if n in seen or n not in graph.frame:
            continue
        seen.add(n)
        todo.extend(graph.calls.get(n, ()))
    return {graph.short(n) for n in seen}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--summary", type=Path)
    ap.add_argument("--build-dir", required=True)
    ap.add_argument("--example-out", nargs="+", required=True)
    ap.add_argument("--bench-out", nargs="+", required=True)
    ap.add_argument("--lib-objs", nargs="+", required=True)
    ap.add_argument("--meta", nargs="+", required=True)
    ap.add_argument("--cflags", required=True)
    ap.add_argument("--arm-prefix", default="arm-none-eabi-")
    ap.add_argument("--qemu", default="qemu-system-arm")
    args = ap.parse_args(argv)
    args.lib_sources_display = lambda objs: [f"generated/{o.stem.split('_')[0]}/{o.stem}.c" for o in objs]
    try:
        doc, summary, over = render(args)
    except (ReportError, OSError) as exc:
        print(f"report: {exc}", file=sys.stderr)
        return 2
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(doc)
    if args.summary:
        args.summary.write_text(summary)
    if over:
        # the report is written (it shows the regression), but the build fails
        print("report: a bounded-stack form exceeds its stack target: " + "; ".join(over), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
