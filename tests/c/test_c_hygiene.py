"""The generated C of every registered mechanism builds cleanly and
allocates nothing; the default one runs sanitizer-clean and refuses
non-finite input even under -ffast-math.  Flags come from codegen.cbuild."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

from hmgen.codegen import cbuild
from tests.harness_build import build

REPO = Path(__file__).resolve().parents[2]
DRIVER = REPO / "tests" / "csrc" / "asan_driver.c"
MECHANISMS = list(cbuild.mechanisms())

pytestmark = pytest.mark.skipif(not cbuild.paths().header.exists(), reason="generated/ is missing")


def _run(cmd, **kw):
    r = subprocess.run(cmd, capture_output=True, text=True, **kw)
    assert r.returncode == 0, f"{' '.join(map(str, cmd))}\nexit {r.returncode}\n{r.stdout}\n{r.stderr}"
    return r


@pytest.mark.parametrize("name", MECHANISMS)
def test_library_compiles_with_strict_warnings_and_does_not_allocate(tmp_path, name):
    """Every source compiles under FLAGS["strict"] without a word on stderr
    (not even a note), and nm -u of each object lists no malloc/calloc/
    realloc/free (nor their aligned or C++ cousins)."""
    forbidden = re.compile(r"^(malloc|calloc|realloc|free|aligned_alloc|posix_memalign|memalign|valloc|"
                           r"reallocarray|_Znwm|_Znam|_ZdlPv|_ZdaPv|alloca)(@.*)?$")
    seen = set()
    sources = cbuild.paths(name).sources
    assert sources, f"no sources for {name}"
    for src in sources:
        obj = tmp_path / (src.stem + ".o")
        r = _run([cbuild.cc(), *cbuild.FLAGS["strict"], "-fPIC", "-c", "-o", str(obj), str(src)])
        assert r.stderr.strip() == "", r.stderr
        und = _run(["nm", "-u", str(obj)]).stdout.split()
        syms = {s for s in und if s not in ("U", "w", "v")}
        bad = sorted(s for s in syms if forbidden.match(s))
        assert not bad, f"{src.name} references allocation symbols {bad}"
        seen |= syms
    print(name, "undefined symbols:", sorted(seen))


def test_sanitized_driver_sweep_runs_clean(tmp_path):
    """The driver's own sweep (every function at a spread of states of the
    parameter files, every mode, and the error paths) of the default
    mechanism under -fsanitize=address,undefined; tests/
    test_every_description_under_asan.py does every mechanism, fresh."""
    exe = build(DRIVER, tmp_path / "asan_driver", flags=("strict", "asan"))
    r = _run([str(exe)], env={"ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0", "UBSAN_OPTIONS": "print_stacktrace=1"},
             timeout=300)
    assert "calls OK" in r.stdout, r.stdout + r.stderr
    assert "runtime error" not in r.stderr and "AddressSanitizer" not in r.stderr, r.stderr


FAST_MATH_DRIVER = r"""
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include DRV_TABLE_HEADER
/* Prints, for a NaN/Inf in q and then in a mass: status, the expected
 * status, and the first output value (7.0 when untouched). */
int main(int argc, char **argv) {
    const int fdep = drv_find("dependent_angles"), fid = drv_find("inverse_dynamics");
    double p[DRV_NP], q[DRV_NQ], dq[DRV_NQ], ddq[DRV_NQ], dep[DRV_NDEP], tau[DRV_NQ];
    const double *in[4];
    double *out[1];
    double bad;
    int i, k, mass = 0, st;
    (void)argc;
    memcpy(p, DRV_PARAM_SETS[0], sizeof p);
    for (i = 0; i < DRV_NP; ++i)
        if (DRV_PARAM_ROLE[i] == DRV_P_MASS) mass = i;
    for (i = 0; i < DRV_NQ; ++i) dq[i] = ddq[i] = tau[i] = 0.0;
    in[0] = p; in[1] = q; in[2] = dq; in[3] = ddq;
    for (k = 0; k < 1000; ++k) { /* an assembled configuration */
        for (i = 0; i < DRV_NQ; ++i) q[i] = 0.1 + 0.37 * k * (i + 1);
        out[0] = dep;
        if (DRV_FUNCS[fdep].call(in, DRV_MODES[0], 0.0, out) == DRV_OK) break;
    }
    for (i = 0; i < DRV_NQ; ++i) tau[i] = 7.0;
    out[0] = tau;
    /* The bad value comes from the command line so the compiler cannot
     * see it; strtod of "nan"/"inf" gives the real thing. */
    bad = strtod(argv[1], NULL);
    i = DRV_NQ - 1;
    q[i] = bad;
    st = DRV_FUNCS[fid].call(in, DRV_MODES[0], 0.0, out);
    printf("%d %d %.1f\n", st, DRV_ERR_NONFINITE_INPUT, tau[0]);
    q[i] = 0.1;
    p[mass] = bad;
    st = DRV_FUNCS[fid].call(in, DRV_MODES[0], 0.0, out);
    printf("%d %d %.1f\n", st, DRV_ERR_INVALID_PARAMETERS, tau[0]);
    return 0;
}
"""


# Each value is a -ffast-math build of its own (~13 s); NaN in `make test`, the infinities in test-slow.
@pytest.mark.parametrize("bad", ["nan", pytest.param("inf", marks=pytest.mark.slow),
                                 pytest.param("-inf", marks=pytest.mark.slow)])
def test_nonfinite_inputs_are_refused_even_under_fast_math(tmp_path, bad):
    """Embedders build with their own flags; -ffast-math lets a compiler
    assume isfinite() is true.  The checks test exponent bits, so a NaN or
    Inf is still refused and the output left untouched."""
    src = tmp_path / "fm.c"
    src.write_text(FAST_MATH_DRIVER, encoding="utf-8")
    exe = build(src, tmp_path / "fm", flags=(), extra=["-std=c99", "-O2", "-ffast-math"])
    out = _run([str(exe), bad]).stdout.split("\n")
    for line in out[:2]:
        got, want, tau0 = line.split()
        assert got == want and tau0 == "7.0", out
