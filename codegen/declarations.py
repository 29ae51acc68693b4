"""The one list of functions the C library exports, and their CasADi bodies.

Each :class:`Exported` entry records the public C signature (argument names,
types, lengths and roles - which drive the input checks in the thin C
layer) and the CasADi function that computes its outputs.  Every CasADi
function also returns a ``guard`` vector - the loop-closure margin(s) and the
singularity measure at the evaluated configuration - so the C layer can
refuse a configuration before it writes any output.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import sympy as sp

from hmgen.derive.inverse_kinematics import inverse_kinematics
from hmgen.derive.model import DerivedModel

from .dimensions import dimensions
from .rk4_stages import Stages
from .sympy_to_casadi import Converter


@dataclass(frozen=True)
class Arg:
    name: str
    role: str        # params | mode | state | gain | phi | out
    length: int      # 0 for scalars
    doc: str
    size: str = ""   # the length as the header spells it, in dimension macros
    shape: tuple = ()  # (rows, cols) of a matrix argument, column-major

    @property
    def ctype(self) -> str:
        if self.role == "mode":
            return "int"
        if self.role == "phi":
            return "double"
        return "double *" if self.role == "out" else "const double *"


@dataclass(frozen=True)
class Exported:
    """One public C function.

    ``casadi_inputs`` names, in order, the C arguments (or ``sigma``, the mode
    as a double) passed to the CasADi function; its outputs are
    ``outputs`` followed by the guard (and, for forward dynamics, the
    inertia guard; for sliding mode, the surface s).
    """

    name: str
    doc: str
    args: tuple
    casadi: ca.Function | None
    casadi_inputs: tuple
    kind: str = "model"  # model | forward_dynamics | sliding_mode | base_parameters | inverse_kinematics | control_step
    needs_configuration: bool = True
    # emitted as a loop over the forward-dynamics bodies instead of ``casadi`` unrolled (codegen/rk4_stages.py)
    stages: Stages | None = None
    # control_step: the law whose sampled torque the step holds
    law: str | None = None

    @property
    def outputs(self) -> tuple:
        return tuple(a for a in self.args if a.role == "out")

    @property
    def has_inertia_guard(self) -> bool:
        """Whether the body returns the inertia guard (a forward-dynamics
        evaluation, which the C refuses at a singular D)."""
        return self.kind in ("forward_dynamics", "control_step")


def _function(name, inputs, outputs, in_names, out_names) -> ca.Function:
    # SX graphs built from SymPy trees repeat subexpressions that SymPy did
    # not share (e.g. the same product formed in two derivatives); CasADi's
    # common-subexpression elimination removes ~30% of the instructions.
    return ca.Function(name, inputs, ca.cse(list(outputs)), in_names, out_names)


def _solve_spd(D, rhs):
    """ddq = D^-1 rhs and the inertia guard [diag(D)..., det(D) / prod(diag(D))].

    The guard's last entry is a Hadamard ratio (1 for a diagonal D, -> 0 as D
    loses rank); the C layer refuses D unless every diagonal entry is > 0
    and the ratio exceeds INERTIA_TOL.  Explicit adjugates for n <= 2 keep the
    generated code short; larger systems use CasADi's symbolic solve."""
    n = D.shape[0]
    diag = [D[i, i] for i in range(n)]
    if n == 1:
        det = D[0, 0]
        ddq = rhs / D[0, 0]
    elif n == 2:
        det = D[0, 0] * D[1, 1] - D[0, 1] * D[1, 0]
        ddq = ca.vertcat(D[1, 1] * rhs[0] - D[0, 1] * rhs[1], D[0, 0] * rhs[1] - D[1, 0] * rhs[0]) / det
    else:
        det = ca.det(D)
        ddq = ca.solve(D, rhs)
    prod = diag[0]
    for d in diag[1:]:
        prod = prod * d
    return ddq, ca.vertcat(*diag, det / prod)


def _declare(model: DerivedModel):
    mech = model.mechanism
    n = len(mech.q_ind)
    np_ = len(mech.parameters)
    p = ca.SX.sym("p", np_)
    # One sign per independent assembly mode (1, or one per dyad).
    sigma = ca.SX.sym("sigma", len(mech.mode_symbols))
    sx_in = {
        "p": p, "sigma": sigma,
        "q": ca.SX.sym("q", n), "dq": ca.SX.sym("dq", n), "ddq": ca.SX.sym("ddq", n),
        "tau": ca.SX.sym("tau", n), "Kp": ca.SX.sym("Kp", n), "Kv": ca.SX.sym("Kv", n),
        "P": ca.SX.sym("P", n), "q_des": ca.SX.sym("q_des", n), "dq_des": ca.SX.sym("dq_des", n),
        "ddq_des": ca.SX.sym("ddq_des", n), "F": ca.SX.sym("F", 2),
        "v": ca.SX.sym("v", n), "dv": ca.SX.sym("dv", n), "KD": ca.SX.sym("KD", n),
        "theta_hat": ca.SX.sym("theta_hat", len(model.base.retained)),
        "Gamma": ca.SX.sym("Gamma", len(model.base.retained)),
    }
    return p, sigma, sx_in


