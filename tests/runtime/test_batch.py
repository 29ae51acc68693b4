"""The batch API (generated/<p>_batch.c, runtime/csrc/batch.c, sim/batch.py)
against the per-call library, for the five-bar and the slider-crank: state
by state, including bad states among good ones; an identity the batch
functions must satisfy among themselves; the vectorised build (libmvec)
and the plain C99 build."""

from __future__ import annotations

import ctypes
import platform
import shutil
import subprocess

import numpy as np
import pytest

from hmgen.codegen import cbuild
from hmgen.runtime import errors
from hmgen.runtime.batch import Batch, BatchError, build_library
from hmgen.runtime.binding import Library
from hmgen.runtime.params import load_params
from hmgen.verify.batch import _Batched as VBatched
from hmgen.verify.library import Library as VLibrary
from hmgen.verify.reference import Reference
from hmgen.verify.sampling import sample_states

PARAMS = cbuild.REPO / "params"
FILES = {"fivebar": "table1.toml", "slidercrank": "slidercrank.toml"}
# Batch vs scalar at states at least 0.2 from a singularity (verify/batch.py).
RTOL = 1e-14


@pytest.fixture(scope="module", params=["fivebar", "slidercrank"])
def setup(request, verified, tmp_path_factory):
    """(name, Batch, Library, p): libhmbatch_<p>.so next to a gate-verified lib<p>.so."""
    name = request.param
    v = verified(name)
    d = tmp_path_factory.mktemp(f"hmbatch_{name}")
    lib = shutil.copy2(v.lib, d / v.lib.name)  # the batch library finds it next to itself
    shutil.copy2(v.stamp, d / v.stamp.name)  # and the stamp beside it: the same sources, gate-verified
    batch = Batch(build_library(d / f"libhmbatch_{name}.so", lib, name, v.generated), name)
    return name, batch, Library(lib, v.meta), load_params(PARAMS / FILES[name], name, check_geometry=False)


def _states(lib, p, n=64, seed=5, mode=1):
    """n consistent states at least 0.2 from a singularity (the reference decides)."""
    ref = Reference(lib.meta)
    rng = np.random.default_rng(seed)
    ss = sample_states(ref, rng, p, n, "batch", min_measure=0.2)
    ss = [s for s in ss if s.mode == mode][:n] or ss[:n]
    return tuple(np.array([getattr(s, k) for s in ss]) for k in ("q", "dq", "ddq", "tau")), ss[0].mode


def _normwise(a, b):
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


def test_every_batch_function_equals_the_scalar_call_state_by_state(setup):
    _, batch, lib, p = setup
    (q, dq, ddq, tau), mode = _states(lib, p)
    cases = {
        "inverse_dynamics": (batch.inverse_dynamics(p, mode, q, dq, ddq), lib.inverse_dynamics, (q, dq, ddq)),
        "forward_dynamics": (batch.forward_dynamics(p, mode, q, dq, tau), lib.forward_dynamics, (q, dq, tau)),
        "mass_matrix": (batch.mass_matrix(p, mode, q), lib.mass_matrix, (q,)),
        "regressor": (batch.regressor(p, mode, q, dq, ddq), lib.regressor, (q, dq, ddq)),
    }
    for name, (got, scalar, ins) in cases.items():
        assert got.shape[0] == len(q)
        for i in range(len(q)):
            want = np.asarray(scalar(p, mode, *[a[i] for a in ins]))
            assert got[i].shape == want.shape, name
            assert _normwise(got[i], want) <= RTOL, (name, i, got[i], want)


def test_regressor_times_base_parameters_is_inverse_dynamics(setup):
    """Y(q, dq, ddq) theta(p) = tau, batch against batch (an identity of the model)."""
    _, batch, lib, p = setup
    (q, dq, ddq, _), mode = _states(lib, p, seed=8)
    theta = lib.base_parameters(p)
    Y = batch.regressor(p, mode, q, dq, ddq)
    tau = batch.inverse_dynamics(p, mode, q, dq, ddq)
    np.testing.assert_allclose(Y @ theta, tau, rtol=1e-11, atol=1e-11 * np.max(np.abs(tau)))


def test_forward_of_inverse_dynamics_is_identity(setup):
    _, batch, lib, p = setup
    (q, dq, ddq, _), mode = _states(lib, p)
    back = batch.forward_dynamics(p, mode, q, dq, batch.inverse_dynamics(p, mode, q, dq, ddq))
    np.testing.assert_allclose(back, ddq, rtol=1e-8, atol=1e-8 * np.max(np.abs(ddq)))


