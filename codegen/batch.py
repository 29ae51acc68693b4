"""The vectorised batch API: ``<p>_batch.h``, ``<p>_batch.c``, ``<p>_batch.json``.

One call evaluates a function of the library at n states that share one
parameter vector and one assembly mode, with one status per state.  The
C is the same CasADi body the scalar library runs (``<p>_bodies.inc``),
included into its own translation unit and called from a loop that the
compiler vectorises across states (``#pragma omp simd``, glibc's libmvec
for sin/cos, one clone per x86 ISA chosen at load time); the flags that
turn this on are ``codegen.cbuild.FLAGS["batch"]``, printed into the header.
Without them the same source is a plain C99 loop.

This module only prepares the context; the templates print it.
"""

from __future__ import annotations

import json
from types import MappingProxyType

from . import cbuild
from .render import RenderedFile, _env

# The functions offered in batch form, by their base name.  Each takes
# (p, mode, state inputs..., one output) in the scalar library.
BATCHED = ("inverse_dynamics", "forward_dynamics", "mass_matrix", "regressor")

# The math functions the vector loop may call, each with a SIMD variant in
# glibc's libmvec since 2.22 (sqrt and fabs are instructions).
SIMD_MATH = ("sin", "cos")


def _local(name: str) -> str:
    return {"p": "pl", "sigma": "sg"}.get(name, f"x_{name}")


def _function(f: dict, prefix: str) -> dict:
    inputs = [{"name": a["name"], "length": a["length"]} for a in f["state_args"]]
    if len(f["outputs"]) != 1:
        raise ValueError(f"{f['name']}: the batch form needs exactly one output, got {len(f['outputs'])}")
    out = f["outputs"][0]
    # The scalar statuses after the parameter and mode checks, which the
    # batch runs once for all states.
    per_state = [s for s in f["statuses"] if not s.endswith(("_NULL_POINTER", "_INVALID_MODE", "_INVALID_PARAMETERS"))]
    return {
        "name": f"{prefix}_batch_{f['base']}",
        "model_name": f"{prefix}_batch_model_{f['base']}",
        "run_name": f"run_{f['base']}",
        "scalar": f["name"],
        "base": f["base"],
        "doc": f["doc"],
        "cg_name": f["cg_name"],
        "kind": f["kind"],
        "needs_configuration": f["needs_configuration"],
        "inputs": inputs,
        "output": {"name": out["name"], "length": out["length"]},
        # GCC vectorises interleaved stores in groups of 2^k (or 3) only.
        "chunked": out["length"] & (out["length"] - 1) != 0 and out["length"] != 3,
        "cg_args": [_local(a) for a in f["cg_args"]],
        "work": f["work"],
        "statuses": f["statuses"],
        "state_statuses": per_state,
    }


def context(ctx) -> MappingProxyType:
    """The batch templates' context: the library's context plus ``batch``."""
    d = ctx["double"]
    prefix, P = ctx["prefix"], ctx["P"]
    fns = [_function(f, prefix) for f in d["functions"] if f["base"] in BATCHED]
    missing = sorted(set(BATCHED) - {f["base"] for f in fns})
    if missing:
        raise ValueError(f"{prefix}: no scalar function for the batch form of {missing}")
    flags = cbuild.FLAGS["batch"]
    batch = {
        "header": f"{prefix}_batch.h",
        "source": f"{prefix}_batch.c",
        "json": f"{prefix}_batch.json",
        "guard_macro": f"{P}_BATCH_H",
        "cflags": " ".join(flags),
        "cflags_macro": f"{P}_BATCH_CFLAGS",
        "isa_name": f"{prefix}_batch_isa",
        "simd_math": list(SIMD_MATH),
        "functions": fns,
    }
    batch["meta_json"] = json.dumps({
        "prefix": prefix,
        "generator": list(ctx["banner_lines"]),
        "header": batch["header"],
        "cflags": list(flags),
        "layout": "states interleaved: x[len*i + k] is entry k of state i; matrices column-major per state",
        "isa_function": batch["isa_name"],
        "functions": [{"name": f["name"], "model_name": f["model_name"], "scalar": f["scalar"],
                       "inputs": f["inputs"], "output": f["output"], "statuses": f["statuses"]} for f in fns],
    }, indent=2, sort_keys=True)
    return MappingProxyType({**ctx, "batch": batch})


def render_all(ctx) -> list[RenderedFile]:
    bctx = context(ctx)
    env = _env()
    b = bctx["batch"]
    pr = bctx["double"]
    return [RenderedFile(b[kind], env.get_template(f"batch.{ext}.jinja").render(**bctx, pr=pr))
            for kind, ext in (("header", "h"), ("source", "c"), ("json", "json"))]
