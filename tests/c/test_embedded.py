"""The example controller gives the same torques on a Cortex-M4F (QEMU) as on the host.

`examples/smc_1khz.c` (sliding mode with a boundary layer at 1 kHz on a
simulated plant) is cross-built by `make embedded-examples`, run on QEMU's
mps2-an386, and built again with the host compiler.  The example prints
each torque as the bits of an IEEE double, so the comparison is exact up
to the stated tolerances, all relative to the largest torque of the run:

- double controller, target vs host: 1e-12.  Both are IEEE double with the
  same operations; only the libm (newlib vs glibc) differs, by an ulp or so
  per sin/cos/atan2/sqrt.  The loop is contracting, so these do not grow:
  measured 2e-14.
- float controller vs the double one, and float on target vs float on host:
  2e-4.  Float round-off (6e-8) amplified by the cancellation between the
  law's terms and carried by the closed loop; measured 1.3e-5 and 7e-6.
  A wrong law, gain or precision mix-up is off by far more than 1e-2.

Skipped, with the packages to install, when the cross toolchain or QEMU is
missing.
"""

from __future__ import annotations

import shutil
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "embedded"))
import qemu  # noqa: E402  (embedded/qemu.py: the same runner `make embedded` uses)

EMB = REPO / "build" / "embedded"
APT = "apt-get install -y gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm"
HOST_CC = shutil.which("cc") or shutil.which("gcc")
TOL_F64 = 1e-12
TOL_F32 = 2e-4

# Slow (a cross build and QEMU runs, ~1 min): `make test-slow`, which CI runs
# after installing the toolchain; `make embedded` does the same work.
pytestmark = [pytest.mark.slow, pytest.mark.skipif(
    not (shutil.which("arm-none-eabi-gcc") and shutil.which("qemu-system-arm") and HOST_CC),
    reason=f"cross toolchain or QEMU missing: {APT}")]


def _make_args() -> list[str]:
    # Until the top Makefile includes the fragment, name both files.
    top = (REPO / "Makefile").read_text()
    return [] if "embedded/embedded.mk" in top else ["-f", "Makefile", "-f", "embedded/embedded.mk"]


@pytest.fixture(scope="module")
def precisions() -> list[str]:
    return ["f64", "f32"] if (REPO / "generated" / "fivebar" / "fivebar_f32.h").exists() else ["f64"]


@pytest.fixture(scope="module")
def target_runs(precisions) -> dict[str, str]:
    r = subprocess.run(["make", "-s", *_make_args(), "embedded-examples"], cwd=REPO, capture_output=True, text=True)
    assert r.returncode == 0, f"make embedded-examples failed\n{r.stdout}\n{r.stderr}"
    out = {}
    for p in precisions:
        run = qemu.run(EMB / f"smc_1khz_{p}.elf", timeout=120)
        assert run.returncode == 0, f"{p} example failed on QEMU (status {run.returncode})\n{run.output[-2000:]}\n{run.stderr}"
        out[p] = run.output
    return out


@pytest.fixture(scope="module")
def host_runs(precisions, tmp_path_factory) -> dict[str, str]:
    d = tmp_path_factory.mktemp("host_example")
    gen = REPO / "generated" / "fivebar"
    ex = REPO / "examples"
    strict = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic", f"-I{gen}", f"-I{ex}"]
    # The library objects once, linked into both precisions' examples.
    objs = []
    for src in sorted(gen.glob("*.c")) + [ex / "example_io.c", ex / "example_io_host.c"]:
        obj = d / (src.stem + ".o")
        r = subprocess.run([HOST_CC, *strict, "-c", str(src), "-o", str(obj)], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        objs.append(str(obj))
    out = {}
    for p in precisions:
        exe = d / f"smc_{p}"
        flags = ["-DEXAMPLE_CONTROLLER_F32"] if p == "f32" else []
        r = subprocess.run([HOST_CC, *strict, *flags, str(ex / "smc_1khz.c"), *objs, "-lm", "-o", str(exe)],
                           capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        r = subprocess.run([str(exe)], capture_output=True, text=True, timeout=60)
        assert r.returncode == 0, r.stdout[-2000:] + r.stderr
        out[p] = r.stdout
    return out


def torques(text: str) -> np.ndarray:
    """(ticks, 2) torques [N m] from the TAU lines, decoded from their bits."""
    rows = []
    for line in text.splitlines():
        f = line.split()
        if f and f[0] == "TAU":
            assert int(f[1]) == len(rows), f"tick {f[1]} out of order"
            rows.append([struct.unpack(">d", bytes.fromhex(h))[0] for h in f[2:4]])
    assert rows, "no TAU lines"
    return np.array(rows)


def assert_close(a: np.ndarray, b: np.ndarray, tol: float, what: str):
    assert a.shape == b.shape, f"{what}: {a.shape} vs {b.shape} ticks"
    for j in range(a.shape[1]):
        scale = np.max(np.abs(b[:, j]))
        err = np.max(np.abs(a[:, j] - b[:, j]))
        k = int(np.argmax(np.abs(a[:, j] - b[:, j])))
        assert err <= tol * scale, (f"{what}, joint {j + 1}: max |dtau| {err:.3e} N m at tick {k} "
                                    f"({a[k, j]!r} vs {b[k, j]!r}) > {tol:g} x {scale:.3e}")


def test_double_controller_on_target_matches_host(target_runs, host_runs):
    assert_close(torques(target_runs["f64"]), torques(host_runs["f64"]), TOL_F64, "f64 QEMU vs host")


def test_float_controller_on_target_matches_host_float(target_runs, host_runs, precisions):
    if "f32" not in precisions:
        pytest.skip("generated/fivebar/fivebar_f32.h not generated")
    assert_close(torques(target_runs["f32"]), torques(host_runs["f32"]), TOL_F32, "f32 QEMU vs f32 host")


def test_float_controller_on_target_tracks_double_controller(target_runs, host_runs, precisions):
    if "f32" not in precisions:
        pytest.skip("generated/fivebar/fivebar_f32.h not generated")
    assert_close(torques(target_runs["f32"]), torques(host_runs["f64"]), TOL_F32, "f32 QEMU vs f64 host")


def test_example_runs_every_tick_and_reports_tracking(target_runs):
    for p, text in target_runs.items():
        done = [l.split() for l in text.splitlines() if l.startswith("DONE")]
        assert len(done) == 1 and int(done[0][1]) == len(torques(text)), f"{p}: {done}"
        rms_urad = [int(x) for x in done[0][2:4]]
        # 20 mrad initial offset decays through the boundary layer: the rms
        # over 1 s must stay below the offset, and above zero.
        assert all(0 < e < 20000 for e in rms_urad), f"{p}: rms errors {rms_urad} urad"
