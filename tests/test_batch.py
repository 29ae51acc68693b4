"""The batch API (sim/batch.py + sim/csrc/batch.c) against the per-call
library, for the five-bar and the slider-crank."""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest

from hmgen.codegen import cbuild
from hmgen.sim import errors
from hmgen.sim.batch import Batch, build_library
from hmgen.sim.binding import Library
from hmgen.sim.params import load_params

PARAMS = cbuild.REPO / "params"
FILES = {"fivebar": "table1.toml", "slidercrank": "slidercrank.toml"}


@pytest.fixture(scope="module", params=["fivebar", "slidercrank"])
def setup(request, tmp_path_factory):
    """(name, Batch, Library, p): libhmbatch_<p>.so built next to a scratch copy of lib<p>.so."""
    name = request.param
    paths = cbuild.paths(name)
    if not paths.plant_header.exists():
        pytest.skip(f"{paths.plant_header} missing: run `make derive`")
    d = tmp_path_factory.mktemp(f"hmbatch_{name}")
    lib = cbuild.compile_shared([paths.generated / f"{name}.c"], d / f"lib{name}.so")
    batch = Batch(build_library(d / f"libhmbatch_{name}.so", lib, name), name)
    return name, batch, Library(lib, paths.meta), load_params(PARAMS / FILES[name], name, check_geometry=False)


def _states(lib, n=40, seed=5):
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, (n, lib.nq))
    dq, ddq, tau = (rng.normal(0, s, (n, lib.nq)) for s in (3.0, 20.0, 0.5))
    return q, dq, ddq, tau


@pytest.mark.parametrize("mode", [1, -1])
def test_batch_equals_per_call_library_bit_for_bit(setup, mode):
    _, batch, lib, p = setup
    q, dq, ddq, tau = _states(lib)
    tau_b = batch.inverse_dynamics(p, mode, q, dq, ddq)
    ddq_b = batch.forward_dynamics(p, mode, q, dq, tau)
    assert tau_b.shape == ddq_b.shape == (len(q), lib.nq)
    for i in range(len(q)):
        assert np.array_equal(tau_b[i], lib.inverse_dynamics(p, mode, q[i], dq[i], ddq[i]))
        assert np.array_equal(ddq_b[i], lib.forward_dynamics(p, mode, q[i], dq[i], tau[i]))


def test_forward_of_inverse_dynamics_is_identity(setup):
    _, batch, lib, p = setup
    q, dq, ddq, _ = _states(lib)
    back = batch.forward_dynamics(p, 1, q, dq, batch.inverse_dynamics(p, 1, q, dq, ddq))
    np.testing.assert_allclose(back, ddq, rtol=1e-8, atol=1e-8 * np.max(np.abs(ddq)))


def test_batch_stops_at_first_failing_row(setup):
    _, batch, lib, p = setup
    q, dq, ddq, _ = _states(lib)
    dq[4, -1] = np.nan
    dq[7, 0] = np.inf
    with pytest.raises(errors.LibraryStatusError) as ei:
        batch.inverse_dynamics(p, 1, q, dq, ddq)
    e = ei.value
    assert e.row == 4 and e.cause is errors.NonFiniteInputError
    assert e.status == lib.status_codes["ERR_NONFINITE_INPUT"]
    assert np.all(np.isfinite(e.partial[:4])) and np.all(np.isnan(e.partial[4:]))
    assert "row=4" in str(e)


def test_batch_reports_an_unassembled_row(setup):
    name, batch, lib, p = setup
    q, dq, _, tau = _states(lib)
    far = p.copy()
    # Links that cannot reach: the five-bar's couplers, the slider-crank's rod.
    for key in {"fivebar": ("L3", "L4"), "slidercrank": ("ell",)}[name]:
        far[lib.param_names.index(key)] = 0.001
    q[:] = np.pi / 2  # the slider-crank's rod reaches the line only near u1 = 0, pi
    with pytest.raises(errors.LibraryStatusError) as ei:
        batch.forward_dynamics(far, 1, q, dq, tau)
    assert ei.value.row == 0 and ei.value.cause is errors.NotAssembledError


def test_batch_rejects_bad_parameters_with_the_rule_broken(setup):
    _, batch, lib, p = setup
    q, dq, ddq, _ = _states(lib)
    bad = p.copy()
    mass = next(s["name"] for s in lib.meta["parameters"] if s["role"] == "mass")
    bad[lib.param_names.index(mass)] = -1.0
    with pytest.raises(errors.LibraryStatusError, match=f"{mass} = -1"):
        batch.inverse_dynamics(bad, 1, q, dq, ddq)


def test_batch_checks_shapes_and_accepts_empty_input(setup):
    _, batch, lib, p = setup
    q, dq, ddq, _ = _states(lib)
    with pytest.raises(ValueError, match="dq must have shape"):
        batch.inverse_dynamics(p, 1, q, dq[:-1], ddq)
    with pytest.raises(ValueError, match="q must have shape"):
        batch.inverse_dynamics(p, 1, np.zeros((len(q), lib.nq + 1)), dq, ddq)
    with pytest.raises(ValueError, match="p must have shape"):
        batch.inverse_dynamics(p[:-1], 1, q, dq, ddq)
    empty = np.empty((0, lib.nq))
    assert batch.inverse_dynamics(p, 1, empty, empty, empty).shape == (0, lib.nq)


def test_batch_object_does_not_allocate(tmp_path):
    for name in ("fivebar", "slidercrank"):
        p = cbuild.paths(name)
        obj = tmp_path / f"batch_{name}.o"
        subprocess.run([shutil.which("cc"), *cbuild.FLAGS["strict"], "-c", f'-DHM_PLANT_HEADER="{name}_plant.h"',
                        f"-I{p.generated}", "-o", str(obj), str(cbuild.REPO / "sim" / "csrc" / "batch.c")],
                       check=True)
        undefined = subprocess.run(["nm", "-u", str(obj)], capture_output=True, text=True, check=True).stdout.split()
        assert not {"malloc", "calloc", "realloc", "free"} & set(undefined), undefined


def test_default_batch_builds_on_first_use(tmp_path, monkeypatch):
    """sim.batch works right after `make lib`: a missing libhmbatch_<p>.so is built."""
    name = "slidercrank"
    paths = cbuild.paths(name, build=tmp_path)
    if not cbuild.paths(name).plant_header.exists():
        pytest.skip("slidercrank not generated")
    cbuild.compile_shared([paths.generated / f"{name}.c"], paths.lib)
    monkeypatch.setattr(cbuild, "paths", lambda n=None, **kw: paths)
    assert not paths.batch.exists()
    b = Batch(name=name)
    assert paths.batch.exists() and b.nq == 1
