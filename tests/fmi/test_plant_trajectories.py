"""The plant FMU, simulated by FMPy, against hmgen's C loop's integrator and
against RK4 over the library's forward dynamics.

Two references (tests/fmi/support.py), from rest near a stable equilibrium
so that the motion is a bounded swing and round-off is not amplified:

- hmgen's C loop's own integrator, the library's ``<p>_rk4_step`` called
  step by step through ``hmgen.library(name).rk4_step`` with a time-varying
  open-loop torque held over each step.  The FMU's Co-Simulation step calls
  ``<p>_model_rk4_step``, which runs the same generated body
  (``eval_rk4_step``) after the parameters were checked once, so this
  checks the wrapper (value references, order, the held input, the split
  step), not a second integrator;
- classical RK4 in numpy over the library's forward dynamics, which shares
  no integrator code with the FMU, with constant torques and a force on the
  output point (the FMU's own RK4 stages over tau + J^T F).
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")

import hmgen  # noqa: E402
from hmgen.fmi.fmu import default_scenario  # noqa: E402
from tests.approx import assert_approx  # noqa: E402
from tests.fmi import support as S  # noqa: E402

MECHANISMS = list(hmgen.mechanisms())
H = 1e-4        # s, the communication and internal step
HORIZON = 2.0   # s


@pytest.fixture(scope="session")
def motion(object_cache):
    """``motion(mechanism)`` -> (plant, x0, tau, F, reference trajectory).

    The reference (20 000 RK4 steps in numpy) is computed once per test run:
    the first worker to need it stores it next to the object cache."""
    store = object_cache.parent / "hmgen-fmi-references"

    @functools.lru_cache(maxsize=None)
    def get(mechanism: str):
        sc = hmgen.load_scenario(default_scenario(mechanism))
        plant = S.Plant(mechanism, hmgen.library(mechanism), sc.p_plant, sc.mode)
        x0, tau, F = S.swing(plant, sc.initial_state()[:plant.nq])
        ref = S.shared_result(store, f"{mechanism}-{H}-{HORIZON}",
                              lambda: S.rk4_reference(plant, x0, tau, F, H, int(round(HORIZON / H))))
        return plant, x0, tau, F, ref

    return get


def start_values(md, plant, x0, tau, F):
    names = list(plant.lib.q_names)
    point = plant.lib.meta["output"]["point"]
    values = {n: x0[i] for i, n in enumerate(names)}
    values.update({f"{n}_dot": x0[plant.nq + i] for i, n in enumerate(names)})
    values.update({f"tau_{n}": tau[i] for i, n in enumerate(names)})
    values.update({f"F_{point}_x": F[0], f"F_{point}_y": F[1]})
    return values, names


def simulate(path, plant, x0, tau, F, **kw):
    md = fmpy.read_model_description(str(path))
    values, names = start_values(md, plant, x0, tau, F)
    res = fmpy.simulate_fmu(str(path), start_values=values, stop_time=HORIZON,
                            output=names + [f"{n}_dot" for n in names], **kw)
    t = res["time"]
    return t, np.stack([res[n] for n in names], axis=1)


def versions(mechanism):
    return (2, 3) if mechanism in ("fivebar", "sevenbar") else (2,)


def drive(path, version, plant, x0, taus, h):
    """The FMU in Co-Simulation through FMPy's low-level API: start at x0,
    rk4_step = h, and before each step t_k -> t_k + h set that step's
    torque; the states read at every t_k, shape (n + 1, 2 nq)."""
    md = fmpy.read_model_description(str(path))
    vr = S.value_references(md)
    names = list(plant.lib.q_names)
    states = [vr[n] for n in names] + [vr[f"{n}_dot"] for n in names]
    torques = [vr[f"tau_{n}"] for n in names]
    unzipped, ident = fmpy.extract(str(path)), md.coSimulation.modelIdentifier
    if version == 2:
        from fmpy.fmi2 import FMU2Slave
        s = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=ident, instanceName="library_rk4")
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        get, put = s.getReal, s.setReal
    else:
        from fmpy.fmi3 import FMU3Slave
        s = FMU3Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=ident, instanceName="library_rk4")
        s.instantiate()
        s.enterInitializationMode(startTime=0.0)
        get, put = s.getFloat64, s.setFloat64
    put(states + [vr["rk4_step"]], [*map(float, x0), float(h)])
    s.exitInitializationMode()
    out = np.empty((len(taus) + 1, 2 * plant.nq))
    out[0] = get(states)
    for k, u in enumerate(taus):
        put(torques, list(map(float, u)))
        s.doStep(k * h, h)
        out[k + 1] = get(states)
    s.terminate()
    s.freeInstance()
    return out


@pytest.mark.parametrize("mechanism", MECHANISMS)
def test_cosimulation_agrees_with_the_library_s_c_rk4_step(fmu, motion, object_cache, mechanism):
    # hmgen's C loop integrates with <p>_rk4_step, torque held over the step;
    # the same open-loop torque sequence and the same step.  The numpy RK4 of
    # the same sequence is the independent second reference.
    plant, x0, tau, _, _ = motion(mechanism)
    n = int(round(HORIZON / H))
    taus = S.torque_sequence(tau, H, n)
    ref = S.library_rk4_reference(plant, x0, taus, H)
    numpy_ref = S.shared_result(object_cache.parent / "hmgen-fmi-references",
                                f"{mechanism}-{H}-{HORIZON}-sequence",
                                lambda: S.rk4_reference(plant, x0, taus, np.zeros(2), H, n))
    assert_approx(ref[:, :plant.nq], numpy_ref[:, :plant.nq], rtol=0.0, atol=1e-8,
                  what=f"{mechanism}: library rk4_step against numpy RK4, q [rad]")
    for version in versions(mechanism):
        x = drive(fmu(mechanism, fmi_version=version), version, plant, x0, taus, H)
        dq = np.max(np.abs(x[:, :plant.nq] - ref[:, :plant.nq]))
        dq_numpy = np.max(np.abs(x[:, :plant.nq] - numpy_ref[:, :plant.nq]))
        print(f"{mechanism} FMI {version} CS: max |q_FMU - q_rk4_step| = {dq:.3g} rad, "
              f"max |q_FMU - q_numpy| = {dq_numpy:.3g} rad")
        assert_approx(x[:, :plant.nq], ref[:, :plant.nq], rtol=0.0, atol=1e-8,
                      what=f"{mechanism} FMI {version} CS against <p>_rk4_step, q [rad]")
        assert_approx(x[:, :plant.nq], numpy_ref[:, :plant.nq], rtol=0.0, atol=1e-8,
                      what=f"{mechanism} FMI {version} CS against numpy RK4, q [rad]")


@pytest.mark.parametrize("mechanism", MECHANISMS)
def test_cosimulation_agrees_with_rk4_over_forward_dynamics(fmu, motion, mechanism):
    plant, x0, tau, F, ref = motion(mechanism)
    for version in versions(mechanism):
        t, q = simulate(fmu(mechanism, fmi_version=version), plant, x0, tau, F, fmi_type="CoSimulation",
                        step_size=H, output_interval=H)
        k = np.round(t / H).astype(int)
        assert t[-1] == pytest.approx(HORIZON)
        assert_approx(q, ref[k, :plant.nq], rtol=0.0, atol=1e-8, what=f"{mechanism} FMI {version} CS q [rad]")


@pytest.mark.parametrize("mechanism", MECHANISMS)
def test_model_exchange_with_cvode_agrees_with_rk4(fmu, motion, mechanism):
    # FMPy holds ME inputs at their start values, as the reference holds
    # them; CVODE at rtol 1e-10 against RK4 at 1e-4 s (whose own error on
    # this swing is far below CVODE's).
    plant, x0, tau, F, ref = motion(mechanism)
    for version in versions(mechanism):
        t, q = simulate(fmu(mechanism, fmi_version=version), plant, x0, tau, F, fmi_type="ModelExchange",
                        solver="CVode", relative_tolerance=1e-10, output_interval=0.01)
        k = np.round(t / H).astype(int)
        assert t[-1] == pytest.approx(HORIZON)
        assert_approx(q, ref[k, :plant.nq], rtol=0.0, atol=1e-6, what=f"{mechanism} FMI {version} ME q [rad]")


@pytest.mark.parametrize("mechanism", MECHANISMS)
def test_internal_step_splits_a_long_communication_step(fmu, motion, mechanism):
    # One 1e-3 s communication step with rk4_step = 1e-4 s is ten library
    # steps: the reference takes the same ten.
    plant, x0, tau, F, ref = motion(mechanism)
    t, q = simulate(fmu(mechanism), plant, x0, tau, F, fmi_type="CoSimulation", step_size=1e-3,
                    output_interval=1e-3)
    k = np.round(t / H).astype(int)
    assert_approx(q, ref[k, :plant.nq], rtol=0.0, atol=1e-8, what=f"{mechanism} CS at 1e-3 s, q [rad]")


@pytest.mark.parametrize("mechanism", MECHANISMS)
def test_outputs_are_the_library_s_and_the_measure_the_geometry_s(fmu, motion, mechanism):
    from fmpy.fmi2 import FMU2Slave
    from hmgen.runtime.geometry import Geometry

    plant, x0, tau, F, ref = motion(mechanism)
    path = fmu(mechanism)
    md = fmpy.read_model_description(str(path))
    vr = S.value_references(md)
    s = FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(str(path)), modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="outputs")
    s.instantiate()
    values, names = start_values(md, plant, x0, tau, F)
    s.setupExperiment(startTime=0.0)
    s.setReal([vr[n] for n in values], list(values.values()))
    s.enterInitializationMode()
    s.exitInitializationMode()
    lib, p, m = plant.lib, plant.p, plant.mode
    point = lib.meta["output"]["point"]
    t = 0.0
    for _ in range(20):
        s.doStep(t, 5e-3)
        t += 5e-3
    x = np.array(s.getReal([vr[n] for n in names] + [vr[f"{n}_dot"] for n in names]))
    q, dq = x[:plant.nq], x[plant.nq:]
    qdep = np.array(s.getReal([vr[n] for n in lib.qdep_names]))
    assert_approx(qdep, lib.dependent_angles(p, m, q), rtol=0.0, atol=1e-15, what="dependent coordinates")
    pos, vel, _, _ = lib.output_kinematics(p, m, q, dq, np.zeros(plant.nq))
    out = np.array(s.getReal([vr[f"{point}_{c}"] for c in ("x", "y", "vx", "vy")]))
    assert_approx(out, np.concatenate([pos, vel]), rtol=0.0, atol=1e-15, what="output point")
    e = np.array(s.getReal([vr["kinetic_energy"], vr["potential_energy"]]))
    assert_approx(e, lib.energy(p, m, q, dq), rtol=0.0, atol=1e-15, what="energy")
    measure = s.getReal([vr["singularity_measure"]])[0]
    geo = Geometry(lib.meta, p).singularity_measure(np.concatenate([q, qdep]))
    assert measure == pytest.approx(float(geo), rel=1e-12)
    s.terminate()
    s.freeInstance()
