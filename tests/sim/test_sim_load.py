"""A process load on the output point, through the C loop (sim/csrc/hmsim.c).

The loop's loaded run is re-integrated here from its own recorded torques
(zero-order hold) with the load added as J^T F from the library's output
Jacobian - an independent RK4 in Python - and must agree to round-off; a
load with the wrong sign, window or point would not.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hmgen.codegen import cbuild
from hmgen.runtime.binding import Library
from hmgen.sim.cloop import Loop
from hmgen.runtime.errors import InvalidScenarioError
from hmgen.sim.scenario import Load, load_scenario

SCENARIO = cbuild.REPO / "sim" / "scenarios" / "sevenbar.toml"


@dataclasses.dataclass
class Env:
    loop: Loop
    lib: Library


@pytest.fixture(scope="module")
def setup(sim_env):
    env = sim_env("sevenbar")
    scenario = load_scenario(SCENARIO)
    # one CV period is enough to cross the whole load window
    scenario = dataclasses.replace(scenario, horizon=1.3, nsteps=13000)
    return Env(Loop(env.paths.hmsim, env.paths.generated), Library(env.verified.lib, env.verified.meta)), scenario


def _window(load, t):
    tau = t % load.period if load.period > 0 else t
    if tau < load.start or tau > load.stop:
        return 0.0

    def step(u):
        u = min(max(u, 0.0), 1.0)
        return u ** 3 * (10 - 15 * u + 6 * u * u)

    return step((tau - load.start) / load.ramp) * (1 - step((tau - (load.stop - load.ramp)) / load.ramp))


def test_load_window_is_the_documented_smooth_step(setup):
    env, scenario = setup
    loop = env.loop
    ld = scenario.load
    t = np.linspace(0, 2 * ld.period, 4001)
    F = loop.load_force(ld, t)
    want = np.array([[_window(ld, tk) * ld.force[0], _window(ld, tk) * ld.force[1]] for tk in t])
    np.testing.assert_allclose(F, want, rtol=0, atol=1e-12)
    assert F[:, 1].max() == pytest.approx(ld.force[1]) and F[:, 1].min() == 0.0


def test_loaded_run_matches_an_independent_integration(setup):
    env, scenario = setup
    loop = env.loop
    case = scenario.case("ct_estimated")
    run = loop.run_case(scenario, case)
    lib, p, mode, ld = env.lib, scenario.p_plant, scenario.mode, scenario.load
    dt = scenario.dt

    def f(t, x, tau):
        F = np.array(ld.force) * _window(ld, t)
        tau_ext = lib.output_force(p, mode, x[:2], F)
        return np.concatenate([x[2:], lib.forward_dynamics(p, mode, x[:2], x[2:], tau + tau_ext)])

    # a stretch that starts before the window and ends inside it
    k0, k1 = int(0.70 / dt), int(0.85 / dt)
    x = np.concatenate([run.q[k0], run.dq[k0]])
    for k in range(k0, k1):
        tk, u = k * dt, run.tau[k]
        a = f(tk, x, u)
        b = f(tk + dt / 2, x + dt / 2 * a, u)
        c = f(tk + dt / 2, x + dt / 2 * b, u)
        d = f(tk + dt, x + dt * c, u)
        x = x + dt / 6 * (a + 2 * b + 2 * c + d)
    np.testing.assert_allclose(x[:2], run.q[k1], rtol=0, atol=1e-11)
    np.testing.assert_allclose(x[2:], run.dq[k1], rtol=0, atol=1e-9)


def test_unknown_load_costs_computed_torque_tracking(setup):
    """Without the load the same controller tracks far better: the load
    really acts, and the controller really does not know it."""
    env, scenario = setup
    loop = env.loop
    case = scenario.case("ct_exact")
    loaded = loop.run_case(scenario, case)
    free = loop.run_case(dataclasses.replace(scenario, load=None), case)
    e_loaded = np.sqrt(np.mean(loaded.error ** 2, axis=0))
    e_free = np.sqrt(np.mean(free.error ** 2, axis=0))
    assert e_loaded[1] > 10 * e_free[1]


def _doc_with(load_table: str) -> str:
    text = SCENARIO.read_text(encoding="utf-8")
    head, _, rest = text.partition("[load]")
    tail = rest[rest.index("[[case]]"):]
    return head + load_table + "\n" + tail


@pytest.mark.parametrize("table, key", [
    ("[load]\nforce = [0.0, 40.0]\nperiod = 2.0\nstart = 1.0\nstop = 0.5\nramp = 0.1\n", "load.stop"),
    ("[load]\nforce = [0.0, 40.0]\nperiod = 2.0\nstart = 0.5\nstop = 1.0\nramp = 0.3\n", "load.ramp"),
    ("[load]\nforce = [40.0]\nperiod = 2.0\nstart = 0.5\nstop = 1.0\nramp = 0.1\n", "load.force"),
    ("[load]\nforce = [0.0, 40.0]\nperiod = 0.8\nstart = 0.5\nstop = 1.0\nramp = 0.1\n", "load.stop"),
    ("[load]\nforce = [0.0, 40.0]\nperod = 2.0\nstart = 0.5\nstop = 1.0\nramp = 0.1\n", "load.perod"),
])
def test_bad_load_names_its_key(tmp_path, table, key):
    path = tmp_path / "s.toml"
    path.write_text(_doc_with(table).replace("../../params/", f"{cbuild.REPO}/params/"), encoding="utf-8")
    with pytest.raises(InvalidScenarioError, match=key.replace(".", r"\.")):
        load_scenario(path)


def test_load_parses_into_the_output_point():
    sc = load_scenario(SCENARIO)
    assert sc.load == Load("S", (0.0, 40.0), sc.load.period, 0.75, 1.2, 0.05)
