"""codegen/ emits a working, checked C library for any description, not
only the five-bar: here a slider-crank (one independent coordinate, a
prismatic joint), generated into a temporary folder, compiled with the
strict flags and compared with the derivation it came from."""

from __future__ import annotations

import ctypes
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from derive.mechanisms.slidercrank import SLIDER_CRANK
from derive.model import derive_model

REPO = Path(__file__).resolve().parent.parent
STRICT = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic"]
PS = [0.04, 0.15, 0.015, 0.05, 0.3, 0.2, 0.5, 1e-4, 6e-4, 9.81]
DP = ctypes.POINTER(ctypes.c_double)


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    out = tmp_path_factory.mktemp("slidercrank")
    subprocess.run([sys.executable, "-m", "codegen", "--mechanism", "derive.mechanisms.slidercrank:SLIDER_CRANK",
                    "--out", str(out), "--quiet"], cwd=REPO, check=True)
    so = out / "libslidercrank.so"
    r = subprocess.run(["cc", *STRICT, "-fPIC", "-shared", "-fvisibility=hidden", "-o", str(so),
                        *sorted(str(p) for p in out.glob("*.c")), "-lm"], capture_output=True, text=True)
    assert r.returncode == 0 and not r.stderr.strip(), r.stderr
    meta = json.loads((out / "slidercrank_meta.json").read_text(encoding="utf-8"))
    return ctypes.CDLL(str(so)), meta


def _call(lib, name, *arrays_and_scalars, n_out):
    out = np.full(n_out, 7.0)
    args = []
    for a in arrays_and_scalars:
        if isinstance(a, int):
            args.append(ctypes.c_int(a))
        else:
            args.append(np.ascontiguousarray(a, dtype=float).ctypes.data_as(DP))
    st = getattr(lib, name)(*args, out.ctypes.data_as(DP))
    return st, out


def test_slider_crank_library_matches_its_derivation(lib):
    so, meta = lib
    assert meta["nq"] == 1 and meta["np"] == len(PS)
    model = derive_model(SLIDER_CRANK)
    tau_sym = model.lambdify(model.dynamics.inverse_dynamics)   # the Christoffel form
    D_sym = model.lambdify(model.dynamics.mass_matrix)
    p = np.array(PS)
    rng = np.random.default_rng(5)
    for mode in (1, -1):
        for _ in range(20):
            q, dq, ddq = [rng.uniform(-math.pi, math.pi)], [rng.normal()], [rng.normal()]
            st, tau = _call(so, "slidercrank_inverse_dynamics", p, mode, q, dq, ddq, n_out=1)
            assert st == 0
            ref = float(np.array(tau_sym(p, mode, q, dq, ddq), dtype=float).ravel()[0])
            assert abs(tau[0] - ref) <= 1e-11 * max(1.0, abs(ref)), (mode, q, tau, ref)
            st, D = _call(so, "slidercrank_mass_matrix", p, mode, q, n_out=1)
            assert st == 0 and abs(D[0] - float(np.array(D_sym(p, mode, q), dtype=float).ravel()[0])) < 1e-14
            st, acc = _call(so, "slidercrank_forward_dynamics", p, mode, q, dq, tau, n_out=1)
            assert st == 0 and abs(acc[0] - ddq[0]) <= 1e-9 * max(1.0, abs(ddq[0])), (acc, ddq)


def test_slider_crank_library_refuses_a_crank_the_rod_cannot_follow(lib):
    so, meta = lib
    p = np.array(PS)
    p[0] = 0.2  # crank longer than the 0.15 m rod: at q1 = pi/2 the rod cannot reach the slider's line
    st, out = _call(so, "slidercrank_inverse_dynamics", p, 1, [math.pi / 2], [0.0], [0.0], n_out=1)
    assert st == meta["status"]["ERR_NOT_ASSEMBLED"] and out[0] == 7.0
    msg = ctypes.CDLL.__getitem__(so, "slidercrank_status_message")
    msg.restype = ctypes.c_char_p
    assert b"perpendicular" in msg(meta["status"]["ERR_SINGULAR"])
