"""The seven-bar hybrid machine (derive/mechanisms/sevenbar.py) as a physical
system: energy is conserved in free motion, and with motor torques and a
process force on the ram the energy change equals the work done on it.

The integrator here is a plain RK4 written in the test, calling only the
generated library (forward dynamics, energy, output kinematics): the checks
are independent of sim/.
"""

from __future__ import annotations

import ctypes
import math

import numpy as np
import pytest

from hmgen.codegen import cbuild
from hmgen.runtime.params import load_params

DP = ctypes.POINTER(ctypes.c_double)
PATHS = cbuild.paths("sevenbar")
MODE = 0  # both dyads on their +1 branch: P3 above P1 -> P2, the rod pointing up


@pytest.fixture(scope="module")
def lib(verified):
    if not PATHS.sources:
        pytest.skip("generated/sevenbar is missing: run `make derive`")
    return ctypes.CDLL(str(verified("sevenbar").lib))


@pytest.fixture(scope="module")
def p():
    return np.array(load_params(cbuild.REPO / "params" / "sevenbar.toml", "sevenbar"), dtype=float)


class Plant:
    """Raw ctypes calls with preallocated buffers (the RK4 loop makes ~1e6)."""

    def __init__(self, lib, p):
        self.lib, self.p = lib, (ctypes.c_double * len(p))(*p)
        self.q, self.dq, self.tau = (ctypes.c_double * 2)(), (ctypes.c_double * 2)(), (ctypes.c_double * 2)()
        self.ddq, self.E = (ctypes.c_double * 2)(), (ctypes.c_double * 2)()
        self.zero = (ctypes.c_double * 2)()
        self.x, self.v, self.a, self.J = ((ctypes.c_double * n)() for n in (2, 2, 2, 4))
        self.F, self.tau_ext = (ctypes.c_double * 2)(), (ctypes.c_double * 2)()

    def _set(self, x):
        self.q[0], self.q[1], self.dq[0], self.dq[1] = x

    def accel(self, x, tau, F):
        """ddq under motor torques tau and the force F on the ram's pin."""
        self._set(x)
        self.F[0], self.F[1] = F
        assert self.lib.sevenbar_output_force(self.p, MODE, self.q, self.F, self.tau_ext) == 0
        self.tau[0], self.tau[1] = tau[0] + self.tau_ext[0], tau[1] + self.tau_ext[1]
        st = self.lib.sevenbar_forward_dynamics(self.p, MODE, self.q, self.dq, self.tau, self.ddq)
        assert st == 0, f"forward dynamics status {st} at {x}"
        return self.ddq[0], self.ddq[1]

    def ram_velocity(self, x):
        self._set(x)
        assert self.lib.sevenbar_output_kinematics(self.p, MODE, self.q, self.dq, self.zero,
                                                    self.x, self.v, self.a, self.J) == 0
        return self.v[0], self.v[1]

    def energy(self, x):
        self._set(x)
        assert self.lib.sevenbar_energy(self.p, MODE, self.q, self.dq, self.E) == 0
        return self.E[0] + self.E[1]


def simulate(plant, x0, T, dt, tau_of_t, F_of_t):
    """RK4 on (q, dq, W_motors, W_load): dW_motors/dt = tau . dq and
    dW_load/dt = F . v_ram (v_ram from the output kinematics, not from the
    generalized force the dynamics uses)."""

    def f(t, s):
        x = s[:4]
        tau, F = tau_of_t(t), F_of_t(t)
        a = plant.accel(x, tau, F)
        v = plant.ram_velocity(x)
        return (x[2], x[3], a[0], a[1], tau[0] * x[2] + tau[1] * x[3], F[0] * v[0] + F[1] * v[1])

    s = (*x0, 0.0, 0.0)
    t = 0.0
    for _ in range(int(round(T / dt))):
        k1 = f(t, s)
        k2 = f(t + dt / 2, tuple(si + dt / 2 * ki for si, ki in zip(s, k1)))
        k3 = f(t + dt / 2, tuple(si + dt / 2 * ki for si, ki in zip(s, k2)))
        k4 = f(t + dt, tuple(si + dt * ki for si, ki in zip(s, k3)))
        s = tuple(si + dt / 6 * (a + 2 * b + 2 * c + d) for si, a, b, c, d in zip(s, k1, k2, k3, k4))
        t += dt
    return s


def _no_torque(t):
    return (0.0, 0.0)


def _no_force(t):
    return (0.0, 0.0)


def _check_free_motion(lib, p, T):
    plant = Plant(lib, p)
    # released with the flywheel crank at the CV speed; gravity then whirls the servo crank
    x0 = (0.4, 0.1, 3.0, 0.0)
    E0 = plant.energy(x0)
    s = simulate(plant, x0, T, 1e-4, _no_torque, _no_force)
    drift = abs(plant.energy(s[:4]) - E0) / abs(E0)
    # the flywheel at 3 rad/s cannot lift the ram over its top (0.22 J against
    # ~1.3 J), so the crank rocks; the servo crank whirls: a large motion
    assert abs(s[1] - x0[1]) + abs(s[3] - x0[3]) > 1.0, "the test motion should be large"
    return drift


