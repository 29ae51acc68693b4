"""Write the measurement firmware's call table from the libraries' meta files.

One C wrapper per exported function and per case (a valid state; a
configuration where the loop cannot close), with every argument a static
constant so the wrapper adds only argument set-up to what is measured, and
every output a static buffer so it adds nothing to the measured stack.
Each function is measured in its flat form and in its bounded-stack form
(``<p>_ws_<name>``, with a model set up once by ``bench_setup`` and one
static workspace per library), so the table gives both stacks.

The arguments come from the contract (``<p>_meta.json``: each argument's C
type, role and length), so a float library (``const float *``) or a new
function needs no edit here.

Usage::

    python embedded/gen_calls.py [--precision double|float] \
        --out build/embedded/bench_calls_f64.c generated/fivebar/fivebar_meta.json [...]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import re
import tomllib
from dataclasses import dataclass

REPO = Path(__file__).resolve().parent.parent
TABLE1 = REPO / "params" / "table1.toml"

# A valid state near the paper's path (q1 = pi/8 at t = 0), away from the
# singularity, with non-zero velocities and accelerations so no term of the
# dynamics vanishes.
STATE = {"q": (0.39269908169872414, 0.2), "q_des": (0.40, 0.19)}
OTHER_STATE = (1.5, -0.7)  # any other state argument (velocities, accelerations, torques)
GAIN = (100.0, 200.0)
PHI = 0.2
# The step length of a step function (its other phi-role argument): one 1 kHz
# control period; phi's 0.2 s would be a step no controller takes, whose
# stages wander far enough for sinf's large-argument reduction to dominate.
STEP_H = 1e-3
MODE = 1

# Couplers shortened to 0.15 m: at q = (pi, 0) the crank tips are
# L1 + L5 + L2 = 0.43 m apart, more than L3 + L4 = 0.3 m, so the loop cannot
# close and the closed form would take the square root of a negative number.
UNCLOSED_OVERRIDES = {"L3": 0.15, "L4": 0.15, "Lc3": 0.075, "Lc4": 0.075}
UNCLOSED_Q = (math.pi, 0.0)


class MetaError(ValueError):
    """A meta file lacks what the call table needs."""


def _real(ctype: str, where: str) -> str:
    for base in ("double", "float"):
        if base in ctype.split():
            return base
    if ctype.strip() == "int":
        return "int"
    raise MetaError(f"{where}: unsupported ctype {ctype!r}")


def _literal(x: float, real: str) -> str:
    text = repr(float(x))
    if "e" not in text and "." not in text and "inf" not in text:
        text += ".0"
    return text + ("f" if real == "float" else "")


def _array(name: str, real: str, values) -> str:
    body = ", ".join(_literal(v, real) for v in values)
    return f"static const {real} {name}[{len(values)}] = {{{body}}};"


def _table_values(meta: dict, doc: dict, where: str) -> list[float]:
    """p in the meta's order from a parameter file: a top-level key named
    after the parameter, or (the older layout) [link.<n>].<field> for the
    name <field><n>."""
    out = []
    for par in meta["parameters"]:
        name = par["name"]
        m = re.fullmatch(r"([A-Za-z]+)(\d+)", name)
        try:
            out.append(float(doc[name] if name in doc else doc["link"][m.group(2)][m.group(1)]))
        except (KeyError, TypeError, AttributeError) as exc:
            raise MetaError(f"{where}: parameter {name!r} not found in {TABLE1}") from exc
    return out


def _param_vector(meta: dict, doc: dict, overrides: dict[str, float], where: str) -> list[float]:
    names = [p["name"] for p in meta["parameters"]]
    out = _table_values(meta, doc, where)
    for key, value in overrides.items():
        if key not in names:
            raise MetaError(f"{where}: parameter {key!r} not in the meta's parameter list")
        out[names.index(key)] = value
    return out


@dataclass(frozen=True)
class Library:
    path: Path
    meta: dict
    real: str    # "double" | "float": replaces double in the meta's C types
    suffix: str  # appended to every function name ("" | "_f32")
    header: str


def libraries(metas: list[tuple[Path, dict]], wanted: tuple[str, ...] = ("double", "float")) -> list[Library]:
    """One entry per precision a meta file describes ("precisions"; a meta
    without it describes one double library with the header <p>.h)."""
    out = []
    for path, meta in metas:
        precisions = meta.get("precisions")
        if precisions is None:
            out.append(Library(path, meta, "double", "", path.name[: -len("_meta.json")] + ".h"))
            continue
        for real in wanted:
            if real in precisions:
                pr = precisions[real]
                out.append(Library(path, meta, real, pr["suffix"], pr["header"]))
    return out


def _ik_inputs(meta: dict, p, fname: str) -> dict:
    """Inverse-kinematics inputs at STATE's own output point (the reference's
    geometry, as the gate reads it): target, branch signs, the CV angle."""
    ik = meta.get("inverse_kinematics", {})
    if not ik.get("available"):
        return {}
    import sys
    sys.path.insert(0, str(REPO))
    from hmgen.verify.gate import ik_geometry, servo_inputs
    from hmgen.verify.reference import Reference

    X, chains = ik_geometry(Reference(meta), p, MODE, STATE["q"])
    br = tuple(c["branch"] for c in chains)
    short = fname.removeprefix(meta["prefix"] + "_")
    if short in ik["servo_functions"]:
        return {"target": tuple(X), **{k: tuple(v) for k, v in servo_inputs(meta, short, br, STATE["q"]).items()}}
    return {"target": tuple(X), "branch": br}


def render(metas: list[tuple[Path, dict]], wanted: tuple[str, ...] = ("double", "float")) -> str:
    table1 = tomllib.loads(TABLE1.read_text())
    lines = [
        "/* Written by embedded/gen_calls.py from " + ", ".join(str(m[0].name) for m in metas) + "; do not edit. */",
        '#include "bench.h"',
    ]
    lines += [f'#include "{lib.header}"' for lib in libraries(metas, wanted)]
    lines.append("")
    constants: dict[str, str] = {}
    wrappers: list[str] = []
    entries: list[str] = []
    setup: list[str] = []
    not_assembled = None

    def const(real: str, tag: str, values) -> str:
        name = f"{tag}_{real.upper()}"
        if name not in constants:
            constants[name] = _array(name, real, values)
        return name

    for lib in libraries(metas, wanted):
        path, meta, where = lib.path, lib.meta, f"{lib.path} ({lib.real})"
        code = meta.get("status", {}).get("ERR_NOT_ASSEMBLED")
        if code is None:
            raise MetaError(f"{where}: status table has no ERR_NOT_ASSEMBLED")
        if not_assembled not in (None, code):
            raise MetaError(f"{where}: ERR_NOT_ASSEMBLED differs between libraries")
        not_assembled = code
        p_valid = _param_vector(meta, table1, {}, where)
        p_unclosed = _param_vector(meta, table1, UNCLOSED_OVERRIDES, where)
        pr = meta["precisions"][lib.real]
        tag = f"{meta['prefix'].upper()}{lib.suffix.upper()}"
        workspace = f"WS_{tag}"
        wrappers.append(f"static {pr['workspace_type']} {workspace};")
        models = {}
        for case, pvals in (("valid", p_valid), ("unclosed", p_unclosed)):
            models[case] = f"MODEL_{case.upper()}_{tag}"
            wrappers.append(f"static {pr['model_type']} {models[case]};")
            setup.append(f"    if ({meta['prefix']}_model_init{lib.suffix}(&{models[case]}, "
                         f"{const(lib.real, 'P_' + case.upper(), pvals)}, {MODE}) != 0) return 1;")
        for fn, form in [(fn, form) for fn in meta["functions"] for form in ("flat", "ws")]:
            name = (fn["name"] if form == "flat" else fn["ws_name"]) + lib.suffix
            # a configuration input (q, or the RK4 state x) can be made not to close
            has_state = any(a["role"] == "state" and a["name"] in ("q", "x") for a in fn["args"])
            ik_vals = _ik_inputs(meta, p_valid, fn["name"])
            for case in ("valid", "unclosed"):
                if case == "unclosed" and not has_state:
                    continue
                args = []
                for a in fn["args"]:
                    real, role, aname = _real(a["ctype"], f"{where}: {name}.{a['name']}"), a["role"], a["name"]
                    if real == "double":
                        real = lib.real
                    if role == "params" and form == "ws":
                        args += [f"&{models[case]}", f"&{workspace}"]
                    elif role == "params":
                        args.append(const(real, "P_" + case.upper(), p_valid if case == "valid" else p_unclosed))
                    elif role == "mode" and form == "ws":
                        continue  # the model holds the mode
                    elif role == "mode":
                        args.append(str(MODE))
                    elif role == "state":
                        if case == "unclosed" and aname == "q":
                            vals = UNCLOSED_Q
                        elif case == "unclosed" and aname == "x":
                            vals = UNCLOSED_Q + (0.0,) * len(UNCLOSED_Q)
                        elif aname in ik_vals:
                            vals = ik_vals[aname]
                        elif aname == "x":  # the RK4 state [q, dq]
                            vals = STATE["q"] + OTHER_STATE
                        elif aname in STATE:
                            vals = STATE[aname]
                        else:  # velocities, torques, forces, a parameter estimate: sized by the meta
                            vals = tuple(OTHER_STATE[i % len(OTHER_STATE)] for i in range(a["length"]))
                        tag = {"q": "Q", "q_des": "Q_DES"}.get(aname, f"OTHER{len(vals)}")
                        if case == "unclosed" and aname in ("q", "x"):
                            tag = f"{aname.upper()}_UNCLOSED"
                        elif aname == "x" or aname in ik_vals:  # constants are shared by tag: make it unique
                            tag = f"{aname.upper()}_{fn['name'].upper()}"
                        if a["length"] != len(vals):
                            raise MetaError(f"{where}: {name}.{aname} has length {a['length']}, expected {len(vals)}")
                        args.append(const(real, tag, vals))
                    elif role == "gain":
                        gains = tuple(GAIN[i % len(GAIN)] for i in range(a["length"]))
                        args.append(const(real, f"GAIN{a['length']}", gains))
                    elif role == "phi":
                        args.append(_literal(STEP_H if aname == "h" else PHI, real))
                    elif role == "out":
                        buf = f"out_{name}_{aname}"
                        wrappers.append(f"static {real} {buf}[{a['length']}];")
                        args.append(buf)
                    else:
                        raise MetaError(f"{where}: {name}.{aname}: unknown role {role!r}")
                wrappers.append(f"static int {case}_{name}(void) {{ return {name}({', '.join(args)}); }}")
            unclosed = f"unclosed_{name}" if has_state else "0"
            entries.append(f'    {{"{name}", valid_{name}, {unclosed}}},')
    lines += list(constants.values()) + [""] + wrappers + [""]
    lines += ["int bench_setup(void)", "{"] + setup + ["    return 0;", "}", ""]
    lines.append("const bench_entry bench_entries[] = {")
    lines += entries
    lines.append("};")
    lines.append(f"const int bench_count = {len(entries)};")
    lines.append(f"const int bench_not_assembled = {not_assembled};")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--precision", choices=("double", "float"), action="append",
                    help="only this precision's library (repeatable; default: both)")
    ap.add_argument("meta", nargs="+", type=Path)
    args = ap.parse_args(argv)
    try:
        metas = [(m, json.loads(m.read_text())) for m in args.meta]
        text = render(metas, tuple(args.precision or ("double", "float")))
    except (OSError, json.JSONDecodeError, KeyError, MetaError) as exc:
        print(f"gen_calls: {exc}", file=sys.stderr)
        return 2
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