def test_mass_matrix_batch_is_symmetric_positive_definite(setup):
    _, batch, lib, p = setup
    (q, _, _, _), mode = _states(lib, p)
    D = batch.mass_matrix(p, mode, q)
    assert np.array_equal(D, np.swapaxes(D, 1, 2)) or np.allclose(D, np.swapaxes(D, 1, 2), rtol=1e-14)
    assert np.all(np.linalg.eigvalsh(D) > 0)


def test_a_bad_state_fails_alone_with_the_scalar_status(setup):
    """NaN, Inf and an unassembled configuration in the middle of a batch:
    each of those states gets the scalar call's status and NaN outputs;
    every other state is computed."""
    name, batch, lib, p = setup
    (q, dq, ddq, tau), mode = _states(lib, p, n=40)
    codes = lib.status_codes
    dq[4, -1] = np.nan
    ddq[7, 0] = np.inf
    # Shorter links (the five-bar's couplers, the slider-crank's rod), until
    # some of the states no longer close and some still do.
    for factor in (0.9, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3, 0.22, 0.18, 0.14, 0.1):
        far = p.copy()
        for key in {"fivebar": ("L3", "L4"), "slidercrank": ("ell",)}[name]:
            far[lib.param_names.index(key)] *= factor
        tau_b, status = batch.inverse_dynamics(far, mode, q, dq, ddq, errors="status")
        if (status == codes["ERR_NOT_ASSEMBLED"]).any() and (status == codes["OK"]).sum() > 2:
            break
    for i in range(len(q)):
        try:
            want = lib.inverse_dynamics(far, mode, q[i], dq[i], ddq[i])
            st = codes["OK"]
        except errors.LibraryStatusError as e:
            want, st = None, e.status
        assert status[i] == st, (i, status[i], st)
        if want is None:
            assert np.all(np.isnan(tau_b[i]))
        else:
            # Near the assembly limit the states are ill-conditioned (the
            # well-conditioned ones are held to RTOL above).
            assert _normwise(tau_b[i], want) <= 1e-10
    assert status[4] == status[7] == codes["ERR_NONFINITE_INPUT"]
    assert (status == codes["ERR_NOT_ASSEMBLED"]).any(), "the short links should leave some q unassembled"
    assert (status == codes["OK"]).any(), "some q should still assemble"
    with pytest.raises(BatchError) as ei:
        batch.inverse_dynamics(far, mode, q, dq, ddq)
    e = ei.value
    first = int(np.flatnonzero(status != 0)[0])
    assert e.row == first and e.status == status[first] and np.array_equal(e.statuses, status)
    assert f"row={first}" in str(e)
    assert np.array_equal(np.isnan(e.partial[:, 0]), status != 0)


def test_batch_rejects_bad_parameters_with_the_rule_broken(setup):
    _, batch, lib, p = setup
    (q, dq, ddq, _), mode = _states(lib, p, n=8)
    bad = p.copy()
    mass = next(s["name"] for s in lib.meta["parameters"] if s["role"] == "mass")
    bad[lib.param_names.index(mass)] = -1.0
    with pytest.raises(errors.LibraryStatusError, match=f"{mass} = -1"):
        batch.inverse_dynamics(bad, mode, q, dq, ddq)
    tau, status = batch.inverse_dynamics(bad, mode, q, dq, ddq, errors="status")
    assert np.all(status == lib.status_codes["ERR_INVALID_PARAMETERS"]) and np.all(np.isnan(tau))


def test_batch_checks_shapes_and_accepts_empty_input(setup):
    _, batch, lib, p = setup
    (q, dq, ddq, _), mode = _states(lib, p, n=8)
    with pytest.raises(ValueError, match="dq must have shape"):
        batch.inverse_dynamics(p, mode, q, dq[:-1], ddq)
    with pytest.raises(ValueError, match="q must have shape"):
        batch.inverse_dynamics(p, mode, np.zeros((len(q), lib.nq + 1)), dq, ddq)
    with pytest.raises(ValueError, match="p must have shape"):
        batch.inverse_dynamics(p[:-1], mode, q, dq, ddq)
    empty = np.empty((0, lib.nq))
    assert batch.inverse_dynamics(p, mode, empty, empty, empty).shape == (0, lib.nq)
    assert batch.regressor(p, mode, empty, empty, empty).shape == (0, lib.nq, batch.ntheta)


def test_non_finite_states_leave_errno_untouched(setup):
    name, batch, lib, p = setup
    (q, dq, ddq, _), mode = _states(lib, p, n=16)
    q[3, 0], dq[5, 0] = np.inf, np.nan
    so = ctypes.CDLL(str(batch.path.parent / f"lib{name}.so"), use_errno=True)
    f = getattr(so, f"{name}_batch_inverse_dynamics")
    f.restype = ctypes.c_int
    dp = ctypes.POINTER(ctypes.c_double)
    out, status = np.zeros(q.size), np.zeros(len(q), dtype=np.intc)
    arrays = [np.ascontiguousarray(a) for a in (p, q, dq, ddq)]
    ctypes.set_errno(0)
    f(arrays[0].ctypes.data_as(dp), mode, ctypes.c_size_t(len(q)), *[a.ctypes.data_as(dp) for a in arrays[1:]],
      out.ctypes.data_as(dp), status.ctypes.data_as(ctypes.POINTER(ctypes.c_int)))
    assert ctypes.get_errno() == 0
    assert status[3] == status[5] == lib.status_codes["ERR_NONFINITE_INPUT"]


