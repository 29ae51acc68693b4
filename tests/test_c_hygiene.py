"""The generated C builds cleanly, allocates nothing, and runs sanitizer-clean."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
GENERATED = REPO / "generated"
DRIVER = REPO / "tests" / "csrc" / "asan_driver.c"
CC = shutil.which("cc") or shutil.which("gcc")
STRICT = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic"]

pytestmark = pytest.mark.skipif(not (GENERATED / "fivebar.h").exists() or CC is None,
                                reason="generated/ or a C compiler is missing")


def _sources():
    return sorted(str(p) for p in GENERATED.glob("*.c"))


def _run(cmd, **kw):
    r = subprocess.run(cmd, capture_output=True, text=True, **kw)
    assert r.returncode == 0, f"{' '.join(cmd)}\nexit {r.returncode}\n{r.stdout}\n{r.stderr}"
    return r


def test_library_compiles_with_strict_warnings(tmp_path):
    r = _run([CC, *STRICT, "-fPIC", "-shared", "-o", str(tmp_path / "libfivebar.so"), *_sources(), "-lm"])
    assert r.stderr.strip() == "", r.stderr  # not even a note


def test_object_files_do_not_allocate(tmp_path):
    """nm -u of every object lists no malloc/calloc/realloc/free (nor their
    aligned or C++ cousins); the undefined symbols are libm and libc basics."""
    forbidden = re.compile(r"^(malloc|calloc|realloc|free|aligned_alloc|posix_memalign|memalign|valloc|"
                           r"reallocarray|_Znwm|_Znam|_ZdlPv|_ZdaPv|alloca)(@.*)?$")
    seen = set()
    for src in _sources():
        obj = tmp_path / (Path(src).stem + ".o")
        _run([CC, *STRICT, "-fPIC", "-c", "-o", str(obj), src])
        und = _run(["nm", "-u", str(obj)]).stdout.split()
        syms = {s for s in und if s not in ("U", "w", "v")}
        bad = sorted(s for s in syms if forbidden.match(s))
        assert not bad, f"{Path(src).name} references allocation symbols {bad}"
        seen |= syms
    print("undefined symbols:", sorted(seen))


def test_sanitized_driver_runs_clean(tmp_path):
    """All functions at 576 Table 1 states plus error paths under
    -fsanitize=address,undefined -fno-sanitize-recover=all."""
    exe = tmp_path / "asan_driver"
    _run([CC, "-std=c99", "-O1", "-g", "-Wall", "-Wextra", "-Werror", "-pedantic",
          "-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer",
          "-I", str(GENERATED), str(DRIVER), *_sources(), "-lm", "-o", str(exe)])
    r = _run([str(exe)], env={"ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0", "UBSAN_OPTIONS": "print_stacktrace=1"},
             timeout=120)
    assert "calls OK" in r.stdout, r.stdout + r.stderr
    assert "runtime error" not in r.stderr and "AddressSanitizer" not in r.stderr, r.stderr


FAST_MATH_DRIVER = r"""
#include "fivebar.h"
#include <math.h>
#include <stdio.h>
#include <string.h>
int main(int argc, char **argv) {
    double p[FIVEBAR_NP] = {0.08, 0.1, 0.25, 0.25, 0.25, 0.006, 0.028, 0.125, 0.125,
                            0.91, 0.28, 0.38, 0.38, 0.000847, 0.00063, 0.004002, 0.004002, 9.81};
    double q[2] = {0.4, 0.0}, dq[2] = {1.0, 0.0}, ddq[2] = {0.0, 0.0}, tau[2] = {7.0, 7.0};
    double bad;
    /* The bad value comes from the command line so the compiler cannot
     * see it; strtod of "nan"/"inf" gives the real thing. */
    (void)argc;
    bad = strtod(argv[1], NULL);
    q[1] = bad;
    printf("%d %d %.1f\n", fivebar_inverse_dynamics(p, 1, q, dq, ddq, tau), FIVEBAR_ERR_NONFINITE_INPUT, tau[0]);
    q[1] = 0.0;
    p[11] = bad;
    printf("%d %d %.1f\n", fivebar_inverse_dynamics(p, 1, q, dq, ddq, tau), FIVEBAR_ERR_INVALID_PARAMETERS, tau[0]);
    return 0;
}
"""


@pytest.mark.parametrize("bad", ["nan", "inf", "-inf"])
def test_nonfinite_inputs_are_refused_even_under_fast_math(tmp_path, bad):
    """Embedders build with their own flags; -ffast-math lets a compiler
    assume isfinite() is true.  The checks test exponent bits, so a NaN or
    Inf is still refused and the output left untouched."""
    src = tmp_path / "fm.c"
    src.write_text(FAST_MATH_DRIVER.replace("#include <string.h>", "#include <string.h>\n#include <stdlib.h>"),
                   encoding="utf-8")
    exe = tmp_path / "fm"
    _run([CC, "-std=c99", "-O2", "-ffast-math", f"-I{GENERATED}", "-o", str(exe), str(src), *_sources(), "-lm"])
    out = _run([str(exe), bad]).stdout.split("\n")
    for line in out[:2]:
        got, want, tau0 = line.split()
        assert got == want and tau0 == "7.0", out
