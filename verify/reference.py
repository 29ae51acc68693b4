"""Independent numerical reference for any mechanism described in meta.json.

Nothing here comes from ``derive/``'s symbolic path: the model is rebuilt
from the geometry section of meta.json (:mod:`verify.machine`) and every
quantity is *computed* numerically, for any description:

* positions: a per-dyad construction (circle-circle for RRR, circle-line for
  RRP) picks the branch by the documented mode convention and seeds Newton's
  method on the full loop closure Phi(q_ind, q_dep) = 0;
* velocities: q_dep' = -Phi_dep^-1 Phi_ind q_ind' (the constraint Jacobian,
  assembled from the point Jacobians of the body tree);
* D = sum over bodies of m Jc^T Jc + I w^T w (mass-centre and angular
  velocity Jacobians through the velocity map);
* dD/dq and G = dV/dq by the complex step; C from the Christoffel symbols;
* inverse and forward dynamics, energy, computed torque and sliding mode;
* a standard-parameter regressor from a second form of the kinetic energy
  (per body about its proximal point: m, m c_along, m c_across, J_O).

Complex step.  For analytic f, f'(x) = Im f(x + i h) / h + O(h^2): no
subtraction, so with h = 1e-30 the result is as accurate as f itself.  The
seed (atan2, sqrt, asin) runs on the real part only; Newton's iteration,
which is analytic, then carries the imaginary perturbation.

Conventions (docs/contract.md): q = (q_ind, q_dep) in the meta's order; a
link's point (along, across) is at O + along e(q) + across e(q + pi/2); a
slider's block at origin + s e(direction); matrices are numpy (n, n) arrays
(row i, column j); C[k, j] = sum_i c_ijk dq_i.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .expressions import evaluate, names_in
from .machine import Machine, build

# Complex-step increment; see the module docstring.
CS_STEP = 1e-30
# Newton on the loop closure stops when the largest step is below this
# fraction of the length/angle scale (the seed is already at round-off).
NEWTON_TOL = 1e-15
NEWTON_MAX = 8
# A dyad whose measure (|sin| between the RRR arms, |cos| between the RRP
# link and slider line) is below this is exactly singular for the reference.
SINGULAR_MEASURE = 1e-12


class NotAssembled(ValueError):
    """The loop cannot close at this configuration (a dyad cannot reach)."""


class Singular(ValueError):
    """A dyad is at a singular configuration: the constraint Jacobian is singular."""


@dataclass
class Kinematics:
    """Positions and Jacobians w.r.t. the full coordinate vector at one q.

    points[name] = (position (2,), Jacobian (2, nfull)); bodies[i] holds the
    body's frame: origin O, JO, unit vectors e, n = e rotated +90 deg, the
    mass centre c, Jc, and the angular-rate row w (nfull,).
    """

    q: np.ndarray
    points: dict
    bodies: list


def _rot(theta):
    c, s = np.cos(theta), np.sin(theta)
    return np.array([c, s]), np.array([-s, c])


def kinematics(M: Machine, q: np.ndarray) -> Kinematics:
    """Forward kinematics of the open tree at full coordinates ``q`` (real or complex)."""
    nfull = len(M.names)
    dtype = complex if np.iscomplexobj(q) else float
    pts: dict = {}
    for nm, (x, y) in M.ground.items():
        pts[nm] = (np.array([x, y], dtype=dtype), np.zeros((2, nfull), dtype=dtype))
    frames = []
    for b in M.bodies:
        c = b.coordinate
        w = np.zeros(nfull, dtype=dtype)
        if b.kind == "link":
            O, JO = pts[b.proximal]
            e, n = _rot(q[c])
            w[c] = 1.0

            def at(P, O=O, JO=JO, e=e, n=n, c=c):
                J = JO.copy()
                if P.across:
                    J[:, c] += P.along * n - P.across * e
                    return O + P.along * e + P.across * n, J
                J[:, c] += P.along * n
                return O + P.along * e, J
        else:
            G0, _ = pts[b.proximal]
            e, n = _rot(b.direction + 0 * q[c])
            O = G0 + q[c] * e
            JO = np.zeros((2, nfull), dtype=dtype)
            JO[:, c] = e

            def at(P, O=O, JO=JO):
                return O, JO.copy()
        for P in b.points:
            pts[P.name] = at(P)
        cpos, Jc = at(b.com)
        frames.append(dict(O=O, JO=JO, e=e, n=n, c=cpos, Jc=Jc, w=w))
    return Kinematics(q, pts, frames)


def closure(M: Machine, k: Kinematics):
    """Loop-closure residual Phi (2 nloops,) [m] and its Jacobian (2 nloops, nfull)."""
    if not M.loops:
        return np.zeros(0), np.zeros((0, len(M.names)))
    r = np.concatenate([k.points[a][0] - k.points[b][0] for a, b in M.loops])
    J = np.vstack([k.points[a][1] - k.points[b][1] for a, b in M.loops])
    return r, J


def _arm(M: Machine, point: str):
    P = next(pt for pt in M.bodies[M.owner[point]].points if pt.name == point)
    return math.hypot(P.along, P.across), math.atan2(P.across, P.along)


def _seed(M: Machine, mode: int, q_ind) -> tuple[np.ndarray, list]:
    """Real full coordinates from the per-dyad constructions, and each dyad's
    singularity measure (1 = far from singular, 0 = singular)."""
    q = np.zeros(len(M.names))
    q[:M.nq] = np.real(q_ind)
    solved = set(range(M.nq))
    measures = []
    for si, s in enumerate(M.solvers):
        sign = M.solver_sign(mode, si)
        k = kinematics(M, q)
        ba, bb = (M.bodies[i] for i in s.bodies)
        for b in (ba, bb):
            Jp = k.points[b.proximal][1]
            if any(Jp[0, j] or Jp[1, j] for j in range(len(q)) if j not in solved):
                raise ValueError(f"solver {si} ({s.kind}) runs before the coordinates placing {b.proximal!r} are known")
        A = k.points[ba.proximal][0]
        ra, pa = _arm(M, s.points[0])
        if s.kind == "RRR":
            B = k.points[bb.proximal][0]
            rb, pb = _arm(M, s.points[1])
            d = B - A
            r = math.hypot(d[0], d[1])
            if not (abs(ra - rb) < r < ra + rb):
                raise NotAssembled(f"dyad {si} ({ba.name}, {bb.name}): distance {r:.6g} m between the hinges is "
                                   f"outside ({abs(ra - rb):.6g}, {ra + rb:.6g})")
            u = d / r
            a = (ra * ra - rb * rb + r * r) / (2 * r)
            h = math.sqrt(max(ra * ra - a * a, 0.0))
            P = A + a * u + sign * h * np.array([-u[1], u[0]])
            q[ba.coordinate] = math.atan2(P[1] - A[1], P[0] - A[0]) - pa
            q[bb.coordinate] = math.atan2(P[1] - B[1], P[0] - B[0]) - pb
            va, vb = P - A, P - B
            measures.append(abs(va[0] * vb[1] - va[1] * vb[0]) / (ra * rb))
        else:  # RRP: hinge A, arm ra at angle offset pa, onto the slider's line
            O = np.array(M.ground[bb.proximal])
            u, n = _rot(bb.direction)
            if ra == 0:
                raise Singular(f"dyad {si} ({ba.name}, {bb.name}): the link's pin is at its hinge")
            kk = -float(n @ (A - O)) / ra
            if not abs(kk) < 1:
                raise NotAssembled(f"dyad {si} ({ba.name}, {bb.name}): the link cannot reach the slider's line "
                                   f"(|sin| = {abs(kk):.6g} >= 1)")
            psi = math.asin(kk)
            cands = [bb.direction + ps - pa for ps in (psi, math.pi - psi)]
            # docs/contract.md: mode +1 is the branch with cos(q_link - direction) > 0
            th = max(cands, key=lambda t: sign * math.cos(t - bb.direction))
            q[ba.coordinate] = th
            q[bb.coordinate] = float(u @ (A + ra * np.array([math.cos(th + pa), math.sin(th + pa)]) - O))
            measures.append(abs(math.cos(th + pa - bb.direction)))
        if measures[-1] < SINGULAR_MEASURE:
            raise Singular(f"dyad {si} ({ba.name}, {bb.name}) is singular (measure {measures[-1]:.3e})")
        solved |= {ba.coordinate, bb.coordinate}
    if len(solved) != len(q):
        raise ValueError(f"the solvers leave {sorted(set(M.names) - {M.names[i] for i in solved})} undetermined")
    return q, measures


def _newton(M: Machine, q_full, iterations=NEWTON_MAX, tol=NEWTON_TOL):
    """Newton on Phi(q_ind, q_dep) = 0 over q_dep, q_ind held (may be complex)."""
    nq = M.nq
    q = np.array(q_full)
    for it in range(iterations):
        r, J = closure(M, kinematics(M, q))
        step = np.linalg.solve(J[:, nq:], r)
        q[nq:] -= step
        if np.max(np.abs(step.real), initial=0.0) < tol * (1.0 + M.length_scale):
            break
    return q


def solve(M: Machine, mode: int, q_ind, complex_q=None):
    """Full coordinates (real) and the dyad measures at ``q_ind``; with
    ``complex_q`` (the same q_ind plus an imaginary perturbation) also the
    complex full coordinates continued from the real root."""
    if mode not in M.mode_values:
        raise ValueError(f"mode must be one of {M.mode_values}, got {mode}")
    q0, measures = _seed(M, mode, q_ind)
    q = _newton(M, q0)
    if complex_q is None:
        return q, measures, None
    qc = q.astype(complex)
    qc[:M.nq] = complex_q
    # The real part is converged, so one Newton step gives the imaginary part
    # (the derivative) exactly up to O(h^2) = 1e-60; the real part's own
    # round-off only perturbs it relatively by O(eps).
    return q, measures, _newton(M, qc, iterations=1, tol=0.0)


def velocity_map(M: Machine, k: Kinematics) -> np.ndarray:
    """W (nfull, nq): qdot_full = W qdot_ind, from the constraint Jacobian."""
    nq = M.nq
    _, J = closure(M, k)
    W = np.zeros((len(M.names), nq), dtype=J.dtype if J.size else float)
    W[:nq] = np.eye(nq)
    if J.size:
        W[nq:] = -np.linalg.solve(J[:, nq:], J[:, :nq])
    return W


def _mass_matrix_and_potential(M: Machine, k: Kinematics, W):
    D = 0
    V = 0
    for b, f in zip(M.bodies, k.bodies):
        Jc = f["Jc"] @ W
        w = f["w"] @ W
        D = D + b.mass * (Jc.T @ Jc) + b.inertia * np.outer(w, w)
        V = V - M.gravity * b.mass * (M.gravity_direction @ f["c"])
    return D, V


class Reference:
    """The reference model of the mechanism described by ``meta`` (a parsed
    ``<prefix>_meta.json``).  Parameter vectors are in the meta's order."""

    def __init__(self, meta: dict):
        self.meta = meta
        self.nq = len(meta["q_ind"])
        self.ndep = len(meta["q_dep"])
        self.np = len(meta["parameters"])
        self._machines: dict = {}
        self.angle_dep = None  # filled on first build: which q_dep are angles

    @property
    def mode_values(self) -> tuple:
        """The API's valid modes: +-1, or a bit mask over the dyads."""
        return tuple(int(m) for m in self.meta.get("modes", {"values": [1, -1]})["values"])

    def output(self, p, mode, q, dq, ddq):
        """Position, velocity, acceleration (2,) and Jacobian (2, nq) of the
        output point.  Velocity from the constraint Jacobian; the
        acceleration's J-dot dq term by a complex step of the velocity along
        dq (q + i h dq), so no derivative is written by hand."""
        name = self.meta["output"]["point"]
        M = self.machine(p)
        q, dq, ddq = (np.asarray(x, float) for x in (q, dq, ddq))
        qf, _, qfc = solve(M, int(mode), q, q + 1j * CS_STEP * dq)
        k = kinematics(M, qf)
        x, Jfull = k.points[name]
        J = Jfull @ velocity_map(M, k)
        kc = kinematics(M, qfc)
        vc = kc.points[name][1] @ velocity_map(M, kc) @ dq
        a = J @ ddq + vc.imag / CS_STEP
        return np.real(x), J @ dq, a, J

    def machine(self, p) -> Machine:
        key = tuple(float(x) for x in np.asarray(p, float).ravel())
        M = self._machines.get(key)
        if M is None:
            if len(self._machines) > 64:
                self._machines.clear()
            M = self._machines[key] = build(self.meta, key)
        return M

    def dependent_kinds(self, p) -> list[str]:
        """'angle' or 'displacement' for each q_dep, from the body types."""
        M = self.machine(p)
        by_coord = {b.coordinate: b.kind for b in M.bodies}
        return ["angle" if by_coord[i] == "link" else "displacement" for i in range(M.nq, len(M.names))]

    # ------------------------------------------------------------------ kinematics
    def dependent(self, p, mode, q) -> np.ndarray:
        M = self.machine(p)
        qf, _, _ = solve(M, int(mode), np.asarray(q, float))
        return qf[M.nq:]

    def singularity_measure(self, p, mode, q) -> float:
        """Smallest dyad measure (|sin| between RRR arms, |cos| of RRP link to
        slider line), from the construction (Newton would move it by round-off)."""
        _, m = _seed(self.machine(p), int(mode), np.asarray(q, float))
        return min(m) if m else 1.0

    def assembles(self, p, mode, q) -> bool:
        try:
            _seed(self.machine(p), int(mode), np.asarray(q, float))
            return True
        except (NotAssembled, Singular):
            return False

    def closure_residual(self, p, q, q_dep) -> float:
        """max |Phi| [m] at (q, q_dep)."""
        M = self.machine(p)
        r, _ = closure(M, kinematics(M, np.concatenate([np.asarray(q, float), np.asarray(q_dep, float)])))
        return float(np.max(np.abs(r))) if r.size else 0.0

    # ------------------------------------------------------------------ dynamics
    def state(self, p, mode, q, dq) -> "State":
        return State(self, p, mode, q, dq)

    def mass_matrix(self, p, mode, q):
        return self.state(p, mode, q, np.zeros(self.nq)).D

    def potential(self, p, mode, q):
        return self.state(p, mode, q, np.zeros(self.nq)).V

    def inverse_dynamics(self, p, mode, q, dq, ddq):
        return self.state(p, mode, q, dq).inverse_dynamics(ddq)

    def forward_dynamics(self, p, mode, q, dq, tau):
        return self.state(p, mode, q, dq).forward_dynamics(tau)

    def energy(self, p, mode, q, dq):
        S = self.state(p, mode, q, dq)
        return np.array([S.K, S.V])

    # ------------------------------------------------------------------ standard regressor
    def _std_layout(self):
        """Per body, which of (m, MX, MY, J) it has: a slider only m; a link
        drops MX or MY when its mass-centre coordinate is the literal 0 in
        the meta (structurally zero for every parameter vector, so not a
        parameter the description can vary)."""
        out = []
        for b in self.meta["mechanism"]["bodies"]:
            if b["type"] != "link":
                out.append((True, False, False, False))
                continue
            zero = lambda t: not names_in(t) and evaluate(t, {}) == 0.0  # noqa: E731
            out.append((True, not zero(b["com"]["along"]), not zero(b["com"]["across"]), True))
        return out

    def standard_parameters(self, p) -> np.ndarray:
        """phi: per body (m, m c_along, m c_across, I + m |c|^2), the entries
        of :meth:`_std_layout` only."""
        out = []
        for b, keep in zip(self.machine(p).bodies, self._std_layout()):
            a, c = b.com.along, b.com.across
            vals = (b.mass, b.mass * a, b.mass * c, b.inertia + b.mass * (a * a + c * c))
            out += [v for v, k in zip(vals, keep) if k]
        return np.array(out)

    def standard_parameter_names(self) -> list[str]:
        out = []
        for b, keep in zip(self.meta["mechanism"]["bodies"], self._std_layout()):
            out += [f"{b['name']}.{x}" for x, k in zip(("m", "MX", "MY", "J"), keep) if k]
        return out

    def standard_regressor(self, p, mode, q, dq, ddq) -> np.ndarray:
        """Y_std (nq, nphi) with tau = Y_std phi (geometry and g from p).

        Built from the kinetic energy about each body's proximal point,
        T = 1/2 m |v_O|^2 + w v_O . (MX n - MY e) + 1/2 J_O w^2, which is
        linear in phi: each column is the inverse dynamics of the pieces
        multiplying one standard parameter, with dD/dq and G by complex step.
        """
        M = self.machine(p)
        nq = self.nq
        q = np.asarray(q, float)
        A, b = self._std_pieces(M, mode, q)
        dA = np.empty((nq,) + A.shape)
        db = np.empty((nq, b.size))
        for kk in range(nq):
            qc = q.astype(complex)
            qc[kk] += 1j * CS_STEP
            Ac, bc = self._std_pieces(M, mode, q, qc)
            dA[kk] = Ac.imag / CS_STEP
            db[kk] = bc.imag / CS_STEP
        dq, ddq = np.asarray(dq, float), np.asarray(ddq, float)
        Y = np.empty((nq, b.size))
        for col in range(b.size):
            C = coriolis_from_derivatives(dA[:, col], dq)
            Y[:, col] = A[col] @ ddq + C @ dq + db[:, col]
        return Y

    def _std_pieces(self, M, mode, q, qc=None):
        qf, _, qfc = solve(M, int(mode), q, qc)
        k = kinematics(M, qf if qc is None else qfc)
        W = velocity_map(M, k)
        A, b = [], []
        g, gd = M.gravity, M.gravity_direction
        for body, f, keep in zip(M.bodies, k.bodies, self._std_layout()):
            JO = f["JO"] @ W
            pieces = [(JO.T @ JO, -g * (gd @ f["O"]))]
            if body.kind == "link":
                w = f["w"] @ W
                # MX multiplies w v_O . n (and the height of e), MY minus w v_O . e (and the height of n)
                for velocity_dir, sign, height_dir in ((f["n"], 1.0, f["e"]), (f["e"], -1.0, f["n"])):
                    x = np.outer(JO.T @ velocity_dir, w)
                    pieces.append((sign * (x + x.T), -g * (gd @ height_dir)))
                pieces.append((np.outer(w, w), 0.0 * pieces[0][1]))  # J_O does not enter the potential
            for (a_k, b_k), k_on in zip(pieces, keep):
                if k_on:
                    A.append(a_k)
                    b.append(b_k)
        return np.array(A), np.array(b)