# Per kind of independent coordinate: the unit of the coordinate, its rate,
# its acceleration, the generalized force on it and a damping gain on it.
_UNITS = {"angle": {"pos": "rad", "vel": "rad/s", "acc": "rad/s^2", "force": "N m", "damping": "N m s"},
          "displacement": {"pos": "m", "vel": "m/s", "acc": "m/s^2", "force": "N", "damping": "N s/m"}}


def coordinate_units(model) -> dict:
    """quantity -> "[unit]" for the independent coordinates, from their kinds:
    one unit when all are alike, else one per coordinate (``[q1: rad, x: m]``)."""
    coords = [c for c in dimensions(model).coordinates if c.independent]
    out = {}
    for quantity in _UNITS["angle"]:
        units = [_UNITS[c.kind][quantity] for c in coords]
        out[quantity] = (f"[{units[0]}]" if len(set(units)) == 1
                         else "[" + ", ".join(f"{c.name}: {u}" for c, u in zip(coords, units)) + "]")
    out["generalized"] = "torques" if all(c.kind == "angle" for c in coords) else \
        "forces" if all(c.kind == "displacement" for c in coords) else "torques and forces"
    return out



def build(model: DerivedModel, prefix: str) -> tuple[Exported, ...]:
    mech = model.mechanism
    kin, dyn, base, ctl = model.kinematics, model.dynamics, model.base, model.control
    n = len(mech.q_ind)
    nth = len(base.retained)
    np_ = len(mech.parameters)
    p, sigma, X = _declare(model)
    U = coordinate_units(model)

    def converter() -> Converter:
        cv = Converter({s: p[i] for i, s in enumerate(mech.parameter_symbols)})
        for j, m in enumerate(mech.mode_symbols):
            cv.bind(m, sigma[j])
        for i, s in enumerate(mech.q_ind):
            cv.bind(s, X["q"][i])
        for i, s in enumerate(dyn.dq):
            cv.bind(s, X["dq"][i])
        for i, s in enumerate(dyn.ddq):
            cv.bind(s, X["ddq"][i])
        for std_sym, val in model.standard_values.items():
            cv.bind(std_sym, cv(val))
        qdep = cv(kin.q_dep_solution)
        for i, s in enumerate(mech.q_dep):
            cv.bind(s, qdep[i])
            # cos/sin of a dependent angle come from the closed form's
            # own components, not from cos(atan2(...)).
            if s in kin.q_dep_trig:  # angles only, not slider displacements
                c, sn = kin.q_dep_trig[s]
                cv.bind(sp.cos(s), cv(c))
                cv.bind(sp.sin(s), cv(sn))
        for sym, val in dyn.intermediates:
            cv.bind(sym, cv(val))
        groups = ((ctl.q_des, "q_des"), (ctl.dq_des, "dq_des"), (ctl.ddq_des, "ddq_des"),
                  (ctl.Kp, "Kp"), (ctl.Kv, "Kv"), (ctl.slope, "P"))
        for syms, key in groups:
            for i, s in enumerate(syms):
                cv.bind(s, X[key][i])
        return cv

    cv = converter()
    guard = ca.vertcat(*[cv(mg) for mg in kin.closure_margins], cv(kin.singularity_measure))

    def fn(name, ins, outs):
        return _function(f"{prefix}_cg_{name}", [X[k] for k in ins], [*outs, guard],
                           list(ins), [f"o{i}" for i in range(len(outs))] + ["guard"])

    P = prefix.upper()
    ndep = len(mech.q_dep)
    dep_names = ", ".join(str(q) for q in mech.q_dep)
    dims = {"NQ": n, "NDEP": ndep, "NP": np_, "NTHETA": nth}

    def sized(*names):
        """(length, C size expression) of a product of dimensions; a number
        stands for itself."""
        length = 1
        for d in names:
            length *= dims[d] if isinstance(d, str) else d
        return length, " * ".join(f"{P}_{d}" if isinstance(d, str) else str(d) for d in names)

    def arg(name, role, dim_names, doc):
        length, size = sized(*dim_names)
        # (rows, cols) of a matrix: the first dimension, then the product of the rest
        shape = (sized(dim_names[0])[0], sized(*dim_names[1:])[0]) if len(dim_names) >= 2 else ()
        return Arg(name, role, length, doc, size, shape)

    def out(name, dim_names, doc):
        return arg(name, "out", dim_names, doc)

    P_ = arg("p", "params", ("NP",), f"parameters, see {P}_P_* for the order")
    PH = arg("p_hat", "params", ("NP",), "the controller's estimate of the parameters")
    MODE = Arg("mode", "mode", 0, "assembly mode, +1 or -1" if len(mech.mode_symbols) == 1
               else f"assembly modes, a bit mask: bit j set puts dyad j on its -1 branch (see {P}_MODE)")
    Q = arg("q", "state", ("NQ",), f"independent coordinates {U['pos']}")
    DQ = arg("dq", "state", ("NQ",), f"independent velocities {U['vel']}")
    DDQ = arg("ddq", "state", ("NQ",), f"independent accelerations {U['acc']}")

    D = cv(dyn.mass_matrix)
    Cm = cv(dyn.coriolis_matrix)
    G = cv(dyn.gravity_vector)
    # Torques from the projected form (cheaper; equal to D ddq + C dq + G,
    # which the gate checks against the Christoffel C and G exported here).
    tau_id = cv(dyn.inverse_dynamics_projected)
    # Forward dynamics: solve D ddq = tau - bias with the adjugate; the
    # determinant is returned so the C layer can refuse a degenerate D.
    bias = ca.substitute(tau_id, X["ddq"], ca.DM.zeros(n))
    rhs = X["tau"] - bias
    ddq, inertia_guard = _solve_spd(D, rhs)
    theta_p = Converter({s: p[i] for i, s in enumerate(mech.parameter_symbols)})(
        model.physical(base.theta_std))

    ex = [
        Exported(f"{prefix}_dependent_angles", f"dependent coordinates ({dep_names}), closed form",
                 (P_, MODE, Q, out("q_dep", ("NDEP",), "dependent coordinates " + ", ".join(
                     f"{c.name} [{c.unit}]" for c in dimensions(model).coordinates if not c.independent))),
                 fn("dependent_angles", ("p", "sigma", "q"), [cv(kin.q_dep_solution)]), ("p", "sigma", "q")),
        Exported(f"{prefix}_mass_matrix", "reduced inertia matrix D(q) [kg m^2], column-major",
                 (P_, MODE, Q, out("D", ("NQ", "NQ"), "D, column-major")),
                 fn("mass_matrix", ("p", "sigma", "q"), [D]), ("p", "sigma", "q")),
        Exported(f"{prefix}_coriolis_matrix", "Coriolis matrix C(q, dq) in Christoffel form, column-major",
                 (P_, MODE, Q, DQ, out("C", ("NQ", "NQ"), "C, column-major")),
                 fn("coriolis_matrix", ("p", "sigma", "q", "dq"), [Cm]), ("p", "sigma", "q", "dq")),
        Exported(f"{prefix}_gravity_vector", f"gravity {U['generalized']} G(q) {U['force']}",
                 (P_, MODE, Q, out("G", ("NQ",), "G")),
                 fn("gravity_vector", ("p", "sigma", "q"), [G]), ("p", "sigma", "q")),
        Exported(f"{prefix}_mass_matrix_dot", "time derivative of D along dq, column-major",
                 (P_, MODE, Q, DQ, out("Ddot", ("NQ", "NQ"), "dD/dt, column-major")),
                 fn("mass_matrix_dot", ("p", "sigma", "q", "dq"), [cv(dyn.mass_matrix_dot)]),
                 ("p", "sigma", "q", "dq")),
        Exported(f"{prefix}_inverse_dynamics", f"tau = D ddq + C dq + G {U['force']}",
                 (P_, MODE, Q, DQ, DDQ, out("tau", ("NQ",), f"joint {U['generalized']} {U['force']}")),
                 fn("inverse_dynamics", ("p", "sigma", "q", "dq", "ddq"), [tau_id]),
                 ("p", "sigma", "q", "dq", "ddq")),
        Exported(f"{prefix}_forward_dynamics", f"ddq = D^-1 (tau - C dq - G) {U['acc']}",
                 (P_, MODE, Q, DQ, arg("tau", "state", ("NQ",), f"joint {U['generalized']} {U['force']}"),
                  out("ddq", ("NQ",), f"joint accelerations {U['acc']}")),
                 _function(f"{prefix}_cg_forward_dynamics", [p, sigma, X["q"], X["dq"], X["tau"]],
                             [ddq, guard, inertia_guard], ["p", "sigma", "q", "dq", "tau"],
                             ["o0", "guard", "inertia_guard"]),
                 ("p", "sigma", "q", "dq", "tau"), kind="forward_dynamics"),
        Exported(f"{prefix}_energy", "kinetic and potential energy [J]",
                 (P_, MODE, Q, DQ, out("kinetic_potential", (2,), "[kinetic, potential] [J]")),
                 fn("energy", ("p", "sigma", "q", "dq"),
                    [ca.vertcat(cv(dyn.kinetic_energy), cv(dyn.potential_energy))]),
                 ("p", "sigma", "q", "dq")),
        Exported(f"{prefix}_base_parameters", "minimal base inertial parameters theta(p)",
                 (P_, out("theta", ("NTHETA",), f"base parameters, see {P}_THETA_NAMES")),
                 _function(f"{prefix}_cg_base_parameters", [p], [theta_p], ["p"], ["o0"]),
                 ("p",), kind="base_parameters", needs_configuration=False),
        Exported(f"{prefix}_regressor", f"regressor Y with tau = Y theta, {P}_NQ x {P}_NTHETA column-major",
                 (P_, MODE, Q, DQ, DDQ, out("Y", ("NQ", "NTHETA"), "Y, column-major")),
                 fn("regressor", ("p", "sigma", "q", "dq", "ddq"), [cv(base.regressor)]),
                 ("p", "sigma", "q", "dq", "ddq")),
        Exported(f"{prefix}_computed_torque",
                 "eq. (28): tau = D (ddq_des - Kv de - Kp e) + C dq + G, e = q - q_des, diagonal gains",
                 (PH, MODE, arg("Kp", "gain", ("NQ",), "diagonal of Kp [1/s^2]"),
                  arg("Kv", "gain", ("NQ",), "diagonal of Kv [1/s]"), Q, DQ,
                  arg("q_des", "state", ("NQ",), f"desired coordinates {U['pos']}"),
                  arg("dq_des", "state", ("NQ",), f"desired velocities {U['vel']}"),
                  arg("ddq_des", "state", ("NQ",), f"desired accelerations {U['acc']}"),
                  out("tau", ("NQ",), f"joint {U['generalized']} {U['force']}")),
                 fn("computed_torque", ("p", "sigma", "Kp", "Kv", "q", "dq", "q_des", "dq_des", "ddq_des"),
                    [cv(ctl.computed_torque)]),
                 ("p", "sigma", "Kp", "Kv", "q", "dq", "q_des", "dq_des", "ddq_des")),
        Exported(f"{prefix}_sliding_mode",
                 "eq. (30): tau = D dv + C v + G - Ks sgn(s) (phi = 0) or - Ks sat(s/phi) (phi > 0), with "
                 "e = q - q_des, v = dq_des - P e, dv = ddq_des - P (dq - dq_des) and s = dq - v = de + P e, "
                 "per coordinate.  Sampled at a period dt, the boundary layer is stable only while "
                 "dt Ks_i (D^-1)_ii / phi < 2 for every i (a smaller phi chatters, a larger one is softer)",
                 (PH, MODE, arg("P", "gain", ("NQ",), "diagonal of the sliding slope P (the paper's P12) [1/s]"),
                  arg("Ks", "gain", ("NQ",), f"diagonal of the switching gain Ks {U['force']}"),
                  Arg("phi", "phi", 0, f"boundary-layer width in s {U['vel']} (0: sgn)"), Q, DQ,
                  arg("q_des", "state", ("NQ",), f"desired coordinates {U['pos']}"),
                  arg("dq_des", "state", ("NQ",), f"desired velocities {U['vel']}"),
                  arg("ddq_des", "state", ("NQ",), f"desired accelerations {U['acc']}"),
                  out("tau", ("NQ",), f"joint {U['generalized']} {U['force']}")),
                 _function(f"{prefix}_cg_sliding_mode",
                             [p, sigma, X["P"], X["q"], X["dq"], X["q_des"], X["dq_des"], X["ddq_des"]],
                             [cv(ctl.sliding_model_part), guard, cv(ctl.sliding_surface)],
                             ["p", "sigma", "P", "q", "dq", "q_des", "dq_des", "ddq_des"],
                             ["o0", "guard", "s"]),
                 ("p", "sigma", "P", "q", "dq", "q_des", "dq_des", "ddq_des"), kind="sliding_mode"),
    ]
    ex += _derivative_functions(U, prefix, P_, MODE, Q, DQ, DDQ, arg, out, p, sigma, X, guard, tau_id, ddq,
                                inertia_guard)
    ex += _rk4_functions(U, prefix, P, n, P_, MODE, p, sigma, X, ddq, guard, inertia_guard, ex)
    ex += _adaptive_functions(U, model, prefix, cv, fn, arg, out, P_, MODE, Q, DQ, X, guard)
    ex += _control_step_functions(ex, prefix, P, n, P_, p, sigma, X, ddq, guard, inertia_guard)
    if mech.output is not None:
        ex += _output_functions(U, model, prefix, cv, fn, arg, out, P_, MODE, Q, DQ, DDQ, X)
    ik = inverse_kinematics(mech)
    if not isinstance(ik, str):
        ex += _ik_functions(ik, mech, prefix, P, p, P_)
    return tuple(ex)


