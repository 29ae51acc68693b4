"""examples/smc_1khz.c checks the sampled boundary layer's condition
dt Ks_i (D^-1)_ii / phi < 2 at start-up: built with the paper's phi = 0.2
rad/s at its 1 kHz it warns on stderr (one line per joint that breaks it)
and runs on; with its own phi = 2 rad/s it is silent and its stdout is the
same as before the check existed (no TAU line changes)."""

from __future__ import annotations

import shutil
import subprocess

import pytest

from hmgen.sim.cloop import REPO

CC = shutil.which("gcc") or shutil.which("cc")
GEN = REPO / "generated" / "fivebar"
EX = REPO / "examples"
STRICT = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic", f"-I{GEN}", f"-I{EX}"]


@pytest.fixture(scope="module")
def objects(tmp_path_factory):
    if CC is None:
        pytest.skip("no C compiler")
    d = tmp_path_factory.mktemp("smc_example")
    objs = []
    for src in sorted(GEN.glob("*.c")) + [EX / "example_io.c", EX / "example_io_host.c"]:
        obj = d / (src.stem + ".o")
        r = subprocess.run([CC, *STRICT, "-c", str(src), "-o", str(obj)], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        objs.append(str(obj))
    return d, objs


def _run(objects, *defines):
    d, objs = objects
    exe = d / ("smc" + "".join(x.replace("=", "_").replace(".", "p") for x in defines))
    r = subprocess.run([CC, *STRICT, *defines, str(EX / "smc_1khz.c"), *objs, "-lm", "-o", str(exe)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return subprocess.run([str(exe)], capture_output=True, text=True, timeout=120)


def test_the_papers_phi_at_1khz_is_warned_about_on_stderr(objects):
    r = _run(objects, "-DSMC_PHI=0.2")
    assert r.returncode == 0, r.stderr
    lines = r.stderr.splitlines()
    assert len(lines) == 2, r.stderr  # both joints: ~5.3 and ~16 against 2
    assert all(x.startswith("warning: ") and "boundary layer" in x for x in lines), r.stderr
    assert "joint 1" in lines[0] and "joint 2" in lines[1]
    assert "DONE" in r.stdout and "warning" not in r.stdout


@pytest.mark.parametrize("defines", [(), ("-DEXAMPLE_CONTROLLER_F32",)])
def test_the_examples_own_phi_is_silent(objects, defines):
    r = _run(objects, *defines)
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""
    assert "DONE" in r.stdout
