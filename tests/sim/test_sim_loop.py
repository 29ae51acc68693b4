"""The C closed loop, for the five-bar and the slider-crank: agrees with a
per-call Python loop, reproduces the paper's qualitative result, sees the
ZOH, stops on faults, and refuses a build of another mechanism."""

from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
import tomllib

import numpy as np
import pytest

from hmgen.codegen import cbuild
from hmgen.runtime.binding import Library
from hmgen.sim.cloop import CSRC, CSTD, Loop, build_library, trajectory_struct
from hmgen.runtime.errors import SimulationFault
from hmgen.sim.reference import simulate as reference_simulate
from hmgen.sim.scenario import load_scenario, parse_scenario

SCENARIOS = cbuild.REPO / "sim" / "scenarios"
PARAMS = cbuild.REPO / "params"


def _artifacts(name, scratch):
    """(Library, Loop) of mechanism ``name``: the build/ ones when current,
    else compiled from generated/ into ``scratch``."""
    p = cbuild.paths(name)
    if not p.plant_header.exists():
        pytest.skip(f"{p.plant_header} missing: run `make derive`")
    newest = max(f.stat().st_mtime for f in p.generated.iterdir() if f.is_file())
    lib = p.lib if p.lib.exists() and p.lib.stat().st_mtime >= newest else \
        cbuild.compile_shared([p.generated / f"{name}.c"], scratch / f"lib{name}.so")
    try:
        loop = Loop(p.hmsim, p.generated, name=name)
    except FileNotFoundError:
        loop = Loop(build_library(scratch / f"libhmsim_{name}.so", p.generated, name=name), p.generated, name=name)
    return Library(lib, p.meta), loop


@pytest.fixture(scope="module")
def five(tmp_path_factory):
    return _artifacts("fivebar", tmp_path_factory.mktemp("five"))


@pytest.fixture(scope="module")
def slider(tmp_path_factory):
    return _artifacts("slidercrank", tmp_path_factory.mktemp("slider"))


def _doc(name="paper"):
    path = SCENARIOS / f"{name}.toml"
    with open(path, "rb") as fh:
        doc = tomllib.load(fh)
    doc["models"] = {k: str((path.parent / v).resolve()) for k, v in doc["models"].items()}
    return doc


def _scenario(horizon=None, dt=None, name="paper", **sim):
    doc = _doc(name)
    if horizon is not None:
        doc["simulation"]["horizon"] = horizon
    if dt is not None:
        doc["simulation"]["dt"] = dt
    doc["simulation"].update(sim)
    doc.pop("study", None)
    return parse_scenario(doc, SCENARIOS)


def assert_close(a, b, rtol, atol, what):
    a, b = np.asarray(a), np.asarray(b)
    if not np.allclose(a, b, rtol=rtol, atol=atol):
        k = np.unravel_index(np.argmax(np.abs(a - b)), a.shape)
        raise AssertionError(f"{what}: max |diff| {np.max(np.abs(a - b)):.3e} at {k}: C {a[k]!r} vs ref {b[k]!r}")


def test_desired_trajectory_in_c_matches_python(five):
    _, loop = five
    s = load_scenario(SCENARIOS / "paper.toml")
    tr = trajectory_struct(s, loop.structs)
    P = ctypes.POINTER(ctypes.c_double)
    for t in (0.0, 0.123, 4.56, 9.999):
        q, dq, ddq = (np.zeros(loop.nq) for _ in range(3))
        st = loop.lib.hmsim_desired(ctypes.byref(tr), t, q.ctypes.data_as(P), dq.ctypes.data_as(P),
                                    ddq.ctypes.data_as(P))
        assert st == 0
        for a, b in zip((q, dq, ddq), s.trajectory.evaluate(t)):
            assert_close(a, b, 1e-14, 1e-13, f"desired at t={t}")


@pytest.mark.parametrize("case", ["ct_estimated", "smc_estimated_boundary_layer", "ct_estimated_continuous",
                                  "smc_estimated"])
def test_c_loop_matches_python_reference_loop(five, case):
    fb, loop = five
    s = _scenario(horizon=0.05)
    c = s.case(case)
    r = loop.run_case(s, c)
    t, x, tau = reference_simulate(fb, s, c)
    assert r.complete and len(r.t) == len(t) == 501
    np.testing.assert_array_equal(r.t, t)
    # sgn(s) can flip on a last-bit difference; the smooth laws agree to round-off.
    tol = 1e-6 if case == "smc_estimated" else 1e-10
    assert_close(r.x, x, tol, tol, f"{case} state")
    assert_close(r.tau, tau, tol, tol * 10, f"{case} torque")


