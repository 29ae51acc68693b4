"""Worst own-code stack per exported function of two generated folders, on
the Cortex-M4F (the embedded kit's flags) and on the host compiler (x86-64,
the library's -O2), double and float: a before/after table for an emitter
change.

    python embedded/stack_compare.py BEFORE_DIR AFTER_DIR [--mechanism fivebar]

The figure is the same as docs/embedded.md's "stack, own code": the worst
path through the library's call graph (-fstack-usage -fcallgraph-info=su),
the library's frames only.  Needs arm-none-eabi-gcc and cc; standard
library only (with embedded/report.py).
"""

from __future__ import annotations

import argparse
import json
import shlex
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import report  # noqa: E402  (embedded/report.py: the call-graph reader)

M4 = "arm-none-eabi-gcc -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard -O2 -ffunction-sections -fdata-sections"
HOST = "cc -O2"


def worst_stacks(gen: Path, prefix: str, work: Path) -> dict:
    """{(target, function): bytes} for every function of both precisions."""
    meta = json.loads((gen / f"{prefix}_meta.json").read_text())
    jobs = []
    for target, cc in (("M4", M4), ("x86-64", HOST)):
        for info in meta["precisions"].values():
            sfx = info["suffix"]
            obj = work / f"{target}{sfx}.o"
            cmd = shlex.split(cc) + ["-std=c99", "-fstack-usage", "-fcallgraph-info=su", "-I", str(gen),
                                     "-c", str(gen / f"{prefix}{sfx}.c"), "-o", str(obj)]
            jobs.append((target, sfx, obj, subprocess.Popen(cmd, cwd=work)))
    out = {}
    for target, sfx, obj, proc in jobs:
        if proc.wait() != 0:
            raise SystemExit(f"compiling {prefix}{sfx}.c for {target} failed")
        g = report.parse_callgraphs([obj.with_suffix(".ci")])
        by_name = {t.rsplit(":", 1)[-1]: t for t in g.frame}
        for fn in meta["functions"]:
            name = fn["name"] + sfx
            out[(target, name)] = g.worst(by_name[name])[0]
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("before", type=Path)
    ap.add_argument("after", type=Path)
    ap.add_argument("--mechanism", default="fivebar")
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as t1, tempfile.TemporaryDirectory() as t2:
        b = worst_stacks(a.before.resolve(), a.mechanism, Path(t1))
        n = worst_stacks(a.after.resolve(), a.mechanism, Path(t2))
    names = list(dict.fromkeys(fn for _, fn in b))
    print("| function | M4 before [B] | M4 after [B] | x86-64 before [B] | x86-64 after [B] |")
    print("|---|---:|---:|---:|---:|")
    for fn in names:
        print(f"| `{fn}` | {b['M4', fn]} | {n['M4', fn]} | {b['x86-64', fn]} | {n['x86-64', fn]} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
