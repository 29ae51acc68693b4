"""The library integrates as a static archive, a CMake package and a pkg-config module.

`embedded/ci.sh` builds one C consumer against build/libfivebar.a, against a
CMake install through pkg-config and through find_package(fivebar), in-tree
through add_subdirectory, and a C++ consumer of both precisions' headers with
g++; every consumer must print the same torques as the first.  Skipped
without cmake (the pkg-config and CMake paths need it).
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]

# Slow (every consumer build: static, CMake, pkg-config, g++; ~30 s): `make test-slow`,
# which CI runs, as it runs embedded/ci.sh.
pytestmark = pytest.mark.slow


def _make_args() -> list[str]:
    top = (REPO / "Makefile").read_text()
    return [] if "embedded/embedded.mk" in top else ["-f", "Makefile", "-f", "embedded/embedded.mk"]


@pytest.mark.skipif(shutil.which("cmake") is None or shutil.which("pkg-config") is None,
                    reason="cmake or pkg-config not installed (apt-get install -y cmake pkg-config)")
def test_every_consumer_build_prints_the_same_torques(tmp_path):
    r = subprocess.run([str(REPO / "embedded" / "ci.sh"), str(tmp_path)], cwd=REPO, capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    for label in ("static library", "pkg-config", "find_package(fivebar)", "add_subdirectory", "g++ (C++11)"):
        assert re.search(rf"^ok: {re.escape(label)}", r.stdout, re.M), f"no 'ok: {label}' in\n{r.stdout}"


def test_static_library_exports_only_the_documented_api():
    """Every global symbol defined in build/libfivebar.a is a function the
    public headers declare (no CasADi helper leaks into a static link)."""
    r = subprocess.run(["make", "-s", *_make_args(), "lib-static"], cwd=REPO, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    nm = subprocess.run(["nm", "-g", "--defined-only", str(REPO / "build" / "libfivebar.a")],
                        capture_output=True, text=True, check=True).stdout
    defined = {line.split()[2] for line in nm.splitlines() if len(line.split()) == 3}
    headers = [p for p in (REPO / "generated" / "fivebar").glob("*.h") if not p.name.endswith("_plant.h")]
    declared = set()
    for h in headers:
        declared |= set(re.findall(r"FIVEBAR_API\s+[^;(]*?\b(\w+)\s*\(", h.read_text()))
    assert defined, "no global symbols in build/libfivebar.a"
    undocumented = sorted(defined - declared)
    assert not undocumented, f"{len(undocumented)} undocumented global symbols, e.g. {undocumented[:8]}"