def ik_record(mech) -> dict:
    """meta.json's "inverse_kinematics": whether the library has it, why
    not, and the chains and branch convention if it does."""
    ik = inverse_kinematics(mech)
    if isinstance(ik, str):
        return {"available": False, "reason": ik}
    names = [str(q) for q in mech.q_ind]
    return {
        "available": True,
        "chains": [{"coordinate": str(c.coordinate), "ground": c.ground, "elbow": c.elbow, "coupler": c.coupler}
                   for c in ik.chains],
        "branch": "one sign per chain (q_ind order), given as branch[i] >= 0 (+1) or < 0 (-1): +1 puts the "
                  "crank's distal joint (elbow) to the left of the directed line from its ground pivot to the target",
        # input names are unique per length across the API (the harnesses share buffers by name)
        "servo_functions": {f"servo_angle_given_{names[k]}": {"cv": names[k], "servo": names[1 - k],
                                                               "cv_arg": names[k], "branch_arg": f"branch_{names[1 - k]}"}
                            for k in sorted(ik.servo)},
    }


def _ik_functions(ik, mech, prefix, P, p, P_) -> list:
    """P -> q for a branch of every proximal dyad, and, with the CV
    coordinate given, P -> the servo coordinate (derive/inverse_kinematics.py).
    Their guard: each proximal dyad's margin (negative: out of reach), then
    the smallest of the dyads' |sin| and the assembled configuration's
    singularity measure."""
    n = len(mech.q_ind)
    target = ca.SX.sym("target", 2)
    branch = ca.SX.sym("branch", n)
    q_cv = ca.SX.sym("q_cv")
    cv = Converter({s: p[i] for i, s in enumerate(mech.parameter_symbols)})
    for i in range(2):
        cv.bind(ik.target[i], target[i])
    for i, b in enumerate(ik.beta):
        cv.bind(b, ca.if_else(branch[i] >= 0, 1, -1))
    cv.bind(ik.q_cv, q_cv)
    out_name = mech.output
    qnames = [str(q) for q in mech.q_ind]

    def smallest(xs):
        m = xs[0]
        for x in xs[1:]:
            m = ca.fmin(m, x)
        return m

    guard = ca.vertcat(*[cv(m) for m in ik.margins], smallest([cv(m) for m in (*ik.measures, ik.fk_measure)]))
    side = cv(ik.fk_mode)
    TARGET = Arg("target", "state", 2, f"position of {out_name} [m]", "2")
    ex = [Exported(
        f"{prefix}_inverse_kinematics",
        f"independent coordinates that put {out_name} at target, on the branch chosen per proximal dyad "
        "(see the header's conventions); also the assembly mode of the result",
        (P_, Arg("branch", "state", n, "one sign per proximal dyad, q_ind order: >= 0 puts the crank's distal "
                 "joint left of the line from its ground pivot to the target, < 0 right", f"{P}_NQ"),
         TARGET, Arg("q", "out", n, "independent coordinates [rad], in (-pi, pi]", f"{P}_NQ"),
         Arg("mode_out", "out", 1, "assembly mode of the result (+1 / -1), for the other functions", "1")),
        _function(f"{prefix}_cg_inverse_kinematics", [p, branch, target],
                  [ca.vertcat(*[cv(q) for q in ik.q]), side, guard], ["p", "branch", "target"],
                  ["o0", "o1", "guard"]),
        ("p", "branch", "target"), kind="inverse_kinematics")]
    for k, (ang, gap, w2, meas, fm) in sorted(ik.servo.items()):
        sv = qnames[1 - k]
        g = ca.vertcat(cv(w2), ca.fmin(cv(meas), cv(fm)))
        ex.append(Exported(
            f"{prefix}_servo_angle_given_{qnames[k]}",
            f"with the CV coordinate {qnames[k]} given, the servo coordinate {sv} that puts {out_name} at "
            f"target; gap says how far target is from where {out_name} can be at that {qnames[k]}",
            (P_, Arg(f"branch_{sv}", "state", 1, f"the {sv} proximal dyad's sign (see the inverse kinematics)", "1"),
             Arg(qnames[k], "state", 1, f"the CV coordinate {qnames[k]} [rad]", "1"), TARGET,
             Arg("q_servo", "out", 1, f"the servo coordinate {sv} [rad], in (-pi, pi]", "1"),
             Arg("gap", "out", 1, f"|target - elbow({qnames[k]})| - coupler length [m]: 0 when target is "
                 f"reachable at this {qnames[k]}, else the distance it misses by", "1")),
            _function(f"{prefix}_cg_servo_angle_given_{qnames[k]}", [p, branch[:1], q_cv, target],
                      [cv(ang), cv(gap), g], ["p", f"branch_{sv}", qnames[k], "target"], ["o0", "o1", "guard"]),
            ("p", f"branch_{sv}", qnames[k], "target"), kind="inverse_kinematics"))
    return ex


