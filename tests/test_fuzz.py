"""Short fuzz of the C API under AddressSanitizer + UBSan (tests/fuzz/).

The harness itself checks every call (valid status, allowed by the rules,
finite outputs on OK, sentinels untouched on failure, inputs unmodified);
here we build it, run ~1e5 calls and require zero violations and zero
sanitizer reports.  `make fuzz` runs the long (>= 1e6 calls) variant.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
FUZZ_DIR = REPO / "tests" / "fuzz"
META = REPO / "generated" / "fivebar_meta.json"
CFLAGS = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic"]
SAN = ["-g", "-fno-omit-frame-pointer", "-fsanitize=address,undefined", "-fno-sanitize-recover=all"]
SHORT_CALLS = 100_000


def _cc() -> str:
    cc = os.environ.get("CC", "cc")
    if shutil.which(cc) is None:
        pytest.skip(f"no C compiler ({cc})")
    return cc


@pytest.fixture(scope="module")
def fuzz_bin(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("fuzz") / "fuzz_api"
    gen = sorted(str(p) for p in (REPO / "generated").glob("*.c"))
    cmd = [_cc(), *CFLAGS, *SAN, "-I", str(REPO / "generated"), "-o", str(out), str(FUZZ_DIR / "fuzz_api.c"),
           *gen, "-lm"]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0 and "sanitize" in r.stderr and "cannot find" in r.stderr:
        pytest.skip(f"sanitizer runtime not installed: {r.stderr.strip()[:200]}")
    assert r.returncode == 0, f"fuzz harness does not build:\n{' '.join(cmd)}\n{r.stderr}"
    return out


def test_harness_covers_every_exported_function(fuzz_bin):
    """The harness's function table is the API in fivebar_meta.json, with
    every argument in order, plus fivebar_status_message."""
    meta = json.loads(META.read_text())
    listed = subprocess.run([str(fuzz_bin), "--list"], capture_output=True, text=True, check=True).stdout.split("\n")
    listed = [ln.split() for ln in listed if ln.strip()]
    expected = [[fn["name"], *[a["name"] for a in fn["args"]]] for fn in meta["functions"]]
    # the harness names both parameter vectors "p"
    norm = [[w if w != "p_hat" else "p" for w in e] for e in expected]
    assert listed[:-1] == norm
    assert listed[-1] == ["fivebar_status_message"]


def test_short_fuzz_has_no_violation_and_no_sanitizer_finding(fuzz_bin):
    env = dict(os.environ, ASAN_OPTIONS="abort_on_error=0:detect_leaks=1",
               UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1")
    r = subprocess.run([str(fuzz_bin), "20240607", str(SHORT_CALLS)], capture_output=True, text=True, env=env,
                       timeout=120)
    report = r.stdout + r.stderr
    assert "ERROR: AddressSanitizer" not in report, report
    assert "runtime error" not in report, report  # UBSan
    assert r.returncode == 0, report
    m = re.search(r"calls=(\d+)", r.stdout)
    assert m and int(m.group(1)) >= SHORT_CALLS, report
    assert "violations: 0" in r.stdout, report
    # every adversarial class was actually exercised and refused
    for cls, status in [("NULL pointer", "NULL_POINTER"), ("invalid mode", "INVALID_MODE"),
                        ("invalid parameter", "INVALID_PARAMETERS"), ("NaN/+-Inf", "NONFINITE_INPUT"),
                        ("negative gain", "INVALID_GAIN"), ("near-singular", "SINGULAR"),
                        ("all masses and inertias zero", "SINGULAR_INERTIA")]:
        line = next(ln for ln in r.stdout.splitlines() if ln.startswith(cls))
        assert re.search(rf"\b{status}=\d+", line), line
