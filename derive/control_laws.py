"""The paper's two control laws, written on the derived model.

Both are expressions in the same standard parameters as the model, so the
generated controller evaluates the model with whatever parameter vector it
is given (the controller's estimate ``p_hat``).  The discontinuous part of
the sliding-mode law (-Ks sgn(s) or -Ks sat(s/phi)) is left to the C layer:
it is a branch on the sign of s, not an expression worth differentiating.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .lagrangian import Dynamics


@dataclass(frozen=True)
class ControlLaws:
    """Attributes
    ----------
    q_des, dq_des, ddq_des, Kp, Kv, slope : tuple of Symbol
        Desired trajectory, diagonal CT gains, diagonal sliding slope P12.
    computed_torque : Matrix (n, 1)
        Eq. (28): D (ddq_des - Kv de - Kp e) + C dq + G, e = q - q_des
        (in the intermediate symbols of ``Dynamics.intermediates``).
    sliding_model_part : Matrix (n, 1)
        Model part of eq. (30): D dv + C(q, dq) v + G with
        v = dq_des - P e, dv = ddq_des - P de.
    sliding_surface : Matrix (n, 1)
        s = de + P e.
    """

    q_des: tuple
    dq_des: tuple
    ddq_des: tuple
    Kp: tuple
    Kv: tuple
    slope: tuple
    computed_torque: sp.Matrix
    sliding_model_part: sp.Matrix
    sliding_surface: sp.Matrix


def derive_control_laws(dyn: Dynamics) -> ControlLaws:
    n = len(dyn.dq)
    mk = lambda stem: tuple(sp.symbols(f"{stem}1:{n + 1}", real=True))  # noqa: E731
    qd, dqd, ddqd = mk("qdes"), mk("dqdes"), mk("ddqdes")
    Kp, Kv, lam = mk("Kp"), mk("Kv"), mk("Pslope")
    # The model's q symbols are the first n generalised coordinates.
    q = tuple(sp.Symbol(str(d)[1:], real=True) for d in dyn.dq)
    e = sp.Matrix([q[i] - qd[i] for i in range(n)])
    de = sp.Matrix([dyn.dq[i] - dqd[i] for i in range(n)])
    D, C, G = dyn.mass_matrix, dyn.coriolis_matrix, dyn.gravity_vector
    a = sp.Matrix([ddqd[i] - Kv[i] * de[i] - Kp[i] * e[i] for i in range(n)])
    # D a + C dq + G is the inverse dynamics at ddq = a: use the cheaper
    # projected form (equal to the Christoffel form; the gate checks it).
    tau_ct = dyn.inverse_dynamics_projected.xreplace(dict(zip(dyn.ddq, a)))
    v = sp.Matrix([dqd[i] - lam[i] * e[i] for i in range(n)])
    dv = sp.Matrix([ddqd[i] - lam[i] * de[i] for i in range(n)])
    tau_sm = D * dv + C * v + G
    s = sp.Matrix([de[i] + lam[i] * e[i] for i in range(n)])
    return ControlLaws(qd, dqd, ddqd, Kp, Kv, lam, tau_ct, tau_sm, s)
