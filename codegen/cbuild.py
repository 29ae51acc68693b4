"""The one place that owns the C flags and the build targets.

make reads the flag sets through ``python -m codegen.cbuild flags NAME``;
the tests, the gate and the benchmarks import :data:`FLAGS` and
:func:`paths` and build through :func:`compile_shared`.  This module uses
the standard library only, so make can call it before the virtual
environment exists.
"""

from __future__ import annotations

import argparse
import os
import shlex
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
GENERATED = REPO / "generated"
BUILD = REPO / "build"

# The registry is read as text so that this module needs neither SymPy nor
# an import of derive/ (make calls it from the bare interpreter).
_REGISTRY_FILE = REPO / "derive" / "mechanisms" / "__init__.py"

# Defined, it leaves the bounded-stack forms (<p>_ws_*) out of a library
# build: the sanitizer builds, whose harnesses call the flat and model forms
# only, would otherwise instrument thousands of volatile accesses per body
# (minutes and gigabytes per mechanism under ASan).
WORKSPACE_FORM_OPT_OUT = "HMGEN_NO_WORKSPACE_FORM"

FLAGS = {
    # Every generated source and every harness of ours builds clean under these.
    "strict": ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic"],
    "shared": ["-fPIC", "-shared", "-fvisibility=hidden"],
    "asan": ["-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer", "-g", "-O1",
             f"-D{WORKSPACE_FORM_OPT_OUT}"],
    "tsan": ["-g", "-fsanitize=thread", "-pthread", f"-D{WORKSPACE_FORM_OPT_OUT}"],
    # Added for a unit that compiles the library only to call its flat and
    # model forms (the C loop, libhmsim_<p>.so): it need not compile the
    # bounded-stack forms, which take most of the library's compile time.
    "loop": [f"-D{WORKSPACE_FORM_OPT_OUT}"],
    "libs": ["-lm"],
    # Added to "strict" for the batch translation unit <p>_batch.c only: the
    # state loop's `omp simd` (no OpenMP runtime), sin/cos through libmvec
    # (errno-free libm calls are what let them vectorise; the batch never
    # passes libm a NaN or Inf), and HM_BATCH_SIMD, which turns both on.
    "batch": ["-O3", "-fopenmp-simd", "-fno-math-errno", "-DHM_BATCH_SIMD"],
}


def mechanisms() -> dict[str, str]:
    """name -> ``module:ATTRIBUTE``, in registry order (first = default)."""
    ns: dict = {}
    exec(compile(_REGISTRY_FILE.read_text(encoding="utf-8"), str(_REGISTRY_FILE), "exec"), ns)
    return dict(ns["REGISTRY"])


def default_mechanism() -> str:
    return next(iter(mechanisms()))


@dataclass(frozen=True)
class Paths:
    """Where one mechanism's sources and build products live."""

    name: str
    generated: Path
    header: Path
    meta: Path
    plant_header: Path
    lib: Path
    static_lib: Path
    stamp: Path
    hmsim: Path
    batch: Path

    @property
    def sources(self) -> list[Path]:
        return sorted(self.generated.glob("*.c"))


def generated_dir(name: str) -> Path:
    return GENERATED / name


def paths(name: str | None = None, generated: Path | str | None = None, build: Path | str | None = None) -> Paths:
    """Paths of mechanism ``name`` (default: the registry's first).

    ``generated`` and ``build`` override the folders (tests build mutants
    and scratch copies elsewhere) without changing the file names."""
    name = name or default_mechanism()
    if name not in mechanisms() and generated is None:
        raise KeyError(f"unknown mechanism {name!r}; known: {', '.join(mechanisms())}")
    g = Path(generated) if generated is not None else generated_dir(name)
    b = Path(build) if build is not None else BUILD
    return Paths(name=name, generated=g, header=g / f"{name}.h", meta=g / f"{name}_meta.json",
                 plant_header=g / f"{name}_plant.h", lib=b / f"lib{name}.so", static_lib=b / f"lib{name}.a",
                 stamp=b / f"{name}.verified.json", hmsim=b / f"libhmsim_{name}.so",
                 batch=b / f"libhmbatch_{name}.so")


def cc() -> str:
    return os.environ.get("CC", "cc")


# The generated batch translation unit, compiled with FLAGS["batch"] added.
BATCH_SUFFIX = "_batch.c"


def is_batch_source(src: Path | str) -> bool:
    return Path(src).name.endswith(BATCH_SUFFIX)


def _run(cmd: list[str]) -> None:
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"compile failed: {shlex.join(cmd)}\n{r.stderr}")


def compile_shared(sources, out: Path | str, include=(), extra=(), flags=("strict", "shared"),
                   defines=(), link=(), vectorise=True) -> Path:
    """Compile ``sources`` into the shared library ``out``; raise with the
    compiler's output on failure (warnings are errors under ``strict``).

    A generated ``<p>_batch.c`` among them is compiled on its own with
    FLAGS["batch"] added (``vectorise=False``: as plain C99, like the rest)."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    common = [x for f in flags for x in FLAGS[f]] + list(extra) + [f"-D{d}" for d in defines]
    common += [f"-I{i}" for i in include]
    sources = [Path(s) for s in sources]
    objects = []
    if vectorise:
        for src in filter(is_batch_source, sources):
            obj = out.with_name(f"{out.name}.{src.stem}.{os.getpid()}.o")
            _run([cc(), *common, "-fPIC", *FLAGS["batch"], "-c", "-o", str(obj), str(src)])
            objects.append(obj)
        sources = [s for s in sources if not is_batch_source(s)]
    try:
        _run([cc(), *common, "-o", str(out), *map(str, sources), *map(str, objects), *link, *FLAGS["libs"]])
    finally:
        for obj in objects:
            obj.unlink(missing_ok=True)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m codegen.cbuild", description=__doc__)
    sub = ap.add_subparsers(dest="cmd", required=True)
    f = sub.add_parser("flags", help="print flag sets for make")
    f.add_argument("names", nargs="+", choices=sorted(FLAGS))
    sub.add_parser("mechanisms", help="print the registered mechanism names")
    pp = sub.add_parser("path", help="print one path of a mechanism")
    pp.add_argument("field", choices=sorted(Paths.__dataclass_fields__))
    pp.add_argument("--mechanism")
    args = ap.parse_args(argv)
    if args.cmd == "flags":
        print(" ".join(x for n in args.names for x in FLAGS[n]))
    elif args.cmd == "mechanisms":
        print(" ".join(mechanisms()))
    else:
        print(getattr(paths(args.mechanism), args.field))
    return 0


if __name__ == "__main__":
    sys.exit(main())