@pytest.mark.slow  # two builds of the batch unit, about 40 s
@pytest.mark.skipif(platform.machine() != "x86_64" or shutil.which("nm") is None, reason="x86-64 with binutils only")
def test_vectorised_build_calls_libmvec_and_plain_build_agrees(verified, tmp_path):
    """The library built with FLAGS["batch"] calls glibc's vector sin/cos
    (_ZGV*) and runs an x86 clone; the same source as plain C99 calls none,
    runs one state at a time and gives the same statuses and values."""
    v = verified("fivebar")
    dyn = subprocess.run(["nm", "-D", "--undefined-only", str(v.lib)], capture_output=True, text=True,
                         check=True).stdout
    assert "_ZGVdN4v_sin" in dyn and "_ZGVdN4v_cos" in dyn, dyn
    plain_lib = cbuild.compile_shared(v.paths.sources, tmp_path / "libfivebar.so", include=[v.generated],
                                      vectorise=False)
    dyn_plain = subprocess.run(["nm", "-D", "--undefined-only", str(plain_lib)], capture_output=True, text=True,
                               check=True).stdout
    assert "_ZGV" not in dyn_plain
    # Bound by path (verify.library), not through libhmbatch: a second
    # lib<p>.so needed by name would resolve to the one already loaded.
    fast, plain = VLibrary(v.lib, v.meta), VLibrary(plain_lib, v.meta)
    isa = {}
    for key, lb in (("fast", fast), ("plain", plain)):
        f = lb.lib.fivebar_batch_isa
        f.restype, f.argtypes = ctypes.c_char_p, []
        isa[key] = f().decode()
    assert isa["fast"] in ("avx512f", "avx2", "sse2") and isa["plain"] == "scalar", isa
    lib = Library(v.lib, v.meta)
    p = load_params(PARAMS / FILES["fivebar"], "fivebar", check_geometry=False)
    (q, dq, ddq, _), mode = _states(lib, p, n=200, seed=11)
    q[17, 1] = np.nan
    states = {"q": q, "dq": dq, "ddq": ddq}
    _, a, sa = VBatched(fast, "inverse_dynamics").call(p, mode, states)
    _, b, sb = VBatched(plain, "inverse_dynamics").call(p, mode, states)
    assert np.array_equal(sa, sb) and sa[17] != 0
    ok = sa == 0
    assert np.max(np.abs(a[ok] - b[ok]) / np.max(np.abs(b[ok]), axis=1, keepdims=True)) <= RTOL


def test_batch_objects_do_not_allocate(tmp_path):
    for name in ("fivebar", "slidercrank"):
        p = cbuild.paths(name)
        for src, extra in ((p.generated / f"{name}_batch.c", cbuild.FLAGS["batch"]),
                           (cbuild.REPO / "runtime" / "csrc" / "batch.c",
                            [f'-DHM_PLANT_HEADER="{name}_plant.h"', f'-DHM_BATCH_HEADER="{name}_batch.h"'])):
            obj = tmp_path / f"{src.stem}_{name}.o"
            subprocess.run([cbuild.cc(), *cbuild.FLAGS["strict"], *extra, "-c", f"-I{p.generated}", "-o", str(obj),
                            str(src)], check=True)
            undefined = subprocess.run(["nm", "-u", str(obj)], capture_output=True, text=True,
                                       check=True).stdout.split()
            assert not {"malloc", "calloc", "realloc", "free"} & set(undefined), undefined


def test_default_batch_builds_on_first_use(tmp_path, monkeypatch):
    """runtime.batch works right after `make lib`: a missing libhmbatch_<p>.so is built."""
    name = "slidercrank"
    paths = cbuild.paths(name, build=tmp_path)
    if not cbuild.paths(name).plant_header.exists():
        pytest.skip("slidercrank not generated")
    cbuild.compile_shared(paths.sources, paths.lib, include=[paths.generated], vectorise=False)
    # the committed sources' stamp covers this build of the same sources
    shutil.copy(cbuild.paths(name).stamp, paths.stamp)
    monkeypatch.setattr(cbuild, "paths", lambda n=None, **kw: paths)
    assert not paths.batch.exists()
    b = Batch(name=name)
    assert paths.batch.exists() and b.nq == 1