def _derivative_functions(U, prefix, P_, MODE, Q, DQ, DDQ, arg, out, p, sigma, X, guard, tau_id, ddq, inertia_guard):
    """Jacobians of the dynamics by CasADi's algorithmic differentiation of
    the same bodies (through the closed-form dependent coordinates), for
    optimisers and MPC."""
    z_id = ca.vertcat(X["q"], X["dq"], X["ddq"])
    z_fd = ca.vertcat(X["q"], X["dq"], X["tau"])
    J_id = ca.jacobian(tau_id, z_id)
    J_fd = ca.jacobian(ddq, z_fd)
    return [
        Exported(f"{prefix}_inverse_dynamics_jacobian",
                 "J = d tau / d[q, dq, ddq], NQ x 3 NQ column-major (blocks dtau/dq, dtau/dq', dtau/dq'' = D)",
                 (P_, MODE, Q, DQ, DDQ, out("J", ("NQ", 3, "NQ"), "the Jacobian, column-major")),
                 _function(f"{prefix}_cg_inverse_dynamics_jacobian", [p, sigma, X["q"], X["dq"], X["ddq"]],
                           [J_id, guard], ["p", "sigma", "q", "dq", "ddq"], ["o0", "guard"]),
                 ("p", "sigma", "q", "dq", "ddq")),
        Exported(f"{prefix}_forward_dynamics_jacobian",
                 "J = d ddq / d[q, dq, tau], NQ x 3 NQ column-major (the last block is D^-1)",
                 (P_, MODE, Q, DQ, arg("tau", "state", ("NQ",), f"joint {U['generalized']} {U['force']}"),
                  out("J", ("NQ", 3, "NQ"), "the Jacobian, column-major")),
                 _function(f"{prefix}_cg_forward_dynamics_jacobian", [p, sigma, X["q"], X["dq"], X["tau"]],
                           [J_fd, guard, inertia_guard], ["p", "sigma", "q", "dq", "tau"],
                           ["o0", "guard", "inertia_guard"]),
                 ("p", "sigma", "q", "dq", "tau"), kind="forward_dynamics"),
    ]


