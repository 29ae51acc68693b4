"""Lagrangian dynamics of the reduced (independent-coordinate) system.

Energies are written in the *standard inertial parameters* of each link -
mass ``M``, first moment ``MX = m * Lc`` and inertia about the proximal
joint ``J = I + m * Lc**2`` - because the dynamics are linear in them
(property (f)); the physical parameters (m, Lc, I) enter only through
:func:`standard_parameter_values`.

The reduced inertia matrix is D = S^T H S with H the inertia matrix of the
open tree in all coordinates and S = d q_all / d q_ind the velocity map.
The Coriolis matrix is built from Christoffel symbols of D, with every
derivative a *total* derivative along the constraint manifold.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .kinematics import Kinematics
from .mechanism import Link, Mechanism, Slider


@dataclass(frozen=True)
class StandardParameter:
    symbol: sp.Symbol
    link: str
    kind: str  # "J", "MX" or "M"


def standard_parameters(mech: Mechanism) -> tuple[StandardParameter, ...]:
    out = []
    for ln in mech.links:
        idx = ln.name.removeprefix("link")
        # A slider translates without rotating: only its mass enters.
        for kind in ("M",) if isinstance(ln, Slider) else ("J", "MX", "M"):
            out.append(StandardParameter(sp.Symbol(f"{kind}{idx}", real=True), ln.name, kind))
    return tuple(out)


def standard_parameter_values(mech: Mechanism) -> dict:
    """Map each standard-parameter symbol to its expression in (m, Lc, I)."""
    vals = {}
    by_link = {ln.name: ln for ln in mech.links}
    for sp_ in standard_parameters(mech):
        ln: Link | Slider = by_link[sp_.link]
        if sp_.kind == "M":
            vals[sp_.symbol] = ln.mass
        elif sp_.kind == "MX":
            vals[sp_.symbol] = ln.mass * ln.com_offset
        else:
            vals[sp_.symbol] = ln.inertia + ln.mass * ln.com_offset**2
    return vals


@dataclass(frozen=True)
class Dynamics:
    """Reduced dynamics in the standard parameters.

    All matrices are expressions in ``q_all`` (dependent coordinates appear
    as symbols, to be evaluated at the solved configuration), the
    independent velocities ``dq`` and the standard parameters.
    """

    dq: tuple
    ddq: tuple
    tree_inertia: sp.Matrix          # H, (n_all, n_all)
    mass_matrix: sp.Matrix           # D, (n_ind, n_ind)
    mass_matrix_partials: tuple      # dD/dq_ind[k], each (n_ind, n_ind)
    christoffel: tuple               # c[i][j][k] = 1/2 (dD_kj/dq_i + dD_ki/dq_j - dD_ij/dq_k)
    coriolis_matrix: sp.Matrix       # C, (n_ind, n_ind)
    mass_matrix_dot: sp.Matrix       # Ddot, (n_ind, n_ind)
    gravity_vector: sp.Matrix        # G, (n_ind, 1)
    kinetic_energy: sp.Expr
    potential_energy: sp.Expr
    inverse_dynamics: sp.Matrix      # D ddq + C dq + G, (n_ind, 1)
    # The projected (tree) form of the same dynamics, used where only the
    # torque is needed because it is several times cheaper:
    #   tau = S^T (H ddq_all + c_tree(q_all, dq_all) + g_tree),
    # S^T annihilating the constraint forces.  It is written in the
    # intermediate symbols dq_dep, whose values (in q_all and dq) are given
    # by ``intermediates``.  The Christoffel-form C dq + G must equal its
    # bias: an independent check of both (tests and the gate check it on
    # the C).
    inverse_dynamics_projected: sp.Matrix
    intermediates: tuple             # ((Symbol, Expr), ...) in dependency order


def derive_dynamics(mech: Mechanism, kin: Kinematics) -> Dynamics:
    n_ind = len(mech.q_ind)
    q_all = kin.q_all
    dq_all = sp.symbols([f"d{q}" for q in q_all], real=True)
    dq = tuple(dq_all[:n_ind])
    ddq = tuple(sp.symbols([f"dd{q}" for q in mech.q_ind], real=True))
    std = {(s.link, s.kind): s.symbol for s in standard_parameters(mech)}

    # Tree kinetic and potential energy in all coordinates.
    K_tree = sp.Integer(0)
    P = sp.Integer(0)
    g = mech.gravity
    for ln in mech.links:
        if isinstance(ln, Slider):
            pin = kin.points[ln.pin]
            v = pin.jacobian(q_all) * sp.Matrix(dq_all)
            M = std[(ln.name, "M")]
            K_tree += M * (v.T * v)[0] / 2
            P += g * M * pin[1]
            continue
        prox = kin.points[ln.proximal]
        v_prox = prox.jacobian(q_all) * sp.Matrix(dq_all)
        th = ln.angle
        dth = dq_all[q_all.index(th)]
        e_perp = sp.Matrix([-sp.sin(th), sp.cos(th)])
        M, MX, J = std[(ln.name, "M")], std[(ln.name, "MX")], std[(ln.name, "J")]
        K_tree += M * (v_prox.T * v_prox)[0] / 2 + MX * dth * (v_prox.T * e_perp)[0] + J * dth**2 / 2
        P += g * (M * prox[1] + MX * sp.sin(th))
    H = sp.hessian(K_tree, dq_all)
    H = H.applyfunc(sp.expand)

    S = kin.velocity_map
    D = (S.T * H * S)
    # D must be exactly symmetric so that the generated C is too.
    D = sp.Matrix(n_ind, n_ind, lambda i, j: D[min(i, j), max(i, j)])

    dD = tuple(sp.Matrix(n_ind, n_ind, lambda i, j, k=k: kin.total_derivative(D[min(i, j), max(i, j)], k))
               for k in range(n_ind))
    # Christoffel symbols of the first kind.
    c = tuple(tuple(tuple((dD[i][k, j] + dD[j][k, i] - dD[k][i, j]) / 2 for k in range(n_ind))
                    for j in range(n_ind)) for i in range(n_ind))
    C = sp.Matrix(n_ind, n_ind, lambda k, j: sum(c[i][j][k] * dq[i] for i in range(n_ind)))
    Ddot = sp.Matrix(n_ind, n_ind, lambda i, j: sum(dD[k][i, j] * dq[k] for k in range(n_ind)))
    G = sp.Matrix([kin.total_derivative(P, k) for k in range(n_ind)])
    dqv = sp.Matrix(dq)
    K = (dqv.T * D * dqv)[0] / 2
    tau = D * sp.Matrix(ddq) + C * dqv + G

    # Projected form.  Dependent velocities and accelerations by implicit
    # differentiation of the constraints: phi_q dq_all = 0 and
    # phi_dep ddq_dep = -(phi_ind ddq + gamma), gamma = d(phi_q)/dt dq_all.
    n_all = len(q_all)
    dq_dep_syms = dq_all[n_ind:]
    phi_q = kin.holonomic_constraints.jacobian(q_all)
    gamma = (phi_q * sp.Matrix(dq_all)).jacobian(q_all) * sp.Matrix(dq_all)
    phi_dep_inv = kin.phi_dep.adjugate() / kin.phi_dep.det(method="berkowitz")
    dq_dep_val = kin.dep_jacobian * dqv
    ddq_dep_val = -phi_dep_inv * (kin.phi_ind * sp.Matrix(ddq) + gamma)
    # ddq_dep is substituted, not an intermediate symbol: control laws
    # replace ddq by a reference acceleration and ddq_dep must follow.
    ddq_all = sp.Matrix(list(ddq) + list(ddq_dep_val))
    dH = [H.diff(qk) for qk in q_all]
    c_tree = sp.Matrix([sum((dH[kk][i, j] - dH[i][j, kk] / 2) * dq_all[j] * dq_all[kk]
                            for j in range(n_all) for kk in range(n_all)) for i in range(n_all)])
    g_tree = sp.Matrix([sp.diff(P, qi) for qi in q_all])
    tau_proj = S.T * (H * ddq_all + c_tree + g_tree)
    intermediates = tuple(zip(dq_dep_syms, dq_dep_val))
    return Dynamics(dq, ddq, H, D, dD, c, C, Ddot, G, K, P, tau, tau_proj, intermediates)
