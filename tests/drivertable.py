"""Write the C harnesses' function table from a library's ``<p>_meta.json``.

The sanitizer driver, the fuzz harness and the thread test are written once,
against the names this header defines (``DRV_*``), and work for any
generated mechanism: which functions exist, their arguments in call order,
each argument's role and length, the parameter roles and the status codes
all come from meta.json, never from a table typed into the C.

    python3 -m tests.drivertable META.json OUT.h [--params FILE.toml ...]

Each function is reached through a generated wrapper with one signature,
``int (const double *const in[], int mode, double phi, double *out)``, whose
body calls the real function with its arguments in meta order; a meta that
misdescribes a signature therefore fails to compile under the strict flags.
Input buffers are shared between functions by argument name (both
parameter vectors, ``p`` and ``p_hat``, are the one buffer ``p``).

Parameter sets (``DRV_PARAM_SETS``) are the given parameter files whose
``mechanism`` key names this library, and otherwise two deterministic sets
drawn from the parameter roles (``role_parameter_sets``).

Standard library only: make runs it before the virtual environment exists.
"""

from __future__ import annotations

import argparse
import json
import random
import sys
import tomllib
from pathlib import Path

ROLES_IN = ("params", "state", "gain")
PARAM_ROLES = ("length", "offset", "mass", "inertia", "gravity")


class MetaError(ValueError):
    """meta.json does not describe a function the way the harnesses need."""


def load(path) -> dict:
    """meta.json as a dict; a meta from before the contract (no "prefix")
    gets the prefix its file name carries, ``<p>_meta.json``."""
    meta = json.loads(Path(path).read_text(encoding="utf-8"))
    meta.setdefault("prefix", Path(path).name.removesuffix("_meta.json"))
    return meta


def functions(meta: dict) -> list[dict]:
    """[{name, short, args, inputs: [(buffer, role, length)], has_mode,
    has_phi, outs: [(name, length)], n_out}] in meta order; raises
    MetaError on a function without an output or with an unknown role."""
    prefix = meta["prefix"]
    out = []
    for fn in meta["functions"]:
        name = fn["name"]
        inputs, outs, has_mode, has_phi = [], [], False, False
        for a in fn["args"]:
            role = a["role"]
            if role in ROLES_IN:
                inputs.append(("p" if role == "params" else a["name"], role, int(a["length"])))
            elif role == "mode":
                has_mode = True
            elif role == "phi":
                has_phi = True
            elif role == "out":
                outs.append((a["name"], int(a["length"])))
            else:
                raise MetaError(f"{name}: argument {a['name']!r} has unknown role {role!r}")
        if not outs:
            raise MetaError(f"{name}: meta lists no output argument")
        for o, n in outs:
            if n < 1:
                raise MetaError(f"{name}: output {o!r} has length {n}")
        short = name[len(prefix) + 1:] if name.startswith(prefix + "_") else name
        if "statuses" in fn:
            statuses = list(fn["statuses"])
        else:  # a meta from before per-function statuses: the rules of that time
            statuses = [k for k in meta["status"] if (k not in ("ERR_NOT_ASSEMBLED", "ERR_SINGULAR") or has_mode)
                        and (k != "ERR_SINGULAR_INERTIA" or short == "forward_dynamics")]
        unknown = [k for k in statuses if k not in meta["status"]]
        if unknown:
            raise MetaError(f"{name}: documented statuses {unknown} are not in the meta's status table")
        out.append({"name": name, "short": short, "args": fn["args"], "inputs": inputs, "statuses": statuses,
                    "has_mode": has_mode, "has_phi": has_phi, "outs": outs, "n_out": sum(n for _, n in outs)})
    return out


def buffers(fns) -> list[tuple[str, str, int]]:
    """Distinct input buffers (name, role, length), first use order; raises
    MetaError if one name is used with two lengths or roles."""
    seen: dict[str, tuple[str, int]] = {}
    order = []
    for f in fns:
        for b, role, n in f["inputs"]:
            if b in seen and seen[b] != (role, n):
                raise MetaError(f"{f['name']}: input {b!r} is {role}[{n}] here but {seen[b]} elsewhere")
            if b not in seen:
                seen[b] = (role, n)
                order.append(b)
    return [(b, *seen[b]) for b in order]