def _stage_min(vectors):
    """Elementwise minimum over the RK4 stages.  fmin drops a NaN operand,
    so 0 * (the sum) is added to carry a NaN of any stage through."""
    m = vectors[0]
    for v in vectors[1:]:
        m = ca.fmin(m, v)
    return m + 0 * sum(vectors[1:], vectors[0])


# |q| [rad or m] beyond which an RK4 stage is refused (ERR_NOT_ASSEMBLED):
# no machine turns a million radians in one step.
STAGE_BOUND = 1e6


def _rk4_functions(U, prefix, P, n, P_, MODE, p, sigma, X, ddq, guard, inertia_guard, ex):
    """One classical RK4 step of x = [q, dq] with the torque held over the
    step (zero-order hold), and its Jacobian, as direct multiple shooting
    in an MPC solver uses them.  The forward dynamics body is evaluated at
    each of the four stage states; the guards returned are the worst over
    the stages (smallest closure margin, smallest |singularity measure|,
    smallest diagonal of D and Hadamard ratio), so a step whose stages
    leave the workspace or touch a singularity is refused like the forward
    dynamics there."""
    x = ca.SX.sym("x", 2 * n)
    h = ca.SX.sym("h")
    fd = ca.Function("fd", [p, sigma, X["q"], X["dq"], X["tau"]], [ddq, guard, inertia_guard])

    stage_q = []

    def f(xs):
        # A stage's coordinates beyond STAGE_BOUND (an absurd h or dq) are
        # replaced by 0 before any sin/cos sees them - libm would set errno
        # on an infinite argument - and the step is refused through the
        # guard's extra margin below.
        q_s = ca.if_else(ca.fabs(xs[:n]) <= STAGE_BOUND, xs[:n], 0)
        stage_q.append(xs[:n])
        a, g, ig = fd(p, sigma, q_s, xs[n:], X["tau"])
        return ca.vertcat(xs[n:], a), g, ig

    k1, g1, i1 = f(x)
    k2, g2, i2 = f(x + h / 2 * k1)
    k3, g3, i3 = f(x + h / 2 * k2)
    k4, g4, i4 = f(x + h * k3)
    x_next = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    gs = [g1, g2, g3, g4]
    nm = guard.numel() - 1
    # margin >= 0 iff every stage's coordinates stayed within STAGE_BOUND (NaN if one is NaN)
    bound = _stage_min([STAGE_BOUND - ca.mmax(ca.fabs(qs)) for qs in stage_q])
    step_guard = ca.vertcat(_stage_min([g[:nm] for g in gs]), bound, _stage_min([ca.fabs(g[nm]) for g in gs]))
    step_inertia = _stage_min([i1, i2, i3, i4])
    J = ca.jacobian(x_next, ca.vertcat(x, X["tau"]))
    X_ = Arg("x", "state", 2 * n, f"state [q, dq] at the start of the step {U['pos']}, {U['vel']}", f"2 * {P}_NQ")
    TAU = Arg("tau", "state", n, f"joint {U['generalized']}, held over the step {U['force']}", f"{P}_NQ")
    H, XN = _step_args(P, n)
    JA = Arg("J", "out", 6 * n * n, "d x_next / d[x, tau], 2 NQ x 3 NQ column-major: columns 0 .. 2 NQ - 1 "
             "are d/dx (q then dq), the last NQ d/dtau", f"2 * {P}_NQ * 3 * {P}_NQ", (2 * n, 3 * n))
    ins = [p, sigma, x, X["tau"], h]
    names = ["p", "sigma", "x", "tau", "h"]
    # the C loops over the exported forward dynamics (and its Jacobian) instead
    by = {e.name: e.casadi for e in ex}
    fd_body, fdj_body = by[f"{prefix}_forward_dynamics"], by.get(f"{prefix}_forward_dynamics_jacobian")
    stage = Stages(fd_body, None, n, STAGE_BOUND)
    stage_jacobian = Stages(fd_body, fdj_body, n, STAGE_BOUND) if fdj_body is not None else None
    return [
        Exported(f"{prefix}_rk4_step",
                 "one RK4 step of x = [q, dq] over h with tau held (zero-order hold); "
                 "refused if any of the four stages is not assembled or singular",
                 (P_, MODE, X_, TAU, H, XN),
                 _function(f"{prefix}_cg_rk4_step", ins, [x_next, step_guard, step_inertia], names,
                           ["o0", "guard", "inertia_guard"]),
                 tuple(names), kind="forward_dynamics", stages=stage),
        Exported(f"{prefix}_rk4_step_jacobian",
                 "the RK4 step and its Jacobian d x_next / d[x, tau] (the chain rule through the four stages, "
                 "each stage's Jacobian by CasADi AD)",
                 (P_, MODE, X_, TAU, H, XN, JA),
                 _function(f"{prefix}_cg_rk4_step_jacobian", ins, [x_next, J, step_guard, step_inertia], names,
                           ["o0", "o1", "guard", "inertia_guard"]),
                 tuple(names), kind="forward_dynamics", stages=stage_jacobian),
    ]