# Scaled singular values of a regressor: dependent columns sit at round-off
# (<~1e-13 after column scaling), genuine directions of the mechanisms here
# at >= 1e-4; 1e-8 splits the two.
RANK_GAP = 1e-8


def christoffel(dD):
    """c[i, j, k] = 1/2 (dD_kj/dq_i + dD_ki/dq_j - dD_ij/dq_k), dD[k] = dD/dq_k."""
    dD = np.asarray(dD)
    return 0.5 * (np.einsum("ikj->ijk", dD) + np.einsum("jki->ijk", dD) - np.einsum("kij->ijk", dD))


def coriolis_from_derivatives(dD, v):
    """C[k, j] = sum_i c_ijk v_i."""
    return np.einsum("ijk,i->kj", christoffel(dD), np.asarray(v, float))


class State:
    """Everything the reference knows at one (p, mode, q, dq).

    Attributes: q_dep, measure (smallest dyad measure), D, V, dD (nq, nq, nq)
    with dD[k] = dD/dq_k, G, C, Ddot, K, and the normwise scales D_scale,
    dD_scale, G_scale, V_scale that error bounds are relative to.
    """

    def __init__(self, ref: Reference, p, mode, q, dq):
        self.ref = ref
        self.p, self.mode = np.asarray(p, float), int(mode)
        self.q, self.dq = np.asarray(q, float), np.asarray(dq, float)
        M = self.M = ref.machine(self.p)
        nq = ref.nq
        qf, meas, _ = solve(M, self.mode, self.q)
        self.q_dep = qf[nq:]
        self.measure = min(meas) if meas else 1.0
        k = kinematics(M, qf)
        W = velocity_map(M, k)
        D, V = _mass_matrix_and_potential(M, k, W)
        self.D = np.asarray(D, float).reshape(nq, nq)
        self.V = float(V)
        self.dD = np.empty((nq, nq, nq))
        self.G = np.empty(nq)
        for kk in range(nq):
            qc = self.q.astype(complex)
            qc[kk] += 1j * CS_STEP
            _, _, qfc = solve(M, self.mode, self.q, qc)
            kc = kinematics(M, qfc)
            Dc, Vc = _mass_matrix_and_potential(M, kc, velocity_map(M, kc))
            self.dD[kk] = np.asarray(Dc).reshape(nq, nq).imag / CS_STEP
            self.G[kk] = complex(Vc).imag / CS_STEP
        self.C = coriolis_from_derivatives(self.dD, self.dq)
        self.Ddot = np.einsum("kij,k->ij", self.dD, self.dq)
        self.K = 0.5 * float(self.dq @ self.D @ self.dq)
        # Scales for normwise error bounds: sums of magnitudes of the terms
        # adding up to each output (round-off is relative to those, not to a
        # possibly cancelling sum).
        msum = sum(abs(b.mass) for b in M.bodies)
        self.D_scale = float(np.max(np.abs(self.D)))
        self.dD_scale = max(float(np.max(np.abs(self.dD))), 1e-6 * self.D_scale)
        gabs = abs(M.gravity)
        self.G_scale = gabs * sum(abs(b.mass) * float(np.sum(np.abs(M.gravity_direction @ (f["Jc"] @ W))))
                                  for b, f in zip(M.bodies, k.bodies))
        self.V_scale = gabs * msum * M.length_scale
        self.G_scale = max(self.G_scale, 1e-6 * self.V_scale)

    def coriolis(self, v):
        return coriolis_from_derivatives(self.dD, v)

    def inverse_dynamics(self, ddq):
        return self.D @ np.asarray(ddq, float) + self.C @ self.dq + self.G

    def forward_dynamics(self, tau):
        return np.linalg.solve(self.D, np.asarray(tau, float) - self.C @ self.dq - self.G)

    def computed_torque(self, Kp, Kv, q_des, dq_des, ddq_des):
        e = self.q - np.asarray(q_des, float)
        de = self.dq - np.asarray(dq_des, float)
        return self.D @ (np.asarray(ddq_des, float) - Kv * de - Kp * e) + self.C @ self.dq + self.G

    def sliding_mode(self, P, Ks, phi, q_des, dq_des, ddq_des):
        e = self.q - np.asarray(q_des, float)
        de = self.dq - np.asarray(dq_des, float)
        v = np.asarray(dq_des, float) - P * e
        dv = np.asarray(ddq_des, float) - P * de
        s = de + P * e
        sw = np.sign(s) if phi == 0 else np.clip(s / phi, -1.0, 1.0)
        return self.D @ dv + self.C @ v + self.G - Ks * sw
