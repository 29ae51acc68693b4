"""Energy identities of the compiled model along RK4 trajectories.

RK4's global error is O((omega dt)^4); for Table 1 at a few rad/s,
omega dt ~ 1e-3 and the energy error per unit time is ~1e-12 relative, so the
1e-9 bound on relative drift leaves a wide margin while any inconsistency of
D, C, G (a wrong Coriolis sign, a D that is not the energy's Hessian) drifts
by O(1e-3) or more within a second.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests import fivebar_analytic as R

DT = 1e-4


def _rk4_run(fb, p, mode, x0, T, torque=None):
    """Integrate x = (q, dq, W) with dW/dt = dq . tau(t); returns the final
    state and the energy samples (t, K + V, W) every 0.1 s."""

    def f(t, x):
        tau = torque(t) if torque else np.zeros(2)
        ddq = fb.forward_dynamics(p, mode, x[0:2], x[2:4], tau)
        return np.array([x[2], x[3], ddq[0], ddq[1], x[2:4] @ tau])

    x = np.concatenate([x0, [0.0]])
    n = int(round(T / DT))
    every = int(round(0.1 / DT))
    out = []
    for i in range(n + 1):
        if i % every == 0 or i == n:
            E = fb.energy(p, mode, x[0:2], x[2:4])
            out.append((i * DT, E[0] + E[1], x[4], E[0]))
        if i == n:
            break
        t = i * DT
        k1 = f(t, x)
        k2 = f(t + DT / 2, x + DT / 2 * k1)
        k3 = f(t + DT / 2, x + DT / 2 * k2)
        k4 = f(t + DT, x + DT * k3)
        x = x + DT / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x, np.array(out)


def _free_motion(fb, T, capsys):
    x0 = np.array([math.pi / 8, 0.0, 30.0, -5.0])  # fast enough for q1 to turn over fully
    x, hist = _rk4_run(fb, R.TABLE1, 1, x0, T)
    E0 = hist[0, 1]
    drift = np.max(np.abs(hist[:, 1] - E0)) / abs(E0)
    with capsys.disabled():
        print(f"\nfree motion RK4 dt={DT:g} s over {T:g} s: E0 = {E0:.9f} J, "
              f"max |E - E0| / |E0| = {drift:.3e}, q1 travelled {x[0] - x0[0]:.3f} rad")
    assert drift < 1e-9
    return drift


def test_free_motion_conserves_energy(fb, capsys):
    """tau = 0: RK4 at dt = 1e-4 s over 2 s, relative drift < 1e-9."""
    _free_motion(fb, 2.0, capsys)


@pytest.mark.slow
def test_free_motion_conserves_energy_10s(fb, capsys):
    _free_motion(fb, 10.0, capsys)


def test_power_balance_integral_of_dq_tau_is_energy_change(fb, capsys):
    """With torque, E(T) - E(0) = integral of dq^T tau dt (W integrated with
    the same RK4 steps, so only the method's O(dt^4) error remains)."""
    torque = lambda t: np.array([0.3 * math.sin(3 * t), -0.2 * math.cos(2 * t) + 0.05])  # noqa: E731
    x0 = np.array([0.3, -1.0, 2.0, 1.0])
    x, hist = _rk4_run(fb, R.TABLE2, -1, x0, 1.0, torque)
    err = np.abs((hist[:, 1] - hist[0, 1]) - hist[:, 2])
    scale = np.max(np.abs(hist[:, 2])) + np.max(hist[:, 3])
    with capsys.disabled():
        print(f"\npower balance over 1 s: work {hist[-1, 2]:.6e} J, max |dE - W| = {np.max(err):.3e} J "
              f"({np.max(err) / scale:.3e} relative)")
    assert np.max(err) / scale < 1e-9