def _step_args(P: str, n: int) -> tuple[Arg, Arg]:
    """The step length and the state after it, as every step function takes them."""
    return (Arg("h", "phi", 0, "step length [s] (>= 0)"),
            Arg("x_next", "out", 2 * n, "state [q, dq] after the step", f"2 * {P}_NQ"))


def _control_step_functions(ex, prefix, P, n, P_, p, sigma, X, ddq, guard, inertia_guard):
    """One sampled controller evaluation and one RK4 step of the plant with
    its torque held, for each control law: what a simulation loop does per
    control period, for a plant the controller models exactly (one p for
    both).  The controller and the step's first stage are one body, so
    CasADi's common-subexpression elimination computes D, C and G at (q, dq)
    once; that body returns D^-1 and the drift D^-1 (-C dq - G) (ddq is
    affine in tau), because the sliding-mode switching term is added to tau
    in C.  The other three stages call the forward-dynamics body, as the
    RK4 step does
    (codegen/rk4_stages.py)."""
    by = {e.name[len(prefix) + 1:]: e for e in ex}
    stage = by["rk4_step"].stages
    nm = guard.numel() - 1
    q = X["q"]
    # the guard of the first stage, in the RK4 loop's stage layout
    g1 = ca.vertcat(guard[:nm], STAGE_BOUND - ca.mmax(ca.fabs(q)), ca.fabs(guard[nm]))
    dinv = ca.jacobian(ddq, X["tau"])
    drift = ca.substitute(ddq, X["tau"], ca.DM.zeros(n))
    H, XN = _step_args(P, n)
    symbols = {"p": p, "sigma": sigma, **X}
    out = []
    for law in ("computed_torque", "sliding_mode", "adaptive"):
        if law not in by:
            continue
        e = by[law]
        f = e.casadi
        law_out = f.call([symbols[name] for name in e.casadi_inputs])
        names = [f.name_out(i) for i in range(f.n_out())]
        keep = [o for i, o in enumerate(law_out) if names[i] != "guard"]
        kept = [nm_ for nm_ in names if nm_ != "guard"]
        # the body's outputs: the law's (its guard replaced by the first
        # stage's), the inertia guard, then the law's extras, D^-1 and the drift
        outs = keep[:len(e.outputs)] + [g1, inertia_guard] + keep[len(e.outputs):] + [dinv, drift]
        onames = kept[:len(e.outputs)] + ["guard", "inertia_guard"] + kept[len(e.outputs):] + ["dinv", "drift"]
        body = _function(f"{prefix}_cg_control_step_{law}", [symbols[name] for name in e.casadi_inputs], outs,
                         list(e.casadi_inputs), onames)
        args = [P_ if a.role == "params" else a for a in e.args if a.role != "out"]
        out.append(Exported(
            f"{prefix}_control_step_{law}",
            f"one control period: the {law.replace('_', ' ')} law sampled at (q, dq), then one RK4 step of "
            f"x = [q, dq] over h with that torque held; p is both the plant and the controller's model "
            f"(the law and the step's first stage share D, C and G); the same as {prefix}_{law} followed by "
            f"{prefix}_rk4_step to round-off",
            (*args, H, *e.outputs, XN), body, e.casadi_inputs, kind="control_step",
            stages=stage, law=law))
    return out


