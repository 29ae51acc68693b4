"""A stand-in for a compiled library, computed by the reference.

Used only to test the gate's own plumbing (it must pass on a correct model
and fail on a perturbed one) without a compiler.  The base parameters are
an orthonormal basis of the standard regressor's row space, so Y theta =
Y_std phi holds by construction.
"""

from __future__ import annotations

import numpy as np

from hmgen.verify.reference import Reference
from hmgen.verify.sampling import sample_states


class RefLibrary:
    def __init__(self, meta: dict, perturb=None):
        self.meta = meta
        self.ref = Reference(meta)
        self.nq = self.ref.nq
        self.ntheta = int(meta["dimensions"]["ntheta"])
        # The stand-in serves the functions it has a reference formula for;
        # the gate's coverage rule then applies to that set.
        self.functions = {suffix: f for f in meta["functions"]
                          if hasattr(self, "_" + (suffix := f["name"].removeprefix(meta["prefix"] + "_")))}
        self.perturb = perturb or {}
        self._basis = {}

    def _N(self, p):
        geo = tuple(np.round(p, 15))
        if geo not in self._basis:
            rng = np.random.default_rng(0)
            rows = [self.ref.standard_regressor(s.p, s.mode, s.q, s.dq, s.ddq)
                    for s in sample_states(self.ref, rng, p, 8, min_measure=0.2)]
            _, _, vt = np.linalg.svd(np.vstack(rows))
            self._basis[geo] = vt[:self.ntheta].T
        return self._basis[geo]

    def call(self, suffix, p=None, p_hat=None, mode=1, q=None, dq=None, ddq=None, tau=None, **kw):
        f = getattr(self, "_" + suffix)
        out = f(p=p, mode=mode, q=q, dq=dq, ddq=ddq, tau=tau, **kw)
        g = self.perturb.get(suffix)
        return g(out) if g else out

    def _dependent_angles(self, p, mode, q, **_):
        return self.ref.dependent(p, mode, q)

    def _mass_matrix(self, p, mode, q, **_):
        return self.ref.mass_matrix(p, mode, q)

    def _coriolis_matrix(self, p, mode, q, dq, **_):
        return self.ref.state(p, mode, q, dq).C

    def _gravity_vector(self, p, mode, q, **_):
        return self.ref.state(p, mode, q, np.zeros(self.nq)).G

    def _mass_matrix_dot(self, p, mode, q, dq, **_):
        return self.ref.state(p, mode, q, dq).Ddot

    def _inverse_dynamics(self, p, mode, q, dq, ddq, **_):
        return self.ref.inverse_dynamics(p, mode, q, dq, ddq)

    def _forward_dynamics(self, p, mode, q, dq, tau, **_):
        return self.ref.forward_dynamics(p, mode, q, dq, tau)

    def _energy(self, p, mode, q, dq, **_):
        return self.ref.energy(p, mode, q, dq)

    def _base_parameters(self, p, **_):
        return self._N(self._geometry(p)).T @ self.ref.standard_parameters(p)

    def _regressor(self, p, mode, q, dq, ddq, **_):
        return self.ref.standard_regressor(p, mode, q, dq, ddq) @ self._N(self._geometry(p))

    def _geometry(self, p):
        # The basis depends on geometry only; key it on p with the inertial entries fixed.
        from hmgen.verify.gate import _inertial_mask

        g = np.array(p, float)
        g[_inertial_mask(self.meta)] = 1.0
        return g

    def _computed_torque(self, p, mode, q, dq, Kp, Kv, q_des, dq_des, ddq_des, **_):
        return self.ref.state(p, mode, q, dq).computed_torque(Kp, Kv, q_des, dq_des, ddq_des)

    def _sliding_mode(self, p, mode, q, dq, P, Ks, phi, q_des, dq_des, ddq_des, **_):
        return self.ref.state(p, mode, q, dq).sliding_mode(P, Ks, phi, q_des, dq_des, ddq_des)
