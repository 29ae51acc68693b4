"""The same five-bar in MuJoCo, for the baseline rows of the benchmark.

MJCF: two open chains from the ground, link 1 -> link 3 on a hinge at O1 =
(0, 0) and link 2 -> link 4 on a hinge at O2 = (L5, 0), all hinge axes along
z, gravity along -y; a ``connect`` equality closes the loop by making the
distal ends of links 3 and 4 (P3) coincide; motors with unit gear drive
joints 1 and 2.  Each body's inertial frame is at its mass centre (Lc_i along
the link) with the Table 1 mass and the inertia about the mass centre as the
z diagonal entry (the x and y entries are set equal to it: they never act in
planar motion and must only satisfy MuJoCo's triangle inequality).

MuJoCo's joints 3 and 4 are relative (link 3 relative to link 1, link 4 to
link 2); ours are absolute.  :func:`mj_state` maps a consistent state of ours
(q, dq, ddq; q34 from ``fivebar_dependent_angles``) to qpos, qvel, qacc, and
:func:`reduced_torque` projects MuJoCo's generalized forces onto the
independent joints with the constraint's null-space basis W (tau = W^T f).
The constraint force drops out of that projection exactly, so mj_inverse and
fivebar_inverse_dynamics compute the same quantity.  mj_forward solves the
closed loop with a *soft* constraint, so its qacc matches ours only up to the
constraint regularisation; :func:`agreement` measures by how much.
"""

from __future__ import annotations

import math

import numpy as np

JOINTS = ("j1", "j3", "j2", "j4")

# Constraint and solver settings that make the loop closure as stiff as
# MuJoCo allows: impedance 0.9999 (the largest solimp admits) over the whole
# width, a time constant of two time steps (the refsafe floor), Newton solver
# to a tight tolerance.
SOLREF = "0.0002 1"
SOLIMP = "0.9999 0.9999 0.001 0.5 2"
SOLVER_OPTIONS = ('solver="Newton" iterations="100" tolerance="1e-14" ls_iterations="50" cone="pyramidal"')

# The two ways the benchmark builds the model.  "stiff": the settings above
# (what the agreement check needs).  "defaults": the same bodies, joints,
# equality and motors with every solver and constraint attribute left to
# MuJoCo's defaults (timestep 0.002 unless the caller sets one, Euler,
# tolerance 1e-8, solref "0.02 1", solimp "0.9 0.95 0.001 0.5 2", contacts
# not disabled by a flag: the geoms have contype = conaffinity = 0, so there
# are none) - the model as a user writes it.
SETTINGS = ("stiff", "defaults")


def mjcf(p, timestep: float | None = 1e-4, integrator: str | None = "RK4", settings: str = "stiff") -> str:
    """MJCF text of the five-bar with parameters ``p`` (18,) in our order.

    ``settings``: one of :data:`SETTINGS`.  ``timestep``/``integrator`` None
    leave MuJoCo's default (0.002 s, Euler).
    """
    if settings not in SETTINGS:
        raise ValueError(f"settings must be one of {SETTINGS}, got {settings!r}")
    L1, L2, L3, L4, L5, c1, c2, c3, c4, m1, m2, m3, m4, I1, I2, I3, I4, g = (float(x) for x in p)

    def body(name, pos, joint, length, lc, m, inertia, child=""):
        return (f'<body name="{name}" pos="{pos} 0 0">'
                f'<joint name="{joint}" type="hinge" axis="0 0 1" damping="0" armature="0"/>'
                f'<inertial pos="{lc!r} 0 0" mass="{m!r}" diaginertia="{inertia!r} {inertia!r} {inertia!r}"/>'
                f'<geom type="capsule" fromto="0 0 0 {length!r} 0 0" size="0.005" contype="0" conaffinity="0"'
                f' mass="0"/>'
                f'{child}</body>')

    tip3 = f'<site name="p3_on_3" pos="{L3!r} 0 0"/>'
    tip4 = f'<site name="p3_on_4" pos="{L4!r} 0 0"/>'
    link3 = body("link3", repr(L1), "j3", L3, c3, m3, I3, tip3)
    link4 = body("link4", repr(L2), "j4", L4, c4, m4, I4, tip4)
    link1 = body("link1", "0", "j1", L1, c1, m1, I1, link3)
    link2 = body("link2", repr(L5), "j2", L2, c2, m2, I2, link4)
    opt = [f'gravity="0 {-g!r} 0"']
    if timestep is not None:
        opt.append(f'timestep="{timestep!r}"')
    if integrator is not None:
        opt.append(f'integrator="{integrator}"')
    if settings == "stiff":
        opt.append(SOLVER_OPTIONS)
        flags = '<flag contact="disable" frictionloss="disable"/>'
        soft = f' solref="{SOLREF}" solimp="{SOLIMP}"'
    else:
        flags, soft = "", ""
    return f"""<mujoco model="fivebar">
  <compiler angle="radian" inertiafromgeom="false"/>
  <option {" ".join(opt)}>{flags}</option>
  <worldbody>{link1}{link2}</worldbody>
  <equality>
    <connect site1="p3_on_3" site2="p3_on_4"{soft}/>
  </equality>
  <actuator>
    <motor name="m1" joint="j1" gear="1" ctrllimited="false"/>
    <motor name="m2" joint="j2" gear="1" ctrllimited="false"/>
  </actuator>
</mujoco>
"""


