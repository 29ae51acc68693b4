"""Every text file of an FMU, rendered by Jinja2 from one prepared context.

The templates (``fmi/templates/<output>.jinja``) only print: each value is
decided here, from the :class:`~hmgen.fmi.variables.Layout` and the meta.
"""

from __future__ import annotations

import hashlib
import json
import uuid
from dataclasses import dataclass
from pathlib import Path

import jinja2

from . import units as U
from .variables import Layout

TEMPLATES = Path(__file__).resolve().parent / "templates"

# The C core's slot kinds (fmi/csrc/hmfmu.h).
_C_KIND = {k: f"HMFMU_{k}" for k in ("PARAMETER", "STATE", "INPUT", "OUTPUT", "DERIVATIVE")}

LOG_CATEGORIES = ({"name": "logStatusError", "description": "refusals: the library's status message, or the "
                                                             "variable or parameter refused"},
                  {"name": "logAll", "description": "everything else (with debug logging on)"})

# A fixed namespace so the same FMU content always gets the same GUID.
_TOKEN_NAMESPACE = uuid.UUID("6b1f3c1e-8a63-4c43-9d0e-5a1f7e0c2b9d")


@dataclass(frozen=True)
class Identity:
    """What names one FMU."""

    identifier: str          # modelIdentifier: the binary's and the sources' name
    fmi_version: int         # 2 or 3
    has_me: bool
    has_cs: bool
    description: str
    generation_tool: str
    banner: str              # first comment line of the rendered C
    meta_name: str           # the meta.json the layout came from
    plant_header: str        # the generated <p>_plant.h
    cg_function: str | None  # the CasADi external giving the singularity measure (plant only)
    stop_time: float
    step_size: float


def _env() -> jinja2.Environment:
    return jinja2.Environment(loader=jinja2.FileSystemLoader(str(TEMPLATES)), undefined=jinja2.StrictUndefined,
                              keep_trailing_newline=True, trim_blocks=True, lstrip_blocks=True,
                              autoescape=jinja2.select_autoescape(enabled_extensions=("xml.jinja",),
                                                                  default_for_string=False, default=False))


def _variables(layout: Layout) -> list[dict]:
    index = {v.name: i + 1 for i, v in enumerate(layout.variables)}
    vr = {v.name: v.vr for v in layout.variables}
    out = []
    for i, v in enumerate(layout.variables):
        out.append({
            "name": v.name, "vr": v.vr, "index": i + 1, "description": v.description,
            "causality": v.causality, "variability": v.variability, "initial": v.initial,
            "unit": v.unit, "start_text": v.start_text,
            "fmi2_type": "Real" if v.type == "real" else "Integer",
            "fmi3_type": "Float64" if v.type == "real" else "Int32",
            "derivative_index": index[v.derivative_of] if v.derivative_of else None,
            "derivative_vr": vr[v.derivative_of] if v.derivative_of else None,
            "c_kind": _C_KIND[v.kind],
            "c_start": v.start_text if v.start is not None else "0.0",
        })
    return out


def context(layout: Layout, ident: Identity, c_sources: list[str], token: str) -> dict:
    variables = _variables(layout)
    by_name = {v["name"]: v for v in variables}
    outputs = [v for v in variables if v["causality"] == "output"]
    derivs = [by_name[n] for n in layout.derivatives]
    initial_unknowns = sorted([v for v in outputs if v["initial"] == "calculated"] +
                              [v for v in derivs if v["initial"] == "calculated"], key=lambda v: v["index"])
    reals = [v for v in variables if v["fmi2_type"] == "Real"]
    ints = [v for v in variables if v["fmi2_type"] == "Integer"]
    name_macros = []
    if ident.cg_function:
        name_macros = [("CG_FN", ident.cg_function), ("CG_SPARSITY_OUT", f"{ident.cg_function}_sparsity_out"),
                       ("CG_WORK", f"{ident.cg_function}_work")]
    return {
        "model_name": ident.identifier, "identifier": ident.identifier, "token": token,
        "description": ident.description, "generation_tool": ident.generation_tool,
        "has_me": ident.has_me, "has_cs": ident.has_cs, "c_sources": c_sources,
        "units": U.definitions(layout.units), "log_categories": LOG_CATEGORIES,
        "stop_time": repr(float(ident.stop_time)), "step_size": repr(float(ident.step_size)),
        "variables": variables,
        "outputs": [v["index"] for v in outputs], "derivatives": [v["index"] for v in derivs],
        "initial_unknowns": [v["index"] for v in initial_unknowns],
        "outputs_vr": [v["vr"] for v in outputs], "derivatives_vr": [v["vr"] for v in derivs],
        "initial_unknowns_vr": [v["vr"] for v in initial_unknowns],
        "time_vr": len(variables),
        # the C configuration
        "banner": ident.banner, "meta_name": ident.meta_name, "plant_header": ident.plant_header,
        "nreal": len(reals), "nint": len(ints), "reals": reals, "ints": ints,
        "blocks": sorted(layout.blocks.items(), key=lambda kv: (kv[1], kv[0])),
        "int_slots": sorted(layout.int_slots.items(), key=lambda kv: kv[1]),
        "macros": sorted(layout.macros.items()), "name_macros": name_macros,
        "state_vrs": [by_name[n]["vr"] for n in layout.states],
        "derivative_vrs": [v["vr"] for v in derivs],
    }


def render_all(layout: Layout, ident: Identity, c_sources: list[str]) -> dict[str, str]:
    """``{path inside the FMU: text}`` for every rendered file.

    The GUID (FMI 3: instantiation token) is a hash of everything else the
    files say, so it changes exactly when the FMU's interface or sources do."""
    env = _env()
    md = f"fmi{ident.fmi_version}_modelDescription.xml.jinja"

    def files(token: str) -> dict[str, str]:
        ctx = context(layout, ident, c_sources, token)
        out = {"modelDescription.xml": env.get_template(md).render(ctx),
               "sources/hmfmu_config.h": env.get_template("hmfmu_config.h.jinja").render(ctx)}
        if ident.fmi_version == 3:
            out["sources/buildDescription.xml"] = env.get_template("buildDescription.xml.jinja").render(ctx)
        return out

    draft = files("{TOKEN}")
    digest = hashlib.sha256(json.dumps(draft, sort_keys=True).encode()).hexdigest()
    return files("{" + str(uuid.uuid5(_TOKEN_NAMESPACE, digest)) + "}")
