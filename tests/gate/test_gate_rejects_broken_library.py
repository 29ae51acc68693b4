"""The gate must be able to fail: broken libraries get no stamp, for the
five-bar and for another mechanism (the slider-crank).

Mutants are built from a temporary copy of the mechanism's generated
sources (never the real ones): a flipped sign in the CasADi arithmetic near
the start and in the middle of the double-precision model bodies, a
constant perturbed by 1e-6 relative (far below what a visual review would
notice, far above the gate's 1e-9 tolerance), and a wrapper library that
hands every function the other assembly mode.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from hmgen.codegen import cbuild
from tests.conftest import parameter_files

REPO = Path(__file__).resolve().parents[2]
CC = shutil.which(cbuild.cc())
# The slider-crank's mutants run in `make test`; the five-bar's (~16 s each)
# and the seven-bar's in make test-slow.
MUTATED = (pytest.param("fivebar", marks=pytest.mark.slow), "slidercrank", "sevenbar")

pytestmark = pytest.mark.skipif(CC is None, reason="no C compiler")

_PLUS = re.compile(r"^(\s*a\d+=\(a\d+)\+(a\d+\);)\s*$")
_LITERAL = re.compile(r"^(\s*a\d+=)(-?\d\.\d{16}e[-+]\d\d)(;)\s*$")


def _copy(name: str, tmp: Path) -> cbuild.Paths:
    gen = tmp / "generated"
    gen.mkdir()
    for f in cbuild.paths(name).generated.iterdir():
        if f.is_file():
            shutil.copy2(f, gen / f.name)
    return cbuild.paths(name, generated=gen, build=tmp / "build")


def _model_file(gen: Path) -> Path:
    for f in sorted(gen.iterdir()):
        if f.is_file() and "_f32" not in f.name and "casadi_f0" in f.read_text(encoding="utf-8"):
            return f
    raise AssertionError(f"no double-precision CasADi body in {gen}")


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


def _build_mode_swapped(paths: cbuild.Paths, tmp: Path) -> Path:
    """Every exported function renamed real_*, then a wrapper passing -mode."""
    meta = json.loads(paths.meta.read_text(encoding="utf-8"))
    objs = []
    for c in paths.sources:
        o = tmp / (c.stem + ".o")
        subprocess.run([CC, "-std=c99", "-O0", "-fPIC", "-c", f"-I{paths.generated}", "-o", str(o), str(c)],
                       check=True)
        objs.append(str(o))
    combined = tmp / "combined.o"
    subprocess.run(["ld", "-r", "-o", str(combined), *objs], check=True)
    names = [fn["name"] for fn in meta["functions"]]
    subprocess.run(["objcopy", *[f"--redefine-sym={n}=real_{n}" for n in names], str(combined)], check=True)
    src = ["/* mode-swapping wrapper: a deliberately broken library */"]
    for fn in meta["functions"]:
        params = ", ".join(f"{a['ctype']} {a['name']}" for a in fn["args"])
        call = ", ".join(("-" + a["name"]) if a["role"] == "mode" else a["name"] for a in fn["args"])
        src.append(f"int real_{fn['name']}({params});")
        src.append(f"int {fn['name']}({params}) {{ return real_{fn['name']}({call}); }}")
    wrapper = tmp / "wrapper.c"
    wrapper.write_text("\n".join(src) + "\n", encoding="utf-8")
    so = tmp / "libbroken.so"
    # <p>_status_message is not in meta["functions"] and passes through
    subprocess.run([CC, "-std=c99", "-fPIC", "-shared", "-o", str(so), str(wrapper), str(combined), "-lm"],
                   check=True)
    return so


def _run_gate(name: str, lib: Path, paths: cbuild.Paths, stamp: Path):
    return subprocess.run([sys.executable, "-m", "hmgen.verify", "--mechanism", name, "--lib", str(lib),
                           "--generated", str(paths.generated), "--stamp", str(stamp), "--states", "6",
                           "--params", *map(str, parameter_files(name))],
                          cwd=REPO, capture_output=True, text=True, timeout=600)


# A known gap, kept visible: the seven-bar's middle literal falls in the
# regressor's body, and scaling it by 1e-6 moves Y theta by less than the
# gate's tolerance at the few states this test samples.  strict: the day the
# gate catches it, this xfail fails and must go.
# The regressor is checked as Y theta = tau, which weighs each column by its
# theta: a 1e-6 change of a constant in a column whose theta is small moves tau
# by less than the gate's 1e-9 of the term magnitudes.  Which constant is "the
# middle one" depends on the emitted bodies, so this entry moves when they do.
# None at present: with the re-ordered bodies both middle constants are caught.
_KNOWN_GAPS: dict[tuple[str, str], str] = {}


@pytest.mark.parametrize("name", MUTATED)
@pytest.mark.parametrize("kind", ["sign-first", "sign-middle", "constant-1e-6", "mode-swapped"])
def test_gate_rejects_broken_library(name, kind, tmp_path, request):
    if (kind, name) in _KNOWN_GAPS:
        request.applymarker(pytest.mark.xfail(reason=_KNOWN_GAPS[(kind, name)], strict=True))
    paths = _copy(name, tmp_path)
    if kind == "mode-swapped":
        lib, what = _build_mode_swapped(paths, tmp_path), "wrapper passing -mode"
    else:
        what = _mutate(paths.generated, kind)
        lib = cbuild.compile_shared(paths.sources, paths.lib, include=[paths.generated], flags=("shared",))
    stamp = paths.stamp
    stamp.parent.mkdir(parents=True, exist_ok=True)
    stamp.write_text('{"generated_sha256": "stale"}\n')  # a stale stamp must be removed
    r = _run_gate(name, lib, paths, stamp)
    assert r.returncode == 1, f"gate accepted a broken {name} library ({what}):\n{r.stdout}\n{r.stderr}"
    assert f"GATE FAILED for {name}" in r.stderr, r.stderr
    assert not stamp.exists(), "gate left a stamp behind for a broken library"


@pytest.mark.parametrize("name", MUTATED)
def test_gate_accepts_the_unmodified_library(name, tmp_path):
    """Control for the mutants: the same pipeline on an untouched copy passes."""
    paths = _copy(name, tmp_path)
    lib = cbuild.compile_shared(paths.sources, paths.lib, include=[paths.generated], flags=("shared",))
    r = _run_gate(name, lib, paths, paths.stamp)
    assert r.returncode == 0, r.stdout + r.stderr
    body = json.loads(paths.stamp.read_text())
    from hmgen.runtime.stamp import generated_hash

    assert body["generated_sha256"] == generated_hash(paths.generated)
    assert body["gate"]["mechanism"] == name


def test_gate_cli_refuses_an_unknown_mechanism():
    r = subprocess.run([sys.executable, "-m", "hmgen.verify", "--mechanism", "ninebar"], cwd=REPO,
                       capture_output=True, text=True)
    assert r.returncode == 2 and "unknown mechanism 'ninebar'" in r.stderr and not r.stdout


# --------------------------------------------- one form changed, the others intact
_WS_LITERAL = re.compile(r"^(\s*wv\[\d+\]=)(-?\d\.\d{16}e[-+]\d\d)(f?;)\s*$")
_F32_LITERAL = re.compile(r"^(\s*a\d+=)(-?\d\.\d{16}e[-+]\d\d)(f;)\s*$")
# (bodies file suffix, literal pattern, relative change).  The double
# bounded-stack form must equal the flat form bit for bit, so 1e-6 is far
# more than enough; the f32 form is held to its conditioning bound, against
# which 1e-3 (the size of change the issue tried) must show.
FORM_MUTANTS = {
    "bounded-stack double": ("_bodies.inc", _WS_LITERAL, 1e-6),
    "f32 flat": ("_f32_bodies.inc", _F32_LITERAL, 1e-3),
    "bounded-stack f32": ("_f32_bodies.inc", _WS_LITERAL, 1e-3),
}


def _mutate_form(gen: Path, name: str, form: str) -> str:
    suffix, pattern, rel = FORM_MUTANTS[form]
    f = gen / f"{name}{suffix}"
    lines = f.read_text(encoding="utf-8").splitlines(keepends=True)
    # the first literal of the inverse-dynamics body of that form
    start = next(i for i, ln in enumerate(lines) if ln.startswith("static int") and
                 ("_cg_inverse_dynamics_ws(" in ln if pattern is _WS_LITERAL else
                  "casadi_f" in ln and "_ws(" not in ln and i > next(j for j, m in enumerate(lines)
                                                                      if "_cg_inverse_dynamics_ws(" in m)))
    i = next(k for k in range(start, len(lines)) if pattern.match(lines[k]))
    m = pattern.match(lines[i])
    new = f"{m.group(1)}{float(m.group(2)) * (1 + rel):.16e}{m.group(3)}\n"
    old, lines[i] = lines[i], new
    f.write_text("".join(lines), encoding="utf-8")
    return f"{f.name}:{i + 1}: {old.strip()} -> {new.strip()}"


@pytest.mark.parametrize("form", sorted(FORM_MUTANTS))
def test_gate_rejects_a_constant_changed_in_one_form_only(form, tmp_path):
    name = "slidercrank"
    paths = _copy(name, tmp_path)
    what = _mutate_form(paths.generated, name, form)
    lib = cbuild.compile_shared(paths.sources, paths.lib, include=[paths.generated], flags=("shared",))
    r = _run_gate(name, lib, paths, paths.stamp)
    assert r.returncode == 1, f"gate accepted a library whose {form} form differs ({what}):\n{r.stdout}"
    assert not paths.stamp.exists()
    assert "form" in r.stderr + r.stdout
