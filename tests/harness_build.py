"""Build the C harnesses (tests/csrc, tests/fuzz) for one mechanism.

The harnesses include the function table tests/drivertable.py writes from
the library's meta.json; flags and the compiler come from codegen.cbuild.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from hmgen.codegen import cbuild
from tests import drivertable, fresh

REPO = Path(__file__).resolve().parent.parent
PARAM_FILES = sorted((REPO / "params").glob("*.toml"))


def build(src: Path, out: Path, name: str | None = None, generated: Path | None = None, flags=("strict",),
          extra=()) -> Path:
    """Compile harness ``src`` with mechanism ``name``'s sources (default:
    the committed folder) into executable ``out``; skip if a sanitizer
    runtime is missing, fail with the compiler's output otherwise."""
    paths = cbuild.paths(name, generated=generated)
    meta = drivertable.load(paths.meta)
    table = out.parent / f"{paths.name}_drivertable.h"
    table.write_text(drivertable.render(meta, PARAM_FILES), encoding="utf-8")
    cmd = [cbuild.cc(), *[x for f in flags for x in cbuild.FLAGS[f]], *extra, f"-I{paths.generated}",
           f"-I{table.parent}", f'-DDRV_TABLE_HEADER="{table.name}"', "-o", str(out), str(src),
           *map(str, fresh.double_sources(paths.generated, meta)), *cbuild.FLAGS["libs"]]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0 and "sanitize" in r.stderr and ("cannot find" in r.stderr or "unrecognized" in r.stderr):
        pytest.skip(f"sanitizer runtime not installed: {r.stderr.strip()[:200]}")
    assert r.returncode == 0, f"{src.name} does not build:\n{' '.join(cmd)}\n{r.stderr}"
    return out