def role_parameter_sets(meta: dict, n: int = 2, seed: int = 1) -> list[list[float]]:
    """Deterministic, physically valid parameter sets from the roles alone
    (for a mechanism without a parameter file): lengths 0.15..0.45 m,
    offsets a fraction of 0.3 m, masses 0.2..2 kg, inertias 1e-4..1e-2
    kg m^2, gravity 9.81.  They need not assemble everywhere: the harnesses
    keep the states the library assembles."""
    rng = random.Random(seed)
    draw = {"length": lambda: rng.uniform(0.15, 0.45), "offset": lambda: rng.uniform(0.0, 0.15),
            "mass": lambda: rng.uniform(0.2, 2.0), "inertia": lambda: rng.uniform(1e-4, 1e-2),
            "gravity": lambda: 9.81}
    return [[draw[prm["role"]]() for prm in meta["parameters"]] for _ in range(n)]


def parameter_sets(meta: dict, files=()) -> list[tuple[str, list[float]]]:
    """[(label, p)] from the parameter files for this mechanism (keys = the
    meta's parameter names; a missing or extra key is an error naming it),
    else from the roles."""
    names = [prm["name"] for prm in meta["parameters"]]
    sets = []
    for f in files:
        data = tomllib.loads(Path(f).read_text(encoding="utf-8"))
        if data.get("mechanism") != meta["prefix"]:
            continue  # another machine's file (the key is required, as in verify.parameters)
        keys = {k for k in data if k != "mechanism"}
        missing, extra = [k for k in names if k not in keys], sorted(keys - set(names))
        if missing or extra:
            raise MetaError(f"{f}: missing parameters {missing}, unknown keys {extra}")
        sets.append((Path(f).stem, [float(data[k]) for k in names]))
    if not sets:
        sets = [(f"roles{i}", p) for i, p in enumerate(role_parameter_sets(meta))]
    return sets


def _c_list(values, fmt="{}") -> str:
    return "{" + ", ".join(fmt.format(v) for v in values) + "}"