def _adaptive_functions(U, model, prefix, cv, fn, arg, out, P_, MODE, Q, DQ, X, guard):
    """Slotine-Li adaptive control: a regressor with separate velocity
    arguments, Y(q, dq, v, dv) theta = D dv + C(q, dq) v + G - with the
    Christoffel C, on which the Lyapunov argument rests - and the control law
    tau = Y(q, dq, v, dv) theta_hat - KD s with the update
    theta_hat' = -Gamma Y^T s, where e = q - q_des, v = dq_des - P e,
    dv = ddq_des - P de, s = de + P e."""
    dyn, base = model.dynamics, model.base
    n = len(model.mechanism.q_ind)
    v = sp.Matrix(sp.symbols(f"sl_v1:{n + 1}", real=True))
    dv = sp.Matrix(sp.symbols(f"sl_dv1:{n + 1}", real=True))
    for i in range(n):
        cv.bind(v[i], X["v"][i])
        cv.bind(dv[i], X["dv"][i])
    Y_sl = cv((dyn.mass_matrix * dv + dyn.coriolis_matrix * v + dyn.gravity_vector).jacobian(base.retained))
    e = X["q"] - X["q_des"]
    de = X["dq"] - X["dq_des"]
    s_sl = de + X["P"] * e
    Y_at = ca.substitute(Y_sl, ca.vertcat(X["v"], X["dv"]),
                         ca.vertcat(X["dq_des"] - X["P"] * e, X["ddq_des"] - X["P"] * de))
    tau = ca.mtimes(Y_at, X["theta_hat"]) - X["KD"] * s_sl
    theta_dot = -X["Gamma"] * ca.mtimes(Y_at.T, s_sl)
    des = (arg("q_des", "state", ("NQ",), f"desired coordinates {U['pos']}"),
           arg("dq_des", "state", ("NQ",), f"desired velocities {U['vel']}"),
           arg("ddq_des", "state", ("NQ",), f"desired accelerations {U['acc']}"))
    ins = ("p", "sigma", "P", "KD", "Gamma", "theta_hat", "q", "dq", "q_des", "dq_des", "ddq_des")
    return [
        Exported(f"{prefix}_regressor_sl",
                 "Slotine-Li regressor: Y theta = D(q) dv + C(q, dq) v + G(q) (Christoffel C); "
                 "equals the regressor at v = dq, dv = ddq; NQ x NTHETA column-major",
                 (P_, MODE, Q, DQ, arg("v", "state", ("NQ",), f"reference velocity {U['vel']}"),
                  arg("dv", "state", ("NQ",), f"reference acceleration {U['acc']}"),
                  out("Y", ("NQ", "NTHETA"), "Y, column-major")),
                 fn("regressor_sl", ("p", "sigma", "q", "dq", "v", "dv"), [Y_sl]),
                 ("p", "sigma", "q", "dq", "v", "dv")),
        Exported(f"{prefix}_adaptive",
                 "Slotine-Li adaptive law: tau = Y theta_hat - KD s, theta_hat' = -Gamma Y^T s; "
                 "p supplies the geometry and g (its inertial values are not used)",
                 (P_, MODE, arg("P", "gain", ("NQ",), "diagonal of the sliding slope [1/s]"),
                  arg("KD", "gain", ("NQ",), f"diagonal of the damping gain KD {U['damping']}"),
                  arg("Gamma", "gain", ("NTHETA",), "diagonal of the adaptation gain Gamma"),
                  arg("theta_hat", "state", ("NTHETA",), "current estimate of the base parameters"),
                  Q, DQ, *des,
                  out("tau", ("NQ",), f"joint {U['generalized']} {U['force']}"),
                  out("theta_hat_dot", ("NTHETA",), "rate of the estimate (integrate it yourself)")),
                 fn("adaptive", ins, [tau, theta_dot]), ins),
    ]


