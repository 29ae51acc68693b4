"""Bad input gives an error status and a log line naming the problem, and no NaN.

Each case goes through FMPy's low-level API with a logger that collects the
FMU's messages; the expected text is the library's own status message (read
through hmgen's ctypes binding) or the name of the refused variable.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy.fmi1 import FMICallException  # noqa: E402

import hmgen  # noqa: E402
from tests.fmi import support as S  # noqa: E402

MECHANISMS = list(hmgen.mechanisms())
BOTH = [(m, 2) for m in MECHANISMS] + [("fivebar", 3), ("sevenbar", 3)]


class Instance:
    """One plant FMU instance, Co-Simulation, in FMI 2 or 3, with its log."""

    def __init__(self, path, version):
        self.md = fmpy.read_model_description(str(path))
        self.vr = S.value_references(self.md)
        self.log = S.Log()
        unzipped = fmpy.extract(str(path))
        ident = self.md.coSimulation.modelIdentifier
        if version == 2:
            from fmpy.fmi2 import FMU2Slave
            self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=unzipped, modelIdentifier=ident, instanceName="bad")
            self.fmu.instantiate(callbacks=self.log.fmi2_callbacks())
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
        else:
            from fmpy.fmi3 import FMU3Slave
            self.fmu = FMU3Slave(guid=self.md.guid, unzipDirectory=unzipped, modelIdentifier=ident, instanceName="bad")
            self.fmu.instantiate(logMessage=self.log.fmi3)
            self.fmu.enterInitializationMode(startTime=0.0)
        self.version = version

    def set(self, name, value):
        if name == "mode":
            f = self.fmu.setInteger if self.version == 2 else self.fmu.setInt32
            return f([self.vr[name]], [int(value)])
        f = self.fmu.setReal if self.version == 2 else self.fmu.setFloat64
        return f([self.vr[name]], [float(value)])

    def get(self, names):
        f = self.fmu.getReal if self.version == 2 else self.fmu.getFloat64
        return f([self.vr[n] for n in names])

    def step(self, t, h):
        return self.fmu.doStep(t, h)

    def close(self):
        self.fmu.freeInstance()


def unassembled_q(lib, p, mode):
    """A configuration the library refuses with ERR_NOT_ASSEMBLED, or None."""
    grid = np.linspace(-math.pi, math.pi, 25)
    for q in itertools.product(grid, repeat=lib.nq):
        try:
            lib.dependent_angles(p, mode, np.array(q))
        except hmgen.HmgenError as e:
            if getattr(e, "status", None) == lib.status_codes["ERR_NOT_ASSEMBLED"]:
                return np.array(q)
    return None


def shortened(plant):
    """Parameters whose loop does not close everywhere, and a configuration
    where it does not: the shipped machines (Table 1's five-bar included)
    close at every crank angle, so the links that are not driven are
    shortened until some configuration tears."""
    lib, meta = plant.lib, plant.lib.meta
    driven = set(lib.q_names)
    names = [p["name"] for p in meta["parameters"]]
    links = {pt["along"] for b in meta["mechanism"]["bodies"] if b["coordinate"] not in driven
             for pt in b["points"] if pt["along"] in names}
    for factor in (1.0, 0.8, 0.6, 0.4, 0.2):
        p = plant.p.copy()
        for n in links:
            p[names.index(n)] *= factor
        q = unassembled_q(lib, p, plant.mode)
        if q is not None:
            return p, q
    raise AssertionError(f"{plant.name}: no shortening tears the loop")


@pytest.mark.parametrize("mechanism,version", BOTH)
def test_unassembled_start_state_is_refused_with_the_library_message(fmu, mechanism, version):
    path = fmu(mechanism, fmi_version=version)
    inst = Instance(path, version)
    plant = S.plant_of(inst.md, mechanism)
    p, q = shortened(plant)
    for n, v in zip(plant.lib.param_names, p):
        inst.set(n, v)
    for n, v in zip(plant.lib.q_names, q):
        inst.set(n, v)
    with pytest.raises(FMICallException):
        inst.fmu.exitInitializationMode()
    expected = plant.lib.status_message(plant.lib.status_codes["ERR_NOT_ASSEMBLED"])
    assert any(expected in m for m in inst.log.errors()), inst.log.lines
    inst.close()


@pytest.mark.parametrize("mechanism,version", BOTH)
def test_nan_torque_is_refused_naming_the_input_and_the_state_stays_finite(fmu, mechanism, version):
    inst = Instance(fmu(mechanism, fmi_version=version), version)
    inst.fmu.exitInitializationMode()
    lib = hmgen.library(mechanism)
    states = list(lib.q_names) + [f"{n}_dot" for n in lib.q_names]
    before = inst.get(states)
    name = f"tau_{lib.q_names[-1]}"
    with pytest.raises(FMICallException):
        inst.set(name, float("nan"))
    assert any(name in m and "non-finite" in m for m in inst.log.errors()), inst.log.lines
    inst.step(0.0, 1e-4)
    after = inst.get(states)
    assert np.all(np.isfinite(after)) and not np.array_equal(before, after)
    inst.close()


@pytest.mark.parametrize("mechanism,version", BOTH)
def test_negative_mass_is_refused_at_initialisation_by_name(fmu, mechanism, version):
    inst = Instance(fmu(mechanism, fmi_version=version), version)
    lib = hmgen.library(mechanism)
    mass = next(p["name"] for p in lib.meta["parameters"] if p["role"] == "mass")
    inst.set(mass, -0.5)
    with pytest.raises(FMICallException):
        inst.fmu.exitInitializationMode()
    errors = inst.log.errors()
    assert any(f"parameter {mass} = -0.5 refused" in m for m in errors), inst.log.lines
    assert any(lib.status_message(lib.status_codes["ERR_INVALID_PARAMETERS"]) in m for m in errors)
    # and no other parameter is blamed
    others = [p["name"] for p in lib.meta["parameters"] if p["name"] != mass]
    assert not any(f"parameter {o} =" in m for m in errors for o in others)
    inst.close()


@pytest.mark.parametrize("mechanism", ["fivebar"])
def test_invalid_mode_and_a_state_that_turns_singular_give_errors_not_nan(fmu, mechanism):
    inst = Instance(fmu(mechanism), 2)
    plant = S.plant_of(inst.md, mechanism)
    inst.set("mode", 7)
    with pytest.raises(FMICallException):
        inst.fmu.exitInitializationMode()
    assert any("mode = 7 refused" in m for m in inst.log.errors()), inst.log.lines
    inst.close()
    # Drive the crank of a machine with shortened links with a large torque
    # until the chain straightens or tears: the step that reaches it fails,
    # the state read after is finite.
    inst = Instance(fmu(mechanism), 2)
    p, _ = shortened(plant)
    for n, v in zip(plant.lib.param_names, p):
        inst.set(n, v)
    inst.fmu.exitInitializationMode()
    inst.set(f"tau_{plant.lib.q_names[0]}", 50.0)
    t, failed = 0.0, False
    for _ in range(20000):
        try:
            inst.step(t, 1e-4)
        except FMICallException:
            failed = True
            break
        t += 1e-4
    states = list(plant.lib.q_names) + [f"{n}_dot" for n in plant.lib.q_names]
    assert failed, "50 N m on the crank never drove the five-bar out of its workspace"
    assert inst.log.errors() and "refused" in inst.log.errors()[-1]
    assert np.all(np.isfinite(inst.fmu.getReal([inst.vr[n] for n in states])))
    # The failed step is not taken: the state is the last one the library
    # accepted, and its outputs are still there.
    measure = inst.get(["singularity_measure"])[0]
    assert np.isfinite(measure) and measure >= 0.0
    print(inst.log.errors()[-1], f"(measure before it: {measure:.3g})")
    inst.close()


PROJECTED = "adaptive_estimated_projected"


@pytest.mark.parametrize("version", [2, 3])
def test_projection_box_is_refused_at_initialisation_by_name(fmu, version):
    """The projected adaptive controller: an empty box, or a start estimate
    outside it, is refused at ExitInitializationMode naming the parameter."""
    path = fmu("fivebar", scenario="paper", controller="adaptive", case=PROJECTED, fmi_version=version)
    md = fmpy.read_model_description(str(path))
    theta = [t["name"] for t in hmgen.library("fivebar").meta["theta"]]
    start = S.start_values(md)
    t0, t1 = theta[0], theta[-1]
    trials = [
        # theta_max below theta_min
        ({f"theta_max_{t0}": start[f"theta_min_{t0}"] - 1e-3}, f"parameter theta_max_{t0} ="),
        # the start estimate outside the (valid) box, above and below
        ({f"theta_hat0_{t1}": start[f"theta_max_{t1}"] + 1e-3}, f"parameter theta_hat0_{t1} ="),
        ({f"theta_min_{t0}": start[f"theta_hat0_{t0}"] + 1e-6, f"theta_max_{t0}": start[f"theta_hat0_{t0}"] + 1.0},
         f"parameter theta_hat0_{t0} ="),
    ]
    for values, expected in trials:
        inst = Instance(path, version)
        for n, v in values.items():
            inst.set(n, v)
        with pytest.raises(FMICallException):
            inst.fmu.exitInitializationMode()
        assert any(expected in m and "refused" in m for m in inst.log.errors()), inst.log.lines
        inst.close()
    # the start values themselves are accepted
    inst = Instance(path, version)
    inst.fmu.exitInitializationMode()
    inst.close()


def test_projection_box_is_refused_when_built(tmp_path):
    from hmgen.fmi import FmuError, build_fmu
    theta = [t["name"] for t in hmgen.library("fivebar").meta["theta"]]
    case = hmgen.load_scenario(hmgen.scenario_path("paper")).case(PROJECTED)
    lo, hi = list(case.gains["theta_min"]), list(case.gains["theta_max"])
    out = tmp_path / "x.fmu"
    common = dict(scenario="paper", controller="adaptive", case=PROJECTED)
    with pytest.raises(FmuError, match="theta_min given without theta_max"):
        build_fmu("fivebar", out, gains={"theta_max": None}, **common)
    with pytest.raises(FmuError, match=f"theta_max_{theta[0]} = .* is below theta_min_{theta[0]}"):
        build_fmu("fivebar", out, gains={"theta_max": [lo[0] - 1.0] + hi[1:]}, **common)
    with pytest.raises(FmuError, match=f"theta_hat0_{theta[1]} = .* outside the projection box"):
        build_fmu("fivebar", out, gains={"theta_min": lo[:1] + [hi[1] * 2] + lo[2:],
                                         "theta_max": [abs(h) * 3 for h in hi]}, **common)
    with pytest.raises(FmuError, match="the sliding_mode law has none"):
        build_fmu("fivebar", out, scenario="paper", controller="sliding_mode", gains={"theta_min": lo, "theta_max": hi})
    assert not out.exists()
