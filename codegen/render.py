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

from derive.model import DerivedModel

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
    ("ERR_INVALID_MODE", -4, "assembly mode must be +1 or -1"),
    ("ERR_NOT_ASSEMBLED", -5, "the loop cannot close at this configuration"),
    ("ERR_SINGULAR", -6, "singular configuration: {singularity}"),
    ("ERR_SINGULAR_INERTIA", -7, "the mass matrix is not numerically positive definite"),
    ("ERR_NONFINITE_OUTPUT", -8, "the evaluation produced a non-finite value"),
    ("ERR_INVALID_GAIN", -9, "a gain is negative or phi is negative"),
)

# The singularity measure (|det A34| / (L3 L4) = |sin(q4 - q3)| for the
# five-bar) below this is refused.  Near a
# singularity the problem itself is ill-conditioned: the closed-form angles
# and D lose about 6 eps / s^2 relative accuracy (s the measure; measured
# against 40-digit mpmath by tests/test_roundoff.py).  At s = 1e-4 that is
# ~1e-7, the worst the library will return; closer than that it refuses
# rather than return numbers it cannot vouch for.  (s = 1e-4 is a
# transmission angle of 0.006 deg; no machine should run there.)
SINGULARITY_TOL = 1e-4
# D is refused when det(D) <= tol * prod(diag(D)) (a Hadamard ratio; 1 for
# a diagonal D): below it the solve loses all significant digits.
INERTIA_TOL = 1e-12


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


def context(model: DerivedModel, exported, prefix: str, sizes: dict, banner_lines, op_counts) -> MappingProxyType:
    mech = model.mechanism
    dims = dimensions(model)
    P = prefix.upper()
    params = [
        {"index": i, "name": str(par.symbol), "macro": f"{P}_P_{str(par.symbol).upper()}",
         "role": par.role, "unit": par.unit, "description": par.description}
        for i, par in enumerate(mech.parameters)
    ]
    functions = []
    for e in exported:
        params_arg = next(a.name for a in e.args if a.role == "params")
        cg_args = []
        for name in e.casadi_inputs:
            cg_args.append({"p": params_arg, "sigma": "&sigma"}.get(name, name))
        functions.append({
            "name": e.name,
            "cg_name": e.casadi.name(),
            "doc": e.doc,
            "kind": e.kind,
            "needs_configuration": e.needs_configuration,
            "args": [{"name": a.name, "role": a.role, "length": a.length, "ctype": a.ctype, "doc": a.doc,
                      "decl": _decl(a)} for a in e.args],
            "params_arg": params_arg,
            "mode_arg": "mode" if any(a.role == "mode" for a in e.args) else None,
            "state_args": [{"name": a.name, "length": a.length} for a in e.args if a.role == "state"],
            "gain_args": [{"name": a.name, "length": a.length} for a in e.args if a.role == "gain"],
            "phi_arg": "phi" if any(a.role == "phi" for a in e.args) else None,
            "outputs": [{"name": a.name, "length": a.length} for a in e.outputs],
            "cg_args": cg_args,
            "n_cg_res": e.casadi.n_out(),
            "op_count": op_counts[e.name],
            "plant_macro": f"HMPLANT_{e.name[len(prefix) + 1:].upper()}",
        })
    n_guard = len(model.kinematics.closure_margins) + 1
    ctx = {
        "prefix": prefix,
        "P": P,
        "banner_lines": list(banner_lines),
        "dims": dims.sizes,
        "nq": dims.nq,
        "np": dims.np,
        "ntheta": dims.ntheta,
        "name_macros": [
            {"macro": f"{P}_PARAM_NAMES", "size": f"{P}_NP", "names": _c_strings(dims.param_names)},
            {"macro": f"{P}_THETA_NAMES", "size": f"{P}_NTHETA", "names": _c_strings(dims.theta_names)},
            {"macro": f"{P}_Q_NAMES", "size": f"{P}_NQ", "names": _c_strings(dims.q_names)},
            {"macro": f"{P}_QDEP_NAMES", "size": f"{P}_NDEP", "names": _c_strings(dims.qdep_names)},
        ],
        "coordinates": [{"name": c.name, "kind": c.kind, "unit": c.unit, "independent": c.independent}
                        for c in dims.coordinates],
        "geometry": geometry(mech),
        "n_guard": n_guard,
        "n_margins": n_guard - 1,
        "n_inertia_guard": len(mech.q_ind) + 1,
        "params": params,
        "roles": {r: [p_["index"] for p_ in params if p_["role"] == r]
                  for r in ("length", "offset", "mass", "inertia", "gravity")},
        "theta": [{"name": nm, "expr": str(model.physical(expr))}
                  for nm, expr in zip(model.base.names, model.base.theta_std)],
        "theta_std": [str(expr) for expr in model.base.theta_std],
        "status": [{"name": n, "macro": f"{P}_{n}", "code": c, "message": m.format(singularity=mech.singularity)}
                   for n, c, m in STATUS],
        "functions": functions,
        "sizes": dict(sizes),
        "singularity_tol": repr(SINGULARITY_TOL),
        "inertia_tol": repr(INERTIA_TOL),
        "notes": list(mech.notes),
        "q_ind": [str(q) for q in mech.q_ind],
        "q_dep": [str(q) for q in mech.q_dep],
    }
    ctx["meta_json"] = json.dumps(_meta(ctx), indent=2, sort_keys=True)
    return MappingProxyType(ctx)


def _decl(a) -> str:
    if a.role == "mode":
        return "int mode"
    if a.role == "phi":
        return f"double {a.name}"
    const = "" if a.role == "out" else "const "
    return f"{const}double {a.name}[{a.size}]"


def _c_strings(names) -> str:
    return "{" + ", ".join(json.dumps(n) for n in names) + "}"


def _meta(ctx) -> dict:
    return {
        "prefix": ctx["prefix"],
        "generator": ctx["banner_lines"],
        "dimensions": ctx["dims"],
        # Transitional copies of dimensions[...] for consumers not yet moved.
        "nq": ctx["nq"], "np": ctx["np"], "ntheta": ctx["ntheta"],
        "parameters": [{k: p[k] for k in ("index", "name", "role", "unit", "description")} for p in ctx["params"]],
        "theta": ctx["theta"],
        "status": {s["name"]: s["code"] for s in ctx["status"]},
        "status_messages": {str(s["code"]): s["message"] for s in ctx["status"]},
        "singularity_tol": float(ctx["singularity_tol"]),
        "inertia_tol": float(ctx["inertia_tol"]),
        "functions": [{"name": f["name"], "op_count": f["op_count"],
                       "args": [{"name": a["name"], "ctype": a["ctype"], "role": a["role"], "length": a["length"]}
                                for a in f["args"]]} for f in ctx["functions"]],
        "q_ind": ctx["q_ind"],
        "q_dep": ctx["q_dep"],
        "coordinates": ctx["coordinates"],
        "storage": "column-major, M[i + nrows*j]",
        "notes": ctx["notes"],
        "mechanism": ctx["geometry"],
    }


def render_all(ctx) -> list[RenderedFile]:
    env = _env()
    prefix = ctx["prefix"]
    out = []
    for tmpl, fname in (("library.h.jinja", f"{prefix}.h"), ("library.c.jinja", f"{prefix}.c"),
                        ("plant.h.jinja", f"{prefix}_plant.h"), ("meta.json.jinja", f"{prefix}_meta.json")):
        out.append(RenderedFile(fname, env.get_template(tmpl).render(**ctx)))
    return out