class MjFiveBar:
    """A compiled MuJoCo model plus the index maps to our coordinates."""

    def __init__(self, p, timestep: float | None = 1e-4, integrator: str | None = "RK4", settings: str = "stiff"):
        import mujoco

        self.mujoco = mujoco
        self.p = np.asarray(p, float)
        self.settings = settings
        self.model = mujoco.MjModel.from_xml_string(mjcf(p, timestep, integrator, settings))
        self.data = mujoco.MjData(self.model)
        self.qadr = np.array([self.model.joint(j).qposadr[0] for j in JOINTS])  # j1 j3 j2 j4
        self.vadr = np.array([self.model.joint(j).dofadr[0] for j in JOINTS])

    def velocity_map(self, q, q34):
        """W (4, 2): d(mujoco qvel in order j1 j3 j2 j4)/d(dq1, dq2), and the
        absolute dependent-joint Jacobian Jdep (2, 2)."""
        A, B = _loop_jacobians(self.p, q, q34)
        Jdep = -np.linalg.solve(A, B)
        W = np.array([[1.0, 0.0],
                      [Jdep[0, 0] - 1.0, Jdep[0, 1]],
                      [0.0, 1.0],
                      [Jdep[1, 0], Jdep[1, 1] - 1.0]])
        return W, Jdep

    def set_state(self, q, q34, dq, ddq=None):
        """Write qpos, qvel (and qacc) of a consistent state of ours into data."""
        L = self.p
        W, Jdep = self.velocity_map(q, q34)
        dq34 = Jdep @ dq
        d = self.data
        d.qpos[self.qadr] = [q[0], q34[0] - q[0], q[1], q34[1] - q[1]]
        d.qvel[self.vadr] = [dq[0], dq34[0] - dq[0], dq[1], dq34[1] - dq[1]]
        if ddq is not None:
            ddq34 = dependent_accelerations(L, q, q34, dq, dq34, ddq)
            d.qacc[self.vadr] = [ddq[0], ddq34[0] - ddq[0], ddq[1], ddq34[1] - ddq[1]]
        return W

    def forward(self, q, q34, dq, tau):
        """qacc of joints 1 and 2 from mj_forward with motor torques tau."""
        self.set_state(q, q34, dq)
        self.data.ctrl[:] = tau
        self.mujoco.mj_forward(self.model, self.data)
        return self.data.qacc[self.vadr[[0, 2]]].copy()

    def inverse(self, q, q34, dq, ddq):
        """tau on joints 1 and 2 from mj_inverse, projected with W^T."""
        W = self.set_state(q, q34, dq, ddq)
        self.mujoco.mj_inverse(self.model, self.data)
        return W.T @ self.data.qfrc_inverse[self.vadr]


def _loop_jacobians(p, q, q34):
    """A = dPhi/d(q3, q4), B = dPhi/d(q1, q2) of the loop closure
    Phi = L1 e(q1) + L3 e(q3) - O2 - L2 e(q2) - L4 e(q4), absolute angles."""
    L1, L2, L3, L4 = p[0], p[1], p[2], p[3]
    s1, c1, s2, c2 = math.sin(q[0]), math.cos(q[0]), math.sin(q[1]), math.cos(q[1])
    s3, c3, s4, c4 = math.sin(q34[0]), math.cos(q34[0]), math.sin(q34[1]), math.cos(q34[1])
    A = np.array([[-L3 * s3, L4 * s4], [L3 * c3, -L4 * c4]])
    B = np.array([[-L1 * s1, L2 * s2], [L1 * c1, -L2 * c2]])
    return A, B


def dependent_accelerations(p, q, q34, dq, dq34, ddq):
    """(ddq3, ddq4) from the second time derivative of the loop closure."""
    A, B = _loop_jacobians(p, q, q34)
    L1, L2, L3, L4 = p[0], p[1], p[2], p[3]
    a = (q[0], q[1], q34[0], q34[1])
    v = (dq[0], dq[1], dq34[0], dq34[1])
    sgn_len = (L1, -L2, L3, -L4)
    # centripetal part: d/dt of (dPhi/dq) qdot = -sum_k s_k L_k e(q_k) v_k^2
    cx = -sum(sl * math.cos(ak) * vk ** 2 for sl, ak, vk in zip(sgn_len, a, v))
    cy = -sum(sl * math.sin(ak) * vk ** 2 for sl, ak, vk in zip(sgn_len, a, v))
    return np.linalg.solve(A, -(B @ np.asarray(ddq, float)) - np.array([cx, cy]))


def agreement(mj: MjFiveBar, lib, p, states) -> dict:
    """Largest relative difference between MuJoCo and our library over states.

    ``states``: iterable of (q, q34, dq, ddq, tau).  For inverse dynamics the
    comparison is exact up to round-off (the constraint force drops out of
    W^T qfrc_inverse); for forward dynamics it is limited by the constraint's
    softness.  Relative to max(|ours|, 1).
    """
    inv, fwd = [], []
    for q, q34, dq, ddq, tau in states:
        t_ours = lib.inverse_dynamics(p, 1, q, dq, ddq)
        t_mj = mj.inverse(q, q34, dq, ddq)
        inv.append(float(np.max(np.abs(t_mj - t_ours)) / max(np.max(np.abs(t_ours)), 1e-3)))
        a_ours = lib.forward_dynamics(p, 1, q, dq, tau)
        a_mj = mj.forward(q, q34, dq, tau)
        fwd.append(float(np.max(np.abs(a_mj - a_ours)) / max(np.max(np.abs(a_ours)), 1.0)))
    m = mj.model
    return {"inverse_max_rel": max(inv), "forward_max_rel": max(fwd), "n": len(inv), "settings": mj.settings,
            "solref": " ".join(f"{x:g}" for x in m.eq_solref[0]), "solimp": " ".join(f"{x:g}" for x in m.eq_solimp[0]),
            "tolerance": float(m.opt.tolerance), "timestep": float(m.opt.timestep)}