def render(meta: dict, param_files=()) -> str:
    """The driver-table header text for this meta."""
    prefix = meta["prefix"]
    P = prefix.upper()
    fns = functions(meta)
    bufs = buffers(fns)
    bindex = {b: i for i, (b, _, _) in enumerate(bufs)}
    dims = meta.get("dimensions") or {"nq": meta["nq"], "np": meta["np"], "ntheta": meta["ntheta"],
                                      "ndep": len(meta["q_dep"])}
    np_ = int(dims["np"])
    sets = parameter_sets(meta, param_files)
    # A meta from before the contract has no "coordinates": its machines had angles only.
    kinds = {c["name"]: c["kind"] for c in meta.get("coordinates", [])}
    q_kinds = [kinds.get(n, "angle") for n in meta["q_ind"]]
    max_in = max(len(f["inputs"]) for f in fns)
    max_out = max(f["n_out"] for f in fns)
    max_outs = max(len(f["outs"]) for f in fns)
    max_buf = max(n for _, _, n in bufs)
    status = meta["status"]
    if sorted(-int(c) for c in status.values()) != list(range(len(status))):
        raise MetaError(f"status codes {sorted(status.values())} are not 0, -1, ..., -{len(status) - 1}")
    L = [f"/* Generated by tests/drivertable.py from {prefix}_meta.json; do not edit. */",
         f"#ifndef DRV_TABLE_{P}_H", f"#define DRV_TABLE_{P}_H", "", f'#include "{prefix}.h"', "",
         f'#define DRV_PREFIX "{prefix}"',
         f"#define DRV_NQ {int(dims['nq'])}", f"#define DRV_NDEP {int(dims['ndep'])}",
         f"#define DRV_NP {np_}", f"#define DRV_NTHETA {int(dims['ntheta'])}",
         f"#define DRV_N_FUNC {len(fns)}", f"#define DRV_N_BUF {len(bufs)}",
         f"#define DRV_MAX_IN {max_in}", f"#define DRV_MAX_OUT {max_out}", f"#define DRV_MAX_OUTS {max_outs}", f"#define DRV_MAX_BUF {max_buf}",
         f"#define DRV_N_PARAM_SETS {len(sets)}", "",
         "/* The meta and the header must agree (a mismatch is a compile error). */"]
    for d in ("NQ", "NDEP", "NP", "NTHETA"):
        L += [f"#ifdef {P}_{d}", f"typedef char drv_meta_{d.lower()}_matches_header[DRV_{d} == {P}_{d} ? 1 : -1];",
              "#endif"]
    L += [""]
    # Valid modes: +-1 for one dyad, a bit mask over several ("modes" in the
    # meta; a meta from before it had one dyad).  The invalid ones the
    # harnesses try are the usual suspects minus the valid ones.
    modes = [int(m) for m in meta.get("modes", {"values": [1, -1]})["values"]]
    bad_modes = [m for m in (0, 7, -2, 2, -7, 9, 1 << 20, -(1 << 31), (1 << 31) - 1) if m not in modes]
    L += [f"#define DRV_N_MODES {len(modes)}", "static const int DRV_MODES[DRV_N_MODES] = " + _c_list(modes) + ";",
          f"#define DRV_N_BAD_MODES {len(bad_modes)}",
          "static const int DRV_BAD_MODES[DRV_N_BAD_MODES] = "
          + _c_list([f"({m + 1} - 1)" if m == -(1 << 31) else m for m in bad_modes]) + ";",
          "static inline int drv_mode_valid(int mode) {", "    int i;",
          "    for (i = 0; i < DRV_N_MODES; ++i)", "        if (DRV_MODES[i] == mode) return 1;", "    return 0;", "}", ""]
    L.append(f"#define DRV_STATUS_MESSAGE {prefix}_status_message")
    for key, code in sorted(status.items(), key=lambda kv: -kv[1]):
        L.append(f"#define DRV_{key} {int(code)}")
    L.append(f"#define DRV_N_STATUS {len(status)}")
    L.append("static const char *const DRV_STATUS_NAME[DRV_N_STATUS] = "
             + _c_list([k for k, _ in sorted(status.items(), key=lambda kv: -kv[1])], '"{}"') + ";")
    L += ["", "enum { DRV_ROLE_PARAMS, DRV_ROLE_STATE, DRV_ROLE_GAIN };",
          "enum { " + ", ".join(f"DRV_P_{r.upper()}" for r in PARAM_ROLES) + " };",
          "static const int DRV_PARAM_ROLE[DRV_NP] = "
          + _c_list([f"DRV_P_{prm['role'].upper()}" for prm in meta["parameters"]]) + ";",
          "static const char *const DRV_PARAM_NAME[DRV_NP] = "
          + _c_list([prm["name"] for prm in meta["parameters"]], '"{}"') + ";",
          "/* 1 where an independent coordinate is an angle (enters only through sin, cos). */",
          "static const int DRV_Q_IS_ANGLE[DRV_NQ] = " + _c_list([int(k == "angle") for k in q_kinds]) + ";",
          "static const char *const DRV_PARAM_SET_NAME[DRV_N_PARAM_SETS] = "
          + _c_list([label for label, _ in sets], '"{}"') + ";",
          "static const double DRV_PARAM_SETS[DRV_N_PARAM_SETS][DRV_NP] = {"]
    L += ["    " + _c_list([repr(float(v)) for v in p]) + "," for _, p in sets]
    L += ["};", "",
          "/* Input buffers shared by name across functions. */",
          "static const char *const DRV_BUF_NAME[DRV_N_BUF] = " + _c_list([b for b, _, _ in bufs], '"{}"') + ";",
          "static const int DRV_BUF_ROLE[DRV_N_BUF] = "
          + _c_list([f"DRV_ROLE_{r.upper()}" for _, r, _ in bufs]) + ";",
          "static const int DRV_BUF_LEN[DRV_N_BUF] = " + _c_list([n for _, _, n in bufs]) + ";", "",
          "/* out[o] receives output o; the harnesses treat the outputs, in order,",
          " * as one vector of n_out values. */",
          "typedef int (*drv_call_fn)(const double *const in[], int mode, double phi, double *const out[]);",
          "typedef struct {",
          "    const char *name;          /* exported symbol */",
          "    const char *short_name;    /* without the prefix */",
          "    int has_mode, has_phi;",
          "    int n_in;                  /* pointer inputs, in call order */",
          "    int in[DRV_MAX_IN];        /* their buffer ids */",
          "    const char *in_name[DRV_MAX_IN];",
          "    int n_outs;                /* output arguments */",
          "    const char *out_name[DRV_MAX_OUTS];",
          "    int out_len[DRV_MAX_OUTS];",
          "    int n_out;                 /* total output length */",
          "    drv_call_fn call;",
          "    const char *signature;     /* every argument name, in call order */",
          "    unsigned statuses;         /* documented statuses: bit -status */",
          "} drv_func;", ""]
    for k, f in enumerate(fns):
        args, i, o = [], 0, 0
        for a in f["args"]:
            role = a["role"]
            if role in ROLES_IN:
                args.append(f"in[{i}]")
                i += 1
            elif role == "out":
                args.append(f"out[{o}]")
                o += 1
            else:
                args.append(role)
        unused = [f"(void){v};" for v, used in (("mode", f["has_mode"]), ("phi", f["has_phi"])) if not used]
        L.append(f"static int drv_call_{k}(const double *const in[], int mode, double phi, double *const out[]) {{")
        if unused:
            L.append("    " + " ".join(unused))
        L += [f"    return {f['name']}({', '.join(args)});", "}"]
    L.append("static const drv_func DRV_FUNCS[DRV_N_FUNC] = {")
    for k, f in enumerate(fns):
        ins = [bindex[b] for b, _, _ in f["inputs"]] or [0]
        names = [a["name"] for a in f["args"] if a["role"] in ROLES_IN] or ["-"]
        L.append(f'    {{"{f["name"]}", "{f["short"]}", {int(f["has_mode"])}, {int(f["has_phi"])}, '
                 f'{len(f["inputs"])}, {_c_list(ins)}, {_c_list(names, chr(34) + "{}" + chr(34))}, '
                 f'{len(f["outs"])}, {_c_list([o for o, _ in f["outs"]], chr(34) + "{}" + chr(34))}, '
                 f'{_c_list([n for _, n in f["outs"]])}, {f["n_out"]}, drv_call_{k}, '
                 f'"{" ".join(a["name"] for a in f["args"])}", '
                 f'{hex(sum(1 << -int(status[k]) for k in f["statuses"]))}u}},')
    L += ["};", "",
          "/* Index of the function whose name without the prefix is short_name, or -1. */",
          "static inline int drv_find(const char *short_name) {",
          "    int f, i;",
          "    for (f = 0; f < DRV_N_FUNC; ++f) {",
          "        const char *a = DRV_FUNCS[f].short_name;",
          "        for (i = 0; a[i] && a[i] == short_name[i]; ++i) {}",
          "        if (a[i] == 0 && short_name[i] == 0) return f;",
          "    }",
          "    return -1;",
          "}", "",
          f"#endif /* DRV_TABLE_{P}_H */", ""]
    return "\n".join(L)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python3 -m tests.drivertable", description=__doc__.split("\n\n")[0])
    ap.add_argument("meta", type=Path)
    ap.add_argument("out", type=Path)
    ap.add_argument("--params", type=Path, nargs="*", default=[], help="parameter files (TOML)")
    args = ap.parse_args(argv)
    try:
        text = render(load(args.meta), args.params)
    except (OSError, KeyError, ValueError) as exc:
        print(f"drivertable: {args.meta}: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 2
    args.out.parent.mkdir(parents=True, exist_ok=True)
    # Rewrite only on change so make does not rebuild the harnesses needlessly.
    if not args.out.exists() or args.out.read_text(encoding="utf-8") != text:
        args.out.write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
