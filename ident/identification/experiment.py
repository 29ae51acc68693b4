"""Simulated identification experiments: what a perfectly tracked excitation would log.

The machine follows a prescribed trajectory exactly, so the torque it needs
is the inverse dynamics of the plant's parameters plus joint friction; the
logged signals then pass through the sensor models: encoder quantisation of
q (counts per revolution), Gaussian torque noise, and a delay of the torque
channel in samples.  These are the measurement effects identification must
survive; a closed-loop run (tracking error) changes the trajectory, not the
consistency of q and tau, so it is not needed to test the estimator.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .estimate import COULOMB_EPS

from hmgen.sim.scenario import Sensors  # noqa: F401  (the one measurement-channel record)
from hmgen.sim.sensors import apply_sensors


@dataclass(frozen=True)
class Fourier:
    """q_j(t) = offset_j + rate_j t + sum_k a_jk sin(k w t) + b_jk cos(k w t)."""

    omega: float
    offset: np.ndarray
    rate: np.ndarray
    a: np.ndarray  # (nq, K)
    b: np.ndarray  # (nq, K)

    def evaluate(self, t):
        t = np.asarray(t, dtype=float)[:, None]
        k = np.arange(1, self.a.shape[1] + 1)[None, :]
        wt = self.omega * k * t
        s, c = np.sin(wt), np.cos(wt)
        wk = self.omega * k
        q = self.offset + self.rate * t + s @ self.a.T + c @ self.b.T
        dq = self.rate + (c * wk) @ self.a.T - (s * wk) @ self.b.T
        ddq = -(s * wk ** 2) @ self.a.T - (c * wk ** 2) @ self.b.T
        return q, dq, ddq


@dataclass(frozen=True)
class Friction:
    viscous: np.ndarray = field(default_factory=lambda: np.zeros(0))
    coulomb: np.ndarray = field(default_factory=lambda: np.zeros(0))
    eps: float = COULOMB_EPS

    def torque(self, dq):
        if self.viscous.size == 0:
            return np.zeros_like(dq)
        return self.viscous * dq + self.coulomb * np.tanh(dq / self.eps)


def default_excitation(nq: int = 2) -> Fourier:
    """A five-bar excitation: crank 1 turning at 1.5 rad/s with harmonics, crank 2 oscillating."""
    w = 2 * np.pi / 4.0
    a = np.array([[0.5, 0.3, 0.15, 0.08, 0.05], [0.8, 0.4, 0.2, 0.1, 0.05]])[:nq]
    b = np.array([[0.2, -0.2, 0.1, -0.05, 0.03], [-0.3, 0.2, -0.1, 0.08, -0.04]])[:nq]
    return Fourier(omega=w, offset=np.array([0.39, 0.0])[:nq], rate=np.array([1.5, 0.0])[:nq], a=a, b=b)


def simulate(batch, p, mode, trajectory: Fourier, duration: float, dt: float, friction: Friction | None = None,
             sensors: Sensors | None = None, seed: int = 0):
    """(t, q_measured, tau_measured, q_true, tau_true)."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(round(duration / dt)) + 1) * dt
    q, dq, ddq = trajectory.evaluate(t)
    tau = batch.inverse_dynamics(p, mode, q, dq, ddq)
    if friction is not None:
        tau = tau + friction.torque(dq)
    qm, taum = apply_sensors(q.copy(), tau, sensors or Sensors(), rng)
    return t, qm, taum, q, tau