def test_c_loop_substeps_match_reference(five):
    fb, loop = five
    s = _scenario(horizon=0.02, dt=2e-4, substeps=3)
    c = s.case("ct_estimated")
    r = loop.run_case(s, c)
    _, x, _ = reference_simulate(fb, s, c)
    assert_close(r.x, x, 1e-10, 1e-10, "substeps state")


def test_dependent_coordinates_are_the_plants_at_every_recorded_sample(five):
    fb, loop = five
    s = _scenario(horizon=0.05)
    c = s.case("ct_estimated")
    full = loop.run_case(s, c, qdep_every=1)
    sparse = loop.run_case(s, c, qdep_every=7)
    # Recording fewer samples changes nothing else, bit for bit.
    for k in ("t", "x", "xdes", "tau"):
        assert np.array_equal(getattr(full, k), getattr(sparse, k)), k
    rec = sparse.qdep_recorded
    assert list(np.nonzero(rec)[0]) == sorted(set(range(0, 501, 7)) | {500})
    assert np.array_equal(sparse.qdep[rec], full.qdep[rec])
    for k in (0, 7, 250, 500):
        assert np.array_equal(full.qdep[k], fb.dependent_angles(s.p_plant, s.mode, full.q[k]))


def _rms(run):
    return np.sqrt(np.mean(run.error**2, axis=0))


def test_paper_result_ct_estimated_large_errors_smc_much_better(five):
    _, loop = five
    s = _scenario(horizon=2.0)
    ct_exact = _rms(loop.run_case(s, s.case("ct_exact")))
    ct_est = _rms(loop.run_case(s, s.case("ct_estimated")))
    smc = _rms(loop.run_case(s, s.case("smc_estimated")))
    smc_bl = _rms(loop.run_case(s, s.case("smc_estimated_boundary_layer")))
    assert np.all(ct_est > 30 * ct_exact), (ct_est, ct_exact)  # model error dominates
    assert np.all(ct_est > 10 * smc), (ct_est, smc)            # the paper's Fig. 4 vs Fig. 5
    assert np.all(ct_est > 10 * smc_bl), (ct_est, smc_bl)


def test_sgn_law_chatters_and_boundary_layer_removes_it(five):
    _, loop = five
    s = _scenario(horizon=1.0)
    sgn = loop.run_case(s, s.case("smc_estimated"))
    bl = loop.run_case(s, s.case("smc_estimated_boundary_layer"))
    chat = lambda r: np.mean(np.abs(np.diff(r.tau, axis=0)), axis=0)  # noqa: E731
    assert np.all(chat(sgn) > 100 * chat(bl)), (chat(sgn), chat(bl))


def test_ct_exact_tracks_to_the_level_the_zoh_allows(five):
    """Exact-model CT: continuous law ~ round-off; sampled error ~ proportional to dt."""
    _, loop = five
    e = {}
    for dt in (1e-4, 2e-4):
        s = _scenario(horizon=1.0, dt=dt)
        e[dt] = _rms(loop.run_case(s, s.case("ct_exact")))
    ratio = e[2e-4] / e[1e-4]
    assert np.all((ratio > 1.7) & (ratio < 2.3)), ratio
    s = _scenario(horizon=1.0)
    cont = _rms(loop.run_case(s, s.case("ct_exact_continuous")))
    assert np.all(cont < 1e-4 * e[1e-4]), (cont, e[1e-4])


def _fault_scenario(tmp_path):
    """Couplers shortened to 0.2 m: as q1 ramps the loop reaches full stretch
    (|P1P2| = L3 + L4) near q1 = 2.16 rad, t = 1.18 s, and cannot assemble beyond."""
    text = (PARAMS / "table1.toml").read_text()
    short = text.replace("L3 = 0.25 ", "L3 = 0.2 ").replace("L4 = 0.25 ", "L4 = 0.2 ")
    assert short.count("= 0.2 ") == 2
    p = tmp_path / "short_couplers.toml"
    p.write_text(short)
    doc = _doc()
    doc["models"]["plant"] = str(p)
    doc["models"]["true"] = str(p)
    doc["simulation"].update(horizon=2.0, dt=1e-3)
    doc["trajectory"]["q2"] = {"offset": 0.0, "rate": 0.0}
    doc.pop("study", None)
    with pytest.warns(UserWarning, match="cannot close"):
        return parse_scenario(doc, SCENARIOS)


