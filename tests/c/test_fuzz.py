"""Short fuzz of the C API under AddressSanitizer + UBSan (tests/fuzz/).

The harness itself checks every call (valid status, allowed by the rules,
finite outputs on OK, sentinels untouched on failure, inputs unmodified);
here we build it for the default mechanism, run ~1e5 calls and require
zero violations and zero sanitizer reports.  `make fuzz` runs the long
(>= 1e6 calls) variant; `make fuzz MECH=name` another mechanism.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
from pathlib import Path

import pytest

from hmgen.codegen import cbuild
from tests.harness_build import build

REPO = Path(__file__).resolve().parents[2]
FUZZ_DIR = REPO / "tests" / "fuzz"
SHORT_CALLS = 100_000


@pytest.fixture(scope="module")
def fuzz_bin(tmp_path_factory) -> Path:
    return build(FUZZ_DIR / "fuzz_api.c", tmp_path_factory.mktemp("fuzz") / "fuzz_api", flags=("strict", "asan"))


def test_harness_covers_every_exported_function(fuzz_bin):
    """The harness's function table is the API in meta.json, with every
    argument in order, plus the status message function."""
    meta = json.loads(cbuild.paths().meta.read_text())
    listed = subprocess.run([str(fuzz_bin), "--list"], capture_output=True, text=True, check=True).stdout.split("\n")
    listed = [ln.split() for ln in listed if ln.strip()]
    expected = [[fn["name"], *[a["name"] for a in fn["args"]]] for fn in meta["functions"]]
    assert listed[:-1] == expected
    assert listed[-1] == [f"{meta['prefix']}_status_message"]


def test_short_fuzz_has_no_violation_and_no_sanitizer_finding(fuzz_bin):
    env = dict(os.environ, ASAN_OPTIONS="abort_on_error=0:detect_leaks=1",
               UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1")
    r = subprocess.run([str(fuzz_bin), "20240607", str(SHORT_CALLS)], capture_output=True, text=True, env=env,
                       timeout=300)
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
