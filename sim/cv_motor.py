"""The CV motor: an induction motor with a flywheel on the CV joint.

A scenario's optional table

    [cv_motor]
    joint = "q1"          # a name of the meta's q_ind: the CV joint; the others are servos
    J = 0.05              # kg m^2, flywheel inertia about the joint's axis (>= 0)
    k = 20.0              # N m s/rad, slope of the linear slip law (> 0)
    omega_sync = 1.6      # rad/s, synchronous speed
    tau_breakdown = 0.0   # N m, clip of the motor torque (0: none)
    phase_lock = true     # the servo's reference follows the CV angle (default true)

drives the CV joint with ``tau = clip(k (omega_sync - dq_cv))`` instead of
the controller (sim/csrc/hmsim.h, ``hmsim_cv_motor``).

Where the flywheel goes.  The flywheel is a disc keyed to the CV link at
its ground pivot O and turning with it, so its kinetic energy is
``J dq_cv^2 / 2`` whatever the rest of the chain does: it adds ``J e e^T``
to the mass matrix (e the CV joint's unit vector) and nothing to C or G.
The CV link's own kinetic energy is ``(I_c + m |OC|^2) dq_cv^2 / 2`` (its
mass centre C is fixed on the link); adding J to its inertia about the
mass centre I_c adds exactly ``J dq_cv^2 / 2``, so the flywheel *is* the
parameter change ``I_c -> I_c + J`` of that link.  This needs a link whose
``coordinate`` is the CV joint and whose ``proximal`` point is a ground
point, with a bare parameter name as its ``inertia`` (the meta's
``mechanism.bodies``); for the five-bar with q1 as CV joint that is ``I1``.
``tests/sim/test_cv_motor.py`` checks the claim with the library's mass matrix.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from hmgen.runtime.cloop import HmsimCvMotor, cv_struct  # noqa: F401  (the loop's struct, named here too)
from hmgen.runtime.errors import InvalidScenarioError
from hmgen.runtime.textfile import finite_number

KEYS = ("joint", "J", "k", "omega_sync", "tau_breakdown", "phase_lock")


@dataclass(frozen=True)
class CvMotor:
    """[cv_motor], validated against the mechanism's meta."""

    joint: str             # name in q_ind
    index: int             # its index in q
    J: float               # kg m^2
    k: float               # N m s/rad
    omega_sync: float      # rad/s
    tau_breakdown: float   # N m, 0 = unlimited
    phase_lock: bool
    inertia_param: str     # the plant parameter the flywheel adds to
    inertia_index: int     # its index in p[]


def flywheel_parameter(meta: dict, joint: str, key: str = "cv_motor.joint") -> tuple[str, int]:
    """``(name, index)`` of the parameter a flywheel on ``joint`` adds to (see the module docstring).

    Raises InvalidScenarioError naming ``key`` when ``joint`` is not the
    angle of a link hinged to the ground, or that link's inertia is not a
    single parameter.
    """
    mech = meta.get("mechanism") or {}
    ground = {g["name"] for g in mech.get("ground", ())}
    params = {p["name"]: p for p in meta.get("parameters", ())}
    for body in mech.get("bodies", ()):
        if body.get("coordinate") != joint:
            continue
        if body.get("type") != "link" or body.get("proximal") not in ground:
            raise InvalidScenarioError(
                f"{key}: {joint!r} is the coordinate of {body.get('name')!r}, which is not a link hinged to the "
                "ground, so a flywheel on it is not a pure added inertia about a fixed axis")
        expr = str(body.get("inertia", ""))
        if not re.fullmatch(r"[A-Za-z_]\w*", expr) or expr not in params:
            raise InvalidScenarioError(f"{key}: the inertia of {body.get('name')!r} is {expr!r}, not one "
                                       "parameter the flywheel could add to")
        return expr, int(params[expr]["index"])
    raise InvalidScenarioError(f"{key}: no body of {meta.get('prefix')!r} has the coordinate {joint!r}")


def _number(tab: dict, key: str, default=None) -> float:
    return finite_number(tab, key, f"cv_motor.{key}", InvalidScenarioError, default)


def parse_cv_motor(doc: dict, meta: dict, q_names, trajectory) -> CvMotor | None:
    """The scenario's ``[cv_motor]`` (None when absent); every broken rule names its key."""
    tab = doc.get("cv_motor")
    if tab is None:
        return None
    if not isinstance(tab, dict):
        raise InvalidScenarioError(f"cv_motor: wrong type: must be a table, got {type(tab).__name__}")
    for k in tab:
        if k not in KEYS:
            raise InvalidScenarioError(f"cv_motor.{k}: unknown key (expected one of {', '.join(KEYS)})")
    joint = tab.get("joint")
    if not isinstance(joint, str) or joint not in q_names:
        raise InvalidScenarioError(f"cv_motor.joint: unknown joint {joint!r} (expected one of "
                                   f"{', '.join(q_names)}, the independent coordinates)")
    if len(q_names) < 2:
        raise InvalidScenarioError("cv_motor.joint: the mechanism has one independent joint, so none is left "
                                   "for the servo")
    index = list(q_names).index(joint)
    J = _number(tab, "J")
    if J < 0:
        raise InvalidScenarioError(f"cv_motor.J: must be >= 0 kg m^2, got {J}")
    k = _number(tab, "k")
    if k <= 0:
        raise InvalidScenarioError(f"cv_motor.k: must be > 0 N m s/rad, got {k}")
    omega = _number(tab, "omega_sync")
    tb = _number(tab, "tau_breakdown", 0.0)
    if tb < 0:
        raise InvalidScenarioError(f"cv_motor.tau_breakdown: must be >= 0 N m (0: none), got {tb}")
    lock = tab.get("phase_lock", True)
    if not isinstance(lock, bool):
        raise InvalidScenarioError(f"cv_motor.phase_lock: must be true or false, got {lock!r}")
    if lock and (trajectory.rate[index] == 0.0 or trajectory.amplitude[index]):
        raise InvalidScenarioError(f"cv_motor.phase_lock: needs trajectory.{joint} to be offset + rate t with "
                                   "rate != 0 and no sine terms (the phase time is (q - offset) / rate)")
    name, pidx = flywheel_parameter(meta, joint)
    return CvMotor(joint, index, J, k, omega, tb, lock, name, pidx)
