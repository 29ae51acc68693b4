"""A stand-in for :class:`sim.binding.FiveBar` computed by the reference.

Used only to test the gate's own plumbing (it must pass on a correct model and
fail on a perturbed one) without a compiled library.
"""

from __future__ import annotations

import numpy as np

from . import numeric as R


class RefFiveBar:
    def __init__(self, ntheta=7, perturb=None):
        self.ntheta = ntheta
        self.nq, self.np = 2, R.NP
        self._basis = {}
        self.perturb = perturb or {}

    def _p(self, name, out):
        f = self.perturb.get(name)
        return f(out) if f else out

    def dependent_angles(self, p, mode, q):
        return self._p("dependent_angles", R.dependent(p, mode, q))

    def mass_matrix(self, p, mode, q):
        return self._p("mass_matrix", R.mass_matrix(p, mode, q))

    def coriolis_matrix(self, p, mode, q, dq):
        return self._p("coriolis_matrix", R.coriolis_matrix(p, mode, q, dq))

    def gravity_vector(self, p, mode, q):
        return self._p("gravity_vector", R.gravity_vector(p, mode, q))

    def mass_matrix_dot(self, p, mode, q, dq):
        return self._p("mass_matrix_dot", R.mass_matrix_dot(p, mode, q, dq))

    def inverse_dynamics(self, p, mode, q, dq, ddq):
        return self._p("inverse_dynamics", R.inverse_dynamics(p, mode, q, dq, ddq))

    def forward_dynamics(self, p, mode, q, dq, tau):
        return self._p("forward_dynamics", R.forward_dynamics(p, mode, q, dq, tau))

    def energy(self, p, mode, q, dq):
        return self._p("energy", R.energy(p, mode, q, dq))

    def _N(self, p):
        key = tuple(np.round(np.asarray(p)[[0, 1, 2, 3, 4, 17]], 15))
        if key not in self._basis:
            rng = np.random.default_rng(0)
            rows = []
            for _ in range(12):
                mode = 1
                while True:
                    q = rng.uniform(-np.pi, np.pi, 2)
                    if R.assembles(p, *q) and R.singularity_measure(p, mode, *q) > 0.2:
                        break
                rows.append(R.standard_regressor(p, mode, q, rng.normal(0, 3, 2), rng.normal(0, 10, 2)))
            _, s, vt = np.linalg.svd(np.vstack(rows))
            self._basis[key] = vt[:self.ntheta].T  # (12, ntheta), orthonormal row-space basis
        return self._basis[key]

    def base_parameters(self, p):
        return self._N(p).T @ R.standard_parameters(p)

    def regressor(self, p, mode, q, dq, ddq):
        return R.standard_regressor(p, mode, q, dq, ddq) @ self._N(p)

    def computed_torque(self, p_hat, mode, Kp, Kv, q, dq, q_des, dq_des, ddq_des):
        return self._p("computed_torque", R.State(p_hat, mode, q, dq).computed_torque(
            np.asarray(Kp), np.asarray(Kv), np.asarray(q_des), np.asarray(dq_des), np.asarray(ddq_des)))

    def sliding_mode(self, p_hat, mode, P, Ks, phi, q, dq, q_des, dq_des, ddq_des):
        return self._p("sliding_mode", R.State(p_hat, mode, q, dq).sliding_mode(
            np.asarray(P), np.asarray(Ks), phi, np.asarray(q_des), np.asarray(dq_des), np.asarray(ddq_des)))
