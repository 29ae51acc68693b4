"""Build the immutable template context and render the Jinja2 templates.

Every value a template prints is computed here; templates only print.  One
template per emitted file, named ``<output>.jinja``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

import jinja2

from hmgen.derive.model import DerivedModel

from .casadi_emit import WORKSPACE_FORM_MACRO
from .cbuild import WORKSPACE_FORM_OPT_OUT

# Defined by <p>_ws.c before it includes <p>.c: that unit compiles the
# bounded-stack forms and nothing else.
WS_UNIT_MACRO = "HMGEN_WS_UNIT"
from .declarations import casadi_interop, ik_record
from .rk4_stages import OFFSETS, WEIGHTS
from .dimensions import dimensions
from .geometry import geometry

TEMPLATES = Path(__file__).resolve().parent / "templates"

# Status codes of the public API.  The order is part of the ABI: append only.
STATUS = (
    ("OK", 0, "ok"),
    ("ERR_NULL_POINTER", -1, "a required pointer argument is NULL"),
    ("ERR_NONFINITE_INPUT", -2, "an input (angle, velocity, torque, gain or phi) is NaN or infinite"),
    ("ERR_INVALID_PARAMETERS", -3,
     "invalid parameters: a value is not finite, a length is not positive, or a mass or inertia is negative"),
    ("ERR_INVALID_MODE", -4, "assembly mode must be {mode_rule}"),
    ("ERR_NOT_ASSEMBLED", -5, "the loop cannot close at this configuration"),
    ("ERR_SINGULAR", -6, "singular configuration: {singularity}"),
    ("ERR_SINGULAR_INERTIA", -7, "the mass matrix is not numerically positive definite"),
    ("ERR_NONFINITE_OUTPUT", -8, "the evaluation produced a non-finite value"),
    ("ERR_INVALID_GAIN", -9, "a gain is negative or phi is negative (phi: also the RK4 step h)"),
    ("ERR_UNREACHABLE", -10, "the target is out of reach: a proximal dyad cannot close on it"),
)

# The singularity measure (|det A34| / (L3 L4) = |sin(q4 - q3)| for the
# five-bar) below this is refused.  Near a
# singularity the problem itself is ill-conditioned: the closed-form angles
# and D lose about 6 eps / s^2 relative accuracy (s the measure; measured
# against 40-digit mpmath by tests/c/test_roundoff.py).  At s = 1e-4 that is
# ~1e-7, the worst the library will return; closer than that it refuses
# rather than return numbers it cannot vouch for.  (s = 1e-4 is a
# transmission angle of 0.006 deg; no machine should run there.)
SINGULARITY_TOL = 1e-4
# D is refused when det(D) <= tol * prod(diag(D)) (a Hadamard ratio; 1 for
# a diagonal D): below it the solve loses all significant digits.
INERTIA_TOL = 1e-12


@dataclass(frozen=True)
class Precision:
    """What changes between the double and the single-precision library."""

    real: str
    suffix: str          # appended to every public function and type name
    macro_suffix: str    # appended to the precision's tolerance macros
    literal: str         # suffix of a floating literal of this type
    fabs: str
    uint: str            # unsigned integer of the same width
    mantissa_bits: int
    exponent_mask: str
    exponent_bits: int
    singularity_tol: float
    inertia_tol: float


DOUBLE = Precision("double", "", "", "", "fabs", "uint64_t", 52, "0x7FF", 11, SINGULARITY_TOL, INERTIA_TOL)
# Single precision: eps_f = 1.2e-7, so the closed form's near-singular
# error 6 eps / s^2 reaches 1e-3 relative at s = 0.03 and 7e-3 at s = 1e-2,
# where the float library refuses; 1e-4 (the double threshold) would allow
# results with no correct digit.  A Hadamard ratio of 1e-6 bounds the
# condition of the 2x2 solve near 1e6, i.e. ~10 % error in float: below it
# the solve is refused.
SINGLE = Precision("float", "_f32", "_F32", "f", "fabsf", "uint32_t", 23, "0xFF", 8, 1e-2, 1e-6)
PRECISIONS = (DOUBLE, SINGLE)


@dataclass(frozen=True)
class RenderedFile:
    name: str
    text: str


def _env() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(TEMPLATES)),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
        trim_blocks=True,
        lstrip_blocks=True,
        autoescape=False,
    )


def _statuses(e, model_form: bool) -> list[str]:
    """The statuses a function can return, in the order it checks them."""
    roles = {a.role for a in e.args}
    out = ["OK", "ERR_NULL_POINTER"]
    if not model_form:
        if "mode" in roles:
            out.append("ERR_INVALID_MODE")
        out.append("ERR_INVALID_PARAMETERS")
    if roles & {"state", "gain", "phi"}:
        out.append("ERR_NONFINITE_INPUT")
    if roles & {"gain", "phi"}:
        out.append("ERR_INVALID_GAIN")
    if e.kind == "inverse_kinematics":
        out += ["ERR_UNREACHABLE", "ERR_SINGULAR"]
    elif e.needs_configuration:
        out += ["ERR_NOT_ASSEMBLED", "ERR_SINGULAR"]
    if e.has_inertia_guard:
        out.append("ERR_SINGULAR_INERTIA")
    out.append("ERR_NONFINITE_OUTPUT")
    return out


def _decl(a, real: str) -> str:
    if a.role == "mode":
        return "int mode"
    if a.role == "phi":
        return f"{real} {a.name}"
    const = "" if a.role == "out" else "const "
    return f"{const}{real} {a.name}[{a.size}]"


def _c_strings(names) -> str:
    return "{" + ", ".join(json.dumps(n) for n in names) + "}"


def _staging(e, nq: int, real: str, ws_at: int) -> tuple[list[str], list[str], int]:
    """Where the checked layer puts a body's outputs and guards before it
    checks them: C declarations for the flat and model forms (stack
    arrays) and for the workspace form (slices of w after the body's own
    ws_at values, so that they leave the stack too), and the workspace
    length that needs."""
    outs = [e.casadi.name_out(i) for i in range(e.casadi.n_out())]
    buffers = [(f"out_{a.name}", a.length) for a in e.outputs]
    if e.needs_configuration:
        buffers.append(("guard", int(e.casadi.numel_out(outs.index("guard")))))
    if e.has_inertia_guard:
        buffers.append(("inertia_guard", nq + 1))
    if e.kind == "sliding_mode" or e.law == "sliding_mode":
        buffers.append(("s", nq))
    if e.kind == "control_step":
        buffers += [("dinv", nq * nq), ("drift", nq)]
    flat, ws, at = [], [], ws_at
    for name, n in buffers:
        flat.append(f"{real} {name}[{n}];")
        ws.append(f"{real} *const {name} = w + {at};")
        at += n
    return flat, ws, at


def _results(e) -> list[str]:
    """The staging buffer of each of the body's outputs, in its order
    (a control step's state after the step is not the body's: its RK4 tail
    writes it)."""
    names = {"guard": "guard", "inertia_guard": "inertia_guard", "s": "s", "dinv": "dinv", "drift": "drift"}
    written = [a for a in e.outputs if not (e.kind == "control_step" and a.name == "x_next")]
    out, k = [], 0
    for i in range(e.casadi.n_out()):
        name = e.casadi.name_out(i)
        if name in names:
            out.append(names[name])
        else:
            out.append(f"out_{written[k].name}")
            k += 1
    if k != len(written):
        raise ValueError(f"{e.name}: the body has {k} of its {len(written)} outputs")
    return out


def _function(e, prefix: str, P: str, pr: Precision, op_counts: dict, work: dict, nq: int) -> dict:
    params_arg = next(a.name for a in e.args if a.role == "params")
    stage_flat, stage_ws, ws_length = _staging(e, nq, pr.real, work[e.name]["ws"])
    base = e.name[len(prefix) + 1:]
    others = [a for a in e.args if a.role not in ("params", "mode")]
    scalars = {a.name for a in e.args if a.role == "phi"}
    outs = [e.casadi.name_out(i) for i in range(e.casadi.n_out())]
    n_guard = int(e.casadi.numel_out(outs.index("guard"))) if "guard" in outs else 0
    return {
        "name": e.name + pr.suffix,
        "model_name": f"{prefix}_model_{base}{pr.suffix}",
        "ws_name": f"{prefix}_ws_{base}{pr.suffix}",
        "eval_name": f"eval_{base}",
        "ws_eval_name": f"eval_ws_{base}",
        # the workspace form casadi_emit adds next to each body
        "ws_cg_name": f"{e.casadi.name()}_ws",
        "base": base,
        "cg_name": e.casadi.name(),
        "doc": e.doc,
        "kind": e.kind,
        "needs_configuration": e.needs_configuration,
        "n_guard": n_guard,
        "n_margins": n_guard - 1,
        # a negative margin: the loop cannot close, or (IK) the target is out of reach
        "open_status": f"{P}_ERR_UNREACHABLE" if e.kind == "inverse_kinematics" else f"{P}_ERR_NOT_ASSEMBLED",
        "args": [{"name": a.name, "role": a.role, "doc": a.doc, "decl": _decl(a, pr.real)} for a in e.args],
        "other_args": [{"name": a.name, "role": a.role, "decl": _decl(a, pr.real)} for a in others],
        "pointer_args": [a.name for a in others if a.role not in ("phi",)],
        "params_arg": params_arg,
        "mode_arg": "mode" if any(a.role == "mode" for a in e.args) else None,
        "state_args": [{"name": a.name, "length": a.length} for a in e.args if a.role == "state"],
        "gain_args": [{"name": a.name, "length": a.length} for a in e.args if a.role == "gain"],
        "phi_args": [a.name for a in e.args if a.role == "phi"],
        "results": _results(e),
        "switching": e.kind == "sliding_mode" or e.law == "sliding_mode",
        # checked after the body; a control step checks the stages' minimum after its RK4 tail
        "inertia": e.has_inertia_guard and e.kind != "control_step",
        "step": _control_step(e, nq, work[e.name]["ws"]) if e.kind == "control_step" else None,
        "law_name": f"{prefix}_{e.law}{pr.suffix}" if e.law else None,
        "rk4_name": f"{prefix}_rk4_step{pr.suffix}",
        "outputs": [{"name": a.name, "length": a.length} for a in e.outputs],
        # a scalar (phi, the step h) is passed to CasADi by address
        "cg_args": [f"&{a}" if a in scalars else a for a in e.casadi_inputs],
        "work": work[e.name],
        "stage_flat": stage_flat,
        "stage_ws": stage_ws,
        "ws_length": ws_length,
        "ws_len_macro": f"{P}_WS_LEN_{base.upper()}",
        "op_count": op_counts[e.name],
        "statuses": [f"{P}_{s}" for s in _statuses(e, model_form=False)],
        "model_statuses": [f"{P}_{s}" for s in _statuses(e, model_form=True)],
        "plant_macro": f"HMPLANT_{base.upper()}",
        "stages": _stage_loop(e.stages, work[e.name]["ws"]) if e.kind != "control_step" and e.stages else None,
    }


def _arrays(parts, ws_length: int) -> tuple[list[dict], int]:
    """Where each of a loop's arrays sits: ``offset`` in the workspace form
    (after the bodies' own values), ``local`` in the flat form's array."""
    own = sum(n for _, n in parts)
    at, arrays = ws_length - own, []
    for name, n in parts:
        arrays.append({"name": name, "length": n, "offset": at, "local": at - (ws_length - own)})
        at += n
    return arrays, own


def _loop_common(st) -> dict:
    """The names and sizes every RK4 loop prints (codegen/rk4_stages.py)."""
    fd = st.fd.name()
    out = {"fd": fd, "fd_ws": f"{fd}_ws", "nq": st.nq, "nx": st.nx, "nz": 3 * st.nq, "nm": st.n_margins,
           "ng": st.n_margins + 2, "ni": st.nq + 1, "n_arg": int(st.fd.sz_arg()), "n_res": int(st.fd.sz_res()),
           "bound": repr(float(st.bound)), "jacobian": st.jacobian, "offsets": OFFSETS, "weights": WEIGHTS}
    if st.jacobian:
        fdj = st.fd_jacobian.name()
        out.update(fdj=fdj, fdj_ws=f"{fdj}_ws", nj_res=int(st.fd_jacobian.sz_res()))
    return out


def _control_step(e, nq: int, ws_length: int) -> dict:
    """What the template prints for a control step's RK4 tail: the forward
    dynamics it calls for stages 2-4 and where its arrays sit."""
    arrays, own = _arrays(e.stages.step_scratch(), ws_length)
    return {**_loop_common(e.stages), "arrays": arrays, "scratch": own}


def _stage_loop(st, ws_length: int) -> dict:
    """What the template prints for an RK4 step emitted as a loop over the
    forward-dynamics bodies (codegen/rk4_stages.py)."""
    arrays, own = _arrays(st.scratch(), ws_length)
    return {**_loop_common(st), "arrays": arrays, "scratch": own}


def _mode_fill(nmodes: int, real: str, target: str) -> list[str]:
    """C statements that turn the int ``mode`` into the sign vector."""
    if nmodes == 1:
        return [f"{target}[0] = ({real})mode;"]
    return [f"{target}[{j}] = (mode >> {j}) & 1 ? ({real})-1 : ({real})1;" for j in range(nmodes)]


def _precision(pr: Precision, exported, prefix: str, P: str, op_counts, work, bodies: str, nmodes: int,
               nq: int) -> dict:
    return {
        "mode_fill": _mode_fill(nmodes, pr.real, "sigma"),
        "model_mode_fill": _mode_fill(nmodes, pr.real, "model->sigma"),
        "real": pr.real, "sfx": pr.suffix, "msfx": pr.macro_suffix, "lit": pr.literal, "fabs": pr.fabs,
        "uint": pr.uint, "mantissa_bits": pr.mantissa_bits, "exponent_mask": pr.exponent_mask,
        "exponent_bits": pr.exponent_bits,
        "singularity_tol": repr(pr.singularity_tol), "inertia_tol": repr(pr.inertia_tol),
        "header": f"{prefix}{pr.suffix}.h", "source": f"{prefix}{pr.suffix}.c", "bodies": bodies,
        "ws_source": f"{prefix}{pr.suffix}_ws.c",
        "guard_macro": f"{P}{pr.macro_suffix}_H",
        "model_type": f"{prefix}_model{pr.suffix}",
        "workspace_type": f"{prefix}_workspace{pr.suffix}",
        "functions": [_function(e, prefix, P, pr, op_counts, work, nq) for e in exported],
    }


# Where the CasADi-external translation unit and the .casadi files go,
# inside a mechanism's generated folder (a subfolder, so that builds taking
# <folder>/*.c do not compile it into the C library).
CASADI_DIR = "casadi"


def _externals(exported) -> list[dict]:
    return [{"name": e.casadi.name(),
             "inputs": [e.casadi.name_in(i) for i in range(e.casadi.n_in())],
             "outputs": [f"{e.casadi.name_out(i)} = {a.name}" for i, a in enumerate(e.outputs)]
             + [e.casadi.name_out(i) for i in range(len(e.outputs), e.casadi.n_out())]}
            for e in exported]


def context(model: DerivedModel, exported, prefix: str, bodies: dict, banner_lines, op_counts, work,
            version: tuple, inputs_sha256: str) -> MappingProxyType:
    """The one immutable context every template prints from.

    ``bodies`` maps each :class:`Precision`'s suffix to the name of its
    CasADi bodies file; ``work`` maps each exported function to its CasADi
    work-array sizes."""
    mech = model.mechanism
    dims = dimensions(model)
    P = prefix.upper()
    params = [
        {"index": i, "name": str(par.symbol), "macro": f"{P}_P_{str(par.symbol).upper()}",
         "role": par.role, "unit": par.unit, "description": par.description}
        for i, par in enumerate(mech.parameters)
    ]
    nmodes = len(mech.mode_symbols)
    mode_rule = "+1 or -1" if nmodes == 1 else f"a bit mask from 0 to {2 ** nmodes - 1} (one bit per dyad)"
    precisions = [_precision(pr, exported, prefix, P, op_counts, work, bodies[pr.suffix], nmodes, dims.nq)
                  for pr in PRECISIONS]
    stray = [e.name for e in exported if work[e.name]["w"]]
    if stray:
        # the checked layer passes each body either no work vector or the
        # workspace form's; a body that needs CasADi's own w fits neither
        raise ValueError(f"bodies that need CasADi's work vector are not supported: {stray}")
    n_guard = len(model.kinematics.closure_margins) + 1
    ctx = {
        "prefix": prefix,
        "P": P,
        "banner_lines": list(banner_lines),
        "version": {"major": version[0], "minor": version[1], "patch": version[2]},
        "inputs_sha256": inputs_sha256,
        "dims": dims.sizes,
        "name_macros": [
            {"macro": f"{P}_PARAM_NAMES", "names": _c_strings(dims.param_names)},
            {"macro": f"{P}_THETA_NAMES", "names": _c_strings(dims.theta_names)},
            {"macro": f"{P}_Q_NAMES", "names": _c_strings(dims.q_names)},
            {"macro": f"{P}_QDEP_NAMES", "names": _c_strings(dims.qdep_names)},
        ],
        "coordinates": [{"name": c.name, "kind": c.kind, "unit": c.unit, "independent": c.independent}
                        for c in dims.coordinates],
        "geometry": geometry(mech),
        "output": {"point": mech.output} if mech.output else None,
        "nmodes": nmodes,
        # One dyad (or one shared sign): mode is +1 or -1.  k independent
        # signs: mode is a k-bit mask, bit j set = dyad j on its -1 branch.
        "mode_check": "mode == 1 || mode == -1" if nmodes == 1 else f"mode >= 0 && mode < {2 ** nmodes}",
        "mode_values": [1, -1] if nmodes == 1 else list(range(2 ** nmodes)),
        "mode_macro_args": [f"s{j}" for j in range(nmodes)] if nmodes > 1 else [],
        "n_guard": n_guard,
        "n_margins": n_guard - 1,
        "n_inertia_guard": dims.nq + 1,
        "workspace_length": max(f["ws_length"] for f in precisions[0]["functions"]),
        "workspace_macro": WORKSPACE_FORM_MACRO,
        "workspace_opt_out": WORKSPACE_FORM_OPT_OUT,
        "ws_unit_macro": WS_UNIT_MACRO,
        "nq": dims.nq,
        "params": params,
        "roles": {r: [p_["index"] for p_ in params if p_["role"] == r]
                  for r in ("length", "offset", "mass", "inertia", "gravity")},
        "theta": [{"name": nm, "expr": str(model.physical(expr))}
                  for nm, expr in zip(model.base.names, model.base.theta_std)],
        "status": [{"name": n, "macro": f"{P}_{n}", "code": c, "message": m.format(singularity=mech.singularity, mode_rule=mode_rule)}
                   for n, c, m in STATUS],
        "precisions": precisions,
        "double": precisions[0],
        "notes": list(mech.notes),
        "q_ind": list(dims.q_names),
        "q_dep": list(dims.qdep_names),
        "common_header": f"{prefix}_common.h",
        "externals": _externals(casadi_interop(exported)),
        "ik": ik_record(mech),
        "external_bodies": f"{prefix}_casadi_bodies.inc",
        "casadi_dir": CASADI_DIR,
        "cflags": "-std=c99 -O2 -fPIC -shared",
    }
    ctx["meta_json"] = json.dumps(_meta(ctx, exported), indent=2, sort_keys=True)
    return MappingProxyType(ctx)


def _meta(ctx, exported) -> dict:
    d = ctx["double"]
    return {
        "prefix": ctx["prefix"],
        "generator": ctx["banner_lines"],
        "version": ctx["version"],
        "dimensions": ctx["dims"],
        # Transitional copies of dimensions[...] for consumers not yet moved.
        "nq": ctx["dims"]["nq"], "np": ctx["dims"]["np"], "ntheta": ctx["dims"]["ntheta"],
        "parameters": [{k: p[k] for k in ("index", "name", "role", "unit", "description")} for p in ctx["params"]],
        "theta": ctx["theta"],
        "status": {s["name"]: s["code"] for s in ctx["status"]},
        "status_messages": {str(s["code"]): s["message"] for s in ctx["status"]},
        "singularity_tol": float(d["singularity_tol"]),
        "inertia_tol": float(d["inertia_tol"]),
        "precisions": {pr["real"]: {"header": pr["header"], "suffix": pr["sfx"], "model_type": pr["model_type"],
                                    "workspace_type": pr["workspace_type"],
                                    "singularity_tol": float(pr["singularity_tol"]),
                                    "inertia_tol": float(pr["inertia_tol"])} for pr in ctx["precisions"]},
        "workspace_length": ctx["workspace_length"],
        "functions": [{"name": e.name, "model_name": f["model_name"], "ws_name": f["ws_name"],
                       "workspace": f["ws_length"], "op_count": f["op_count"],
                       "statuses": [s[len(ctx["P"]) + 1:] for s in f["statuses"]],
                       "args": [{"name": a.name, "ctype": a.ctype, "role": a.role, "length": a.length,
                                 **({"shape": list(a.shape)} if a.shape else {})}
                                for a in e.args]} for e, f in zip(exported, d["functions"])],
        "q_ind": ctx["q_ind"],
        "q_dep": ctx["q_dep"],
        "coordinates": ctx["coordinates"],
        "storage": "column-major, M[i + nrows*j]",
        "notes": ctx["notes"],
        "mechanism": ctx["geometry"],
        "modes": {"count": ctx["nmodes"], "encoding": "sign" if ctx["nmodes"] == 1 else "bitmask",
                  "values": ctx["mode_values"]},
        "output": ctx["output"],
        "inverse_kinematics": ctx["ik"],
        "casadi": {"external_source": f"{ctx['casadi_dir']}/{ctx['prefix']}_casadi.c",
                   "external_functions": [{"name": f["name"], "function": e.name, "inputs": f["inputs"],
                                           "outputs": [o.split(" = ")[0] for o in f["outputs"]]}
                                          for f, e in zip(ctx["externals"], casadi_interop(exported))],
                   "casadi_int": "long long",
                   "function_files": f"{ctx['casadi_dir']}/{ctx['prefix']}_<name>.casadi (casadi.Function.load)"},
    }


def render_all(ctx) -> list[RenderedFile]:
    env = _env()
    prefix = ctx["prefix"]
    out = [RenderedFile(ctx["common_header"], env.get_template("common.h.jinja").render(**ctx))]
    for pr in ctx["precisions"]:
        out.append(RenderedFile(pr["header"], env.get_template("library.h.jinja").render(**ctx, pr=pr)))
        out.append(RenderedFile(pr["source"], env.get_template("library.c.jinja").render(**ctx, pr=pr)))
        out.append(RenderedFile(pr["ws_source"], env.get_template("library_ws.c.jinja").render(**ctx, pr=pr)))
    out.append(RenderedFile(f"{prefix}_plant.h", env.get_template("plant.h.jinja").render(**ctx)))
    out.append(RenderedFile(f"{prefix}_meta.json", env.get_template("meta.json.jinja").render(**ctx)))
    out.append(RenderedFile(f"{CASADI_DIR}/{prefix}_casadi.c",
                            env.get_template("casadi_external.c.jinja").render(**ctx)))
    # the folder builds on its own: CMake package and pkg-config file
    pkg = {**ctx, "cmake_sources": [f for pr in ctx["precisions"] for f in (pr["source"], pr["ws_source"])]
           + [f"{prefix}_batch.c"],
           "cmake_headers": [ctx["common_header"], *(pr["header"] for pr in ctx["precisions"]), f"{prefix}_batch.h"]}
    out.append(RenderedFile("CMakeLists.txt", env.get_template("cmake_lists.txt.jinja").render(**pkg)))
    out.append(RenderedFile(f"{prefix}.pc.in", env.get_template("pc.in.jinja").render(**pkg)))
    out.append(RenderedFile(f"{prefix}Config.cmake.in", env.get_template("config.cmake.in.jinja").render(**pkg)))
    return out
