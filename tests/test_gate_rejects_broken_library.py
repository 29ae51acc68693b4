"""The gate must be able to fail: broken libraries get no stamp.

Mutants are built from a temporary copy of generated/ (never the real one):
a flipped sign in the CasADi arithmetic near the start and in the middle of
the model file, a constant perturbed by 1e-6 relative (far below what a
visual review would notice, far above the gate's 1e-9 tolerance), and a
wrapper library that hands every function the other assembly mode.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
GENERATED = REPO / "generated"
CC = shutil.which("cc") or shutil.which("gcc")

pytestmark = pytest.mark.skipif(not (GENERATED / "fivebar.h").exists() or CC is None,
                                reason="generated/ or a C compiler is missing")

_PLUS = re.compile(r"^(\s*a\d+=\(a\d+)\+(a\d+\);)\s*$")
_LITERAL = re.compile(r"^(\s*a\d+=)(-?\d\.\d{16}e[-+]\d\d)(;)\s*$")


def _model_file(gen: Path) -> Path:
    for f in sorted(gen.glob("*.c")):
        if "casadi_f0" in f.read_text(encoding="utf-8"):
            return f
    raise AssertionError("no CasADi-generated C file in generated/")


def _mutate(gen: Path, kind: str) -> str:
    f = _model_file(gen)
    lines = f.read_text(encoding="utf-8").splitlines(keepends=True)
    if kind.startswith("sign"):
        hits = [i for i, ln in enumerate(lines) if _PLUS.match(ln)]
        i = hits[0] if kind == "sign-first" else hits[len(hits) // 2]
        new = _PLUS.sub(r"\1-\2", lines[i].rstrip("\n")) + "\n"
    else:
        hits = [i for i, ln in enumerate(lines) if _LITERAL.match(ln)]
        i = hits[len(hits) // 2]
        m = _LITERAL.match(lines[i])
        new = f"{m.group(1)}{float(m.group(2)) * (1 + 1e-6):.16e}{m.group(3)}\n"
    old = lines[i]
    lines[i] = new
    f.write_text("".join(lines), encoding="utf-8")
    return f"{f.name}:{i + 1}: {old.strip()} -> {new.strip()}"


def _build(gen: Path, out: Path, extra=()):
    subprocess.run([CC, "-std=c99", "-O0", "-fPIC", "-shared", "-o", str(out), *map(str, sorted(gen.glob("*.c"))),
                    *extra, "-lm"], check=True, capture_output=True, text=True)


def _build_mode_swapped(gen: Path, tmp: Path) -> Path:
    """Every exported function renamed real_*, then a wrapper with -mode."""
    meta = json.loads((gen / "fivebar_meta.json").read_text(encoding="utf-8"))
    objs = []
    for c in sorted(gen.glob("*.c")):
        o = tmp / (c.stem + ".o")
        subprocess.run([CC, "-std=c99", "-O0", "-fPIC", "-c", "-o", str(o), str(c)], check=True)
        objs.append(str(o))
    combined = tmp / "combined.o"
    subprocess.run(["ld", "-r", "-o", str(combined), *objs], check=True)
    names = [fn["name"] for fn in meta["functions"]]
    subprocess.run(["objcopy", *[f"--redefine-sym={n}=real_{n}" for n in names], str(combined)], check=True)
    src = ["/* mode-swapping wrapper: a deliberately broken library */"]
    for fn in meta["functions"]:
        params = ", ".join(f"{a['ctype']} {a['name']}" for a in fn["args"])
        call = ", ".join(("-" + a["name"]) if a["name"] == "mode" else a["name"] for a in fn["args"])
        src.append(f"int real_{fn['name']}({params});")
        src.append(f"int {fn['name']}({params}) {{ return real_{fn['name']}({call}); }}")
    wrapper = tmp / "wrapper.c"
    wrapper.write_text("\n".join(src) + "\n", encoding="utf-8")
    so = tmp / "libbroken.so"
    # fivebar_status_message is not in meta["functions"] and passes through
    subprocess.run([CC, "-std=c99", "-fPIC", "-shared", "-o", str(so), str(wrapper), str(combined), "-lm"],
                   check=True)
    return so


def _run_gate(lib: Path, gen: Path, stamp: Path):
    return subprocess.run([sys.executable, "-m", "tests.reference.gate", "--lib", str(lib), "--generated", str(gen),
                           "--stamp", str(stamp), "--states", "8"],
                          cwd=REPO, capture_output=True, text=True, timeout=300)


@pytest.mark.parametrize("kind", ["sign-first", "sign-middle", "constant-1e-6", "mode-swapped"])
def test_gate_rejects_broken_library(kind, tmp_path):
    gen = tmp_path / "generated"
    shutil.copytree(GENERATED, gen)
    if kind == "mode-swapped":
        lib, what = _build_mode_swapped(gen, tmp_path), "wrapper passing -mode"
    else:
        what = _mutate(gen, kind)
        lib = tmp_path / "libfivebar.so"
        _build(gen, lib)
    stamp = tmp_path / "build" / "verified.json"
    stamp.parent.mkdir()
    stamp.write_text('{"generated_sha256": "stale"}\n')  # a stale stamp must be removed
    r = _run_gate(lib, gen, stamp)
    assert r.returncode != 0, f"gate accepted a broken library ({what}):\n{r.stdout}\n{r.stderr}"
    assert "GATE FAILED" in r.stderr, r.stderr
    assert not stamp.exists(), "gate left a stamp behind for a broken library"


def test_gate_accepts_the_unmodified_library(tmp_path):
    """Control for the mutants: the same pipeline on an untouched copy passes."""
    gen = tmp_path / "generated"
    shutil.copytree(GENERATED, gen)
    lib = tmp_path / "libfivebar.so"
    _build(gen, lib)
    stamp = tmp_path / "verified.json"
    r = _run_gate(lib, gen, stamp)
    assert r.returncode == 0, r.stdout + r.stderr
    body = json.loads(stamp.read_text())
    from sim.stamp import generated_hash

    assert body["generated_sha256"] == generated_hash(gen)