def _output_functions(U, model, prefix, cv, fn, arg, out, P_, MODE, Q, DQ, DDQ, X) -> list:
    """Kinematics of the output point, and the generalized force of a force
    applied there (tau_ext = J^T F, to be added to the motor torques)."""
    mech, kin = model.mechanism, model.kinematics
    name = mech.output
    pos = kin.points[name]
    # J: d pos / d q_ind along the constraint manifold; Jdot dq from total
    # derivatives, so the acceleration needs no differentiated closed form.
    J = pos.jacobian(kin.q_all) * kin.velocity_map
    dq, ddq = model.dynamics.dq, model.dynamics.ddq
    vel = J * sp.Matrix(dq)
    jdot_dq = sp.zeros(2, 1)
    for k in range(len(mech.q_ind)):
        jdot_dq += J.applyfunc(lambda e: kin.total_derivative(e, k)) * dq[k] * sp.Matrix(dq)
    acc = J * sp.Matrix(ddq) + jdot_dq
    Jc = cv(J)
    return [
        Exported(f"{prefix}_output_kinematics",
                 f"position, velocity, acceleration [m, m/s, m/s^2] and Jacobian d{name}/dq of the output point {name}",
                 (P_, MODE, Q, DQ, DDQ, out("x", (2,), f"position of {name} [m]"),
                  out("v", (2,), f"velocity of {name} [m/s]"), out("a", (2,), f"acceleration of {name} [m/s^2]"),
                  out("J", (2, "NQ"), f"Jacobian of {name} w.r.t. q, 2 x NQ column-major")),
                 fn("output_kinematics", ("p", "sigma", "q", "dq", "ddq"), [cv(pos), cv(vel), cv(acc), Jc]),
                 ("p", "sigma", "q", "dq", "ddq")),
        Exported(f"{prefix}_output_force",
                 f"generalized force tau_ext = J^T F {U['force']} of a force F [N] applied at {name}; "
                 "add it to the motor torques in forward dynamics",
                 (P_, MODE, Q, arg("F", "state", (2,), f"force on {name}, (Fx, Fy) [N]"),
                  out("tau_ext", ("NQ",), f"generalized force {U['force']}")),
                 fn("output_force", ("p", "sigma", "q", "F"), [Jc.T @ X["F"]]),
                 ("p", "sigma", "q", "F")),
    ]


def casadi_interop(exported) -> list:
    """The functions CasADi users get as Functions and as casadi.external:
    all but the control steps, whose RK4 tail is C (their CasADi body is the
    controller and the first stage only)."""
    return [e for e in exported if e.kind != "control_step"]


def operation_counts(exported) -> dict:
    """Number of elementary operations of each CasADi body (after CasADi's
    own sharing), for the benchmark report."""
    return {e.name: int(e.casadi.n_instructions() - e.casadi.nnz_in() - e.casadi.nnz_out())
            for e in exported}
