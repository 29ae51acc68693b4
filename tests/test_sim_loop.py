"""The C closed loop: agrees with a per-call Python loop, reproduces the
paper's qualitative result, sees the ZOH, and stops on faults."""

from __future__ import annotations

import ctypes
import shutil
import subprocess

import numpy as np
import pytest

from sim._testkit import PARAMS, SCENARIO, environment, paper_doc
from sim.binding import FiveBar
from sim.cloop import CSRC, CSTD, Loop, trajectory_struct
from sim.errors import SimulationFault
from sim.reference import simulate as reference_simulate
from sim.scenario import load_scenario, parse_scenario


@pytest.fixture(scope="module")
def env():
    return environment()


@pytest.fixture(scope="module")
def loop(env):
    return Loop(env.paths.hmsim, env.paths.generated)


@pytest.fixture(scope="module")
def fb(env):
    return FiveBar(env.paths.lib, env.paths.generated / "fivebar_meta.json")


def _scenario(horizon=None, dt=None, **sim):
    doc = paper_doc()
    if horizon is not None:
        doc["simulation"]["horizon"] = horizon
    if dt is not None:
        doc["simulation"]["dt"] = dt
    doc["simulation"].update(sim)
    doc.pop("study", None)
    return parse_scenario(doc, SCENARIO.parent)


def assert_close(a, b, rtol, atol, what):
    a, b = np.asarray(a), np.asarray(b)
    if not np.allclose(a, b, rtol=rtol, atol=atol):
        k = np.unravel_index(np.argmax(np.abs(a - b)), a.shape)
        raise AssertionError(f"{what}: max |diff| {np.max(np.abs(a - b)):.3e} at {k}: C {a[k]!r} vs ref {b[k]!r}")


def test_desired_trajectory_in_c_matches_python(loop):
    s = load_scenario(SCENARIO)
    tr = trajectory_struct(s)
    for t in (0.0, 0.123, 4.56, 9.999):
        q, dq, ddq = (np.zeros(2) for _ in range(3))
        P = ctypes.POINTER(ctypes.c_double)
        st = loop.lib.hmsim_desired(ctypes.byref(tr), t, q.ctypes.data_as(P), dq.ctypes.data_as(P),
                                    ddq.ctypes.data_as(P))
        assert st == 0
        ref = s.trajectory.evaluate(t)
        for a, b in zip((q, dq, ddq), ref):
            assert_close(a, b, 1e-14, 1e-13, f"desired at t={t}")


@pytest.mark.parametrize("case", ["ct_estimated", "smc_estimated_boundary_layer", "ct_estimated_continuous",
                                  "smc_estimated"])
def test_c_loop_matches_python_reference_loop(loop, fb, case):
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


def test_c_loop_substeps_match_reference(loop, fb):
    s = _scenario(horizon=0.02, dt=2e-4, substeps=3)
    c = s.case("ct_estimated")
    r = loop.run_case(s, c)
    _, x, tau = reference_simulate(fb, s, c)
    assert_close(r.x, x, 1e-10, 1e-10, "substeps state")


def _rms(run):
    return np.sqrt(np.mean(run.error**2, axis=0))


def test_paper_result_ct_estimated_large_errors_smc_much_better(loop):
    s = _scenario(horizon=2.0)
    ct_exact = _rms(loop.run_case(s, s.case("ct_exact")))
    ct_est = _rms(loop.run_case(s, s.case("ct_estimated")))
    smc = _rms(loop.run_case(s, s.case("smc_estimated")))
    smc_bl = _rms(loop.run_case(s, s.case("smc_estimated_boundary_layer")))
    assert np.all(ct_est > 30 * ct_exact), (ct_est, ct_exact)  # model error dominates
    assert np.all(ct_est > 10 * smc), (ct_est, smc)            # the paper's Fig. 4 vs Fig. 5
    assert np.all(ct_est > 10 * smc_bl), (ct_est, smc_bl)


def test_sgn_law_chatters_and_boundary_layer_removes_it(loop):
    s = _scenario(horizon=1.0)
    sgn = loop.run_case(s, s.case("smc_estimated"))
    bl = loop.run_case(s, s.case("smc_estimated_boundary_layer"))
    chat = lambda r: np.mean(np.abs(np.diff(r.tau, axis=0)), axis=0)  # noqa: E731
    assert np.all(chat(sgn) > 100 * chat(bl)), (chat(sgn), chat(bl))


def test_ct_exact_tracks_to_the_level_the_zoh_allows(loop):
    """Exact-model CT: continuous law ~ round-off; sampled error ~ proportional to dt."""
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
    short = (PARAMS / "table1.toml").read_text().replace("L = 0.25      # m\nLc = 0.125", "L = 0.2\nLc = 0.1")
    p = tmp_path / "short_couplers.toml"
    p.write_text(short)
    doc = paper_doc()
    doc["models"]["plant"] = str(p)
    doc["models"]["true"] = str(p)
    doc["simulation"].update(horizon=2.0, dt=1e-3)
    doc["trajectory"]["q2"] = {"offset": 0.0, "rate": 0.0}
    doc.pop("study", None)
    return parse_scenario(doc, SCENARIO.parent)


def test_fault_stops_with_simulation_fault_naming_status_and_time(loop, fb, tmp_path):
    s = _fault_scenario(tmp_path)
    with pytest.raises(SimulationFault) as ei:
        loop.run_case(s, s.case("ct_exact"))
    f = ei.value
    codes = {fb.status_codes["ERR_SINGULAR"], fb.status_codes["ERR_NOT_ASSEMBLED"]}
    assert f.status in codes, f
    assert 0.5 < f.time < 1.3, f
    assert fb.status_message(f.status) in str(f) and f"t={f.time:.6g}" in str(f)
    assert all(np.isfinite(f.state))
    part = loop.run_case(s, s.case("ct_exact"), raise_on_fault=False)
    assert not part.complete and len(part.t) == f.nrows < s.nsteps + 1
    assert np.all(np.isfinite(part.x)) and np.all(np.isfinite(part.tau))


def test_loop_object_has_no_allocation(tmp_path, env):
    cc = shutil.which("cc")
    obj = tmp_path / "hmsim.o"
    subprocess.run([cc, *CSTD, "-c", "-o", str(obj), str(CSRC / "hmsim.c"), f"-I{env.paths.generated}",
                    f"-I{CSRC}"], check=True)
    undefined = subprocess.run(["nm", "-u", str(obj)], capture_output=True, text=True, check=True).stdout
    for sym in ("malloc", "calloc", "realloc", "free"):
        assert sym not in undefined.split(), undefined