def test_free_motion_conserves_energy_short(lib, p):
    assert _check_free_motion(lib, p, 2.0) < 1e-9


@pytest.mark.slow
def test_free_motion_conserves_energy_10s(lib, p):
    # issue 13: relative drift < 1e-9 over 10 s at RK4 dt = 1e-4
    assert _check_free_motion(lib, p, 10.0) < 1e-9


def _stamping_force(t):
    """A vertical load on the ram, 0 -> -150 N -> 0 over 0.2 .. 0.6 s (smooth)."""
    if 0.2 <= t <= 0.6:
        return (0.0, -150.0 * math.sin(math.pi * (t - 0.2) / 0.4) ** 2)
    return (0.0, 0.0)


def _motor_torques(t):
    # mild enough that the motion is resolved at dt = 1e-4 (halving dt moves
    # the work by < 1e-7 J); stronger torques whirl the servo crank so fast
    # that RK4's own error, not the model, would dominate the balance
    return (0.2 * math.sin(3.0 * t), 0.1 * math.cos(2.0 * t))


def test_power_balance_with_ram_force(lib, p):
    """E(T) - E(0) = work of the motors + work of the load on the ram, and the
    load's share is real work (the force is not silently ignored)."""
    plant = Plant(lib, p)
    x0 = (0.4, 0.1, 2.0, 0.0)
    E0 = plant.energy(x0)
    s = simulate(plant, x0, 1.0, 1e-4, _motor_torques, _stamping_force)
    dE, W_motor, W_load = plant.energy(s[:4]) - E0, s[4], s[5]
    assert abs(W_load) > 0.1, f"the load should do real work in this test, did {W_load} J"
    # every term is O(1 J); RK4 at dt = 1e-4 leaves ~1e-10 J
    assert abs(dE - W_motor - W_load) <= 1e-8 * (abs(E0) + abs(W_motor) + abs(W_load)), (dE, W_motor, W_load)


def test_ram_force_changes_the_motion(lib, p):
    """The same torques without the load end elsewhere, with an energy that
    differs by the load's work (to RK4 accuracy)."""
    plant = Plant(lib, p)
    x0 = (0.4, 0.1, 2.0, 0.0)
    loaded = simulate(plant, x0, 1.0, 1e-4, _motor_torques, _stamping_force)
    free = simulate(plant, x0, 1.0, 1e-4, _motor_torques, _no_force)
    assert abs(loaded[1] - free[1]) > 1e-3
    dE = plant.energy(loaded[:4]) - plant.energy(free[:4])
    scale = plant.energy(loaded[:4]) + abs(loaded[4]) + abs(loaded[5]) + abs(free[4])
    assert abs(dE - (loaded[4] + loaded[5] - free[4])) < 1e-8 * scale


def _dep(lib, p, mode, q):
    out = (ctypes.c_double * 4)()
    st = lib.sevenbar_dependent_angles((ctypes.c_double * len(p))(*p), mode, (ctypes.c_double * 2)(*q), out)
    return st, np.array(out[:])


def test_every_branch_of_each_dyad_assembles_differently(lib, p):
    """Modes 0..3 pick the branch of each dyad independently: bit 0 flips
    the coupler pair (q3, q4), bit 1 the rod and ram (q5, s), nothing else."""
    q = (0.3, 0.1)
    sols = {}
    for mode in range(4):
        st, d = _dep(lib, p, mode, q)
        assert st == 0, f"mode {mode}: status {st}"
        sols[mode] = d
    # the rod-ram branch does not change the five-bar's angles
    np.testing.assert_array_equal(sols[0][:2], sols[2][:2])
    np.testing.assert_array_equal(sols[1][:2], sols[3][:2])
    # the five-bar branch moves P3, so every dependent coordinate changes
    assert np.all(np.abs(sols[0] - sols[1]) > 1e-3)
    # rod up (bit 1 clear) puts the ram above P3, rod down below it
    assert sols[0][3] > 0.3 and sols[2][3] < 0.3
    # each mode's solution closes both loops
    L = dict(zip(("L1", "L2", "L3", "L4", "L5", "L6", "e"), p[:7]))
    for mode, (q3, q4, q5, s) in sols.items():
        P1 = np.array([L["L1"] * math.cos(q[0]), L["L1"] * math.sin(q[0])])
        P2 = np.array([L["L5"] + L["L2"] * math.cos(q[1]), L["L2"] * math.sin(q[1])])
        P3 = P1 + L["L3"] * np.array([math.cos(q3), math.sin(q3)])
        P3b = P2 + L["L4"] * np.array([math.cos(q4), math.sin(q4)])
        S = P3 + L["L6"] * np.array([math.cos(q5), math.sin(q5)])
        assert np.max(np.abs(P3 - P3b)) < 1e-14 and np.max(np.abs(S - np.array([L["e"], s]))) < 1e-14, mode


def test_mode_outside_the_bit_mask_is_refused(lib, p):
    for mode in (-1, 4, 7):
        st, _ = _dep(lib, p, mode, (0.3, 0.1))
        assert st == -4, f"mode {mode}: status {st}, want ERR_INVALID_MODE (-4)"