@pytest.mark.parametrize("every", [1, 10])
def test_fault_stops_with_simulation_fault_naming_status_and_time(five, tmp_path, every):
    fb, loop = five
    s = _fault_scenario(tmp_path)
    with pytest.raises(SimulationFault) as ei:
        loop.run_case(s, s.case("ct_exact"), qdep_every=every)
    f = ei.value
    codes = {fb.status_codes["ERR_SINGULAR"], fb.status_codes["ERR_NOT_ASSEMBLED"]}
    assert f.status in codes, f
    assert 0.5 < f.time < 1.3, f
    assert fb.status_message(f.status) in str(f) and f"t={f.time:.6g}" in str(f)
    assert all(np.isfinite(f.state))
    part = loop.run_case(s, s.case("ct_exact"), raise_on_fault=False, qdep_every=every)
    assert not part.complete and len(part.t) == f.nrows < s.nsteps + 1
    assert np.all(np.isfinite(part.x)) and np.all(np.isfinite(part.tau))


# ----------------------------------------------------------------- slider-crank
def test_slider_crank_c_loop_matches_python_reference_loop(slider):
    lib, loop = slider
    assert (loop.nq, loop.ndep) == (1, 2)
    s = _scenario(horizon=0.05, name="slidercrank")
    for name in ("ct_exact", "smc_exact_boundary_layer"):
        c = s.case(name)
        r = loop.run_case(s, c)
        t, x, tau = reference_simulate(lib, s, c)
        assert r.complete and r.x.shape == (501, 2) and r.tau.shape == (501, 1) and r.qdep.shape == (501, 2)
        assert_close(r.x, x, 1e-10, 1e-10, f"slider-crank {name} state")
        assert_close(r.tau, tau, 1e-10, 1e-9, f"slider-crank {name} torque")


def test_slider_crank_loop_records_the_closed_form_slider_position(slider):
    lib, loop = slider
    s = _scenario(horizon=0.5, name="slidercrank")
    r = loop.run_case(s, s.case("ct_exact"), qdep_every=10)
    v = dict(zip(lib.param_names, s.p_plant))
    u1 = r.q[r.qdep_recorded, 0]
    xs = v["r"] * np.cos(u1) + np.sqrt(v["ell"] ** 2 - (v["r"] * np.sin(u1)) ** 2)
    assert_close(r.qdep[r.qdep_recorded, 1], xs, 0, 1e-15, "slider position")


def test_slider_crank_computed_torque_tracks_to_the_level_the_zoh_allows(slider):
    _, loop = slider
    late = {}
    for dt in (1e-4, 2e-4):
        s = _scenario(horizon=1.0, dt=dt, name="slidercrank")
        r = loop.run_case(s, s.case("ct_exact"))
        e = np.abs(r.error[:, 0])
        assert e[0] == pytest.approx(0.01)  # the scenario's initial offset
        late[dt] = np.sqrt(np.mean(e[r.t >= 0.5] ** 2))
        # The 10 mrad start decays like e^-20t (1 + 20t): ~5e-6 of it is left
        # at 0.5 s, far below what the ZOH leaves.
        assert late[dt] < 0.02 * e[0], late[dt]
    # With the exact model the remaining error is the hold's, ~ proportional to dt.
    ratio = late[2e-4] / late[1e-4]
    assert 1.7 < ratio < 2.3, ratio


def test_loop_refuses_a_build_for_another_mechanism(slider, tmp_path):
    _, loop = slider
    four = cbuild.paths("fourbar")
    if not four.meta.exists():
        pytest.skip("fourbar not generated")
    # The slider-crank's loop presented with the four-bar's sources: same nq
    # and ndep, different np; the compiled sizes give it away.
    fake = tmp_path / "gen"
    fake.mkdir()
    shutil.copy(four.meta, fake / "slidercrank_meta.json")
    os.utime(fake / "slidercrank_meta.json", (0, 0))  # not newer than the library
    with pytest.raises(FileNotFoundError, match="compiled for"):
        Loop(loop.path, fake, name="slidercrank", unverified_by="this test: the size check behind the stamp's")


def test_loop_object_has_no_allocation(tmp_path):
    cc = shutil.which("cc")
    for name in ("fivebar", "slidercrank"):
        p = cbuild.paths(name)
        obj = tmp_path / f"hmsim_{name}.o"
        subprocess.run([cc, *CSTD, "-c", "-o", str(obj), f'-DHM_PLANT_HEADER="{name}_plant.h"', str(CSRC / "hmsim.c"),
                        f"-I{p.generated}", f"-I{CSRC}"], check=True)
        undefined = subprocess.run(["nm", "-u", str(obj)], capture_output=True, text=True, check=True).stdout
        for sym in ("malloc", "calloc", "realloc", "free"):
            assert sym not in undefined.split(), undefined


def test_loop_does_not_compile_without_a_plant_header(tmp_path):
    r = subprocess.run([shutil.which("cc"), *CSTD, "-c", "-o", str(tmp_path / "x.o"), str(CSRC / "hmsim.c"),
                        f"-I{CSRC}"], capture_output=True, text=True)
    assert r.returncode != 0 and "HM_PLANT_HEADER" in r.stderr
