"""A C call table over every exported function of a generated library.

The table is written from the mechanism's ``<p>_meta.json`` ("functions",
"precisions"), never typed: one C thunk per (function, precision, form),
all with the same signature, so that Python drives every function of both
the double and the single-precision library, flat, validated-model and
bounded-stack (workspace) form, through one ctypes prototype::

    int thunk(const double *p, int mode, const double *in, double *out,
              int null_arg, int *errno_after);

``in`` holds the inputs after p and mode, in the meta's argument order and
concatenated (a scalar such as phi takes one slot); ``out`` the outputs,
likewise.  The float thunks round ``p`` and ``in`` to float before the call
and widen the outputs after it, which is exact.  ``null_arg`` is the index
(in the meta's argument list) of a pointer argument to pass as NULL, or -1;
index 0 is p in the flat form and the model in the model and workspace
forms; NULL_WORKSPACE passes the workspace form a NULL workspace.

errno is set to 0 in C immediately before the call (before model_init in the
model form) and read immediately after it, so no Python or ctypes code runs
between the library and the check.
"""

from __future__ import annotations

import ctypes
import hashlib
import json
import os
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from hmgen.codegen import cbuild  # noqa: E402

FORMS = ("flat", "model", "ws")
# null_arg for the workspace form's workspace (it has no flat-signature index)
NULL_WORKSPACE = -2
# Written into every output slot before a call; exactly representable in
# float, so "the output is untouched" survives the float round trip.
SENTINEL = -7.25

_DP = ctypes.POINTER(ctypes.c_double)


@dataclass(frozen=True)
class Arg:
    name: str
    role: str
    length: int  # 0 for a scalar

    @property
    def slots(self) -> int:
        return max(self.length, 1)

    @property
    def pointer(self) -> bool:
        return self.length > 0 or self.role in ("params", "out")


@dataclass(frozen=True)
class Entry:
    """One exported function in one precision and form."""

    function: str  # the meta's name (double, flat), e.g. fivebar_inverse_dynamics
    short: str  # without the prefix: inverse_dynamics
    precision: str  # "double" | "float"
    form: str  # "flat" | "model" | "ws" (model + workspace)
    symbol: str  # the C function the thunk calls
    thunk: str
    args: tuple  # every Arg of the flat signature, meta order
    has_mode: bool

    @property
    def inputs(self) -> tuple:
        return tuple(a for a in self.args if a.role not in ("params", "mode", "out"))

    @property
    def outputs(self) -> tuple:
        return tuple(a for a in self.args if a.role == "out")

    @property
    def n_in(self) -> int:
        return sum(a.slots for a in self.inputs)

    @property
    def n_out(self) -> int:
        return sum(a.slots for a in self.outputs)

    @property
    def key(self) -> tuple:
        return (self.short, self.precision, self.form)


def mechanisms() -> list[str]:
    """The registered mechanisms (codegen.cbuild), generated or not."""
    return list(cbuild.mechanisms())


def is_generated(prefix: str) -> bool:
    return cbuild.paths(prefix).meta.exists()


def load_meta(prefix: str) -> dict:
    return json.loads(cbuild.paths(prefix).meta.read_text(encoding="utf-8"))


def entries(meta: dict) -> list[Entry]:
    """Every (function, precision, form) the meta declares."""
    prefix = meta["prefix"]
    out = []
    for prec, info in sorted(meta["precisions"].items()):
        sfx = info["suffix"]
        for fn in meta["functions"]:
            args = tuple(Arg(a["name"], a["role"], int(a["length"])) for a in fn["args"])
            if args[0].role != "params":
                raise ValueError(f"{fn['name']}: first argument is {args[0].role!r}, the table expects params")
            short = fn["name"][len(prefix) + 1:]
            has_mode = any(a.role == "mode" for a in args)
            for form in FORMS:
                sym = {"flat": fn["name"], "model": fn["model_name"], "ws": fn["ws_name"]}[form] + sfx
                thunk = f"hm_{short}_{prec}_{form}"
                out.append(Entry(fn["name"], short, prec, form, sym, thunk, args, has_mode))
    return out


def _ctype(prec: str) -> str:
    return "double" if prec == "double" else "float"


def _thunk(meta: dict, e: Entry) -> str:
    prefix = meta["prefix"]
    P = prefix.upper()
    info = meta["precisions"][e.precision]
    T = _ctype(e.precision)
    sfx = info["suffix"]
    np_ = int(meta["dimensions"]["np"])
    lines = [f"{P}_API int {e.thunk}(const double *p, int mode, const double *in, double *out, int null_arg, int *err)",
             "{"]
    lines.append(f"    {T} p_[{np_}], out_[{max(e.n_out, 1)}];")
    if e.n_in:
        lines.append(f"    {T} in_[{e.n_in}];")
    if e.form in ("model", "ws"):
        lines.append(f"    {info['model_type']} m;")
    if e.form == "ws":
        lines.append(f"    {info['workspace_type']} ws_;")
    lines += ["    int i, st;",
              "    (void)mode;",
              "    (void)in;",
              f"    for (i = 0; i < {np_}; ++i) p_[i] = ({T})p[i];"]
    if e.n_in:
        lines.append(f"    for (i = 0; i < {e.n_in}; ++i) in_[i] = ({T})in[i];")
    lines.append(f"    for (i = 0; i < {e.n_out}; ++i) out_[i] = ({T})out[i];")
    call, i_in, i_out = [], 0, 0
    for j, a in enumerate(e.args):
        if a.role == "params":
            call.append("(null_arg == 0 ? NULL : p_)" if e.form == "flat" else "(null_arg == 0 ? NULL : &m)")
            if e.form == "ws":
                call.append(f"(null_arg == {NULL_WORKSPACE} ? NULL : &ws_)")
        elif a.role == "mode":
            if e.form == "flat":
                call.append("mode")
        elif a.role == "out":
            call.append(f"(null_arg == {j} ? NULL : out_ + {i_out})")
            i_out += a.slots
        elif a.length == 0:
            call.append(f"in_[{i_in}]")
            i_in += 1
        else:
            call.append(f"(null_arg == {j} ? NULL : in_ + {i_in})")
            i_in += a.slots
    lines.append("    errno = 0;")
    if e.form in ("model", "ws"):
        # The model form is init + call: both are checked for errno.
        lines.append(f"    st = {prefix}_model_init{sfx}(&m, p_, mode);")
        lines.append(f"    if (st == {P}_OK) st = {e.symbol}({', '.join(call)});")
    else:
        lines.append(f"    st = {e.symbol}({', '.join(call)});")
    lines += ["    *err = errno;",
              f"    for (i = 0; i < {e.n_out}; ++i) out[i] = (double)out_[i];",
              "    return st;",
              "}", ""]
    return "\n".join(lines)


def _extras(meta: dict) -> str:
    """Thunks for the two exported functions outside meta's "functions":
    the status message and model_init with NULL arguments."""
    prefix = meta["prefix"]
    P = prefix.upper()
    np_ = int(meta["dimensions"]["np"])
    out = []
    for prec, info in sorted(meta["precisions"].items()):
        T, sfx = _ctype(prec), info["suffix"]
        out.append(f"""{P}_API int hm_status_message_{prec}(int code, int *err)
{{
    const char *s;
    errno = 0;
    s = {prefix}_status_message{sfx}(code);
    *err = errno;
    return s != NULL && s[0] != '\\0';
}}

{P}_API int hm_model_init_{prec}(const double *p, int mode, int null_arg, int *err)
{{
    {T} p_[{np_}];
    {info['model_type']} m;
    int i, st;
    for (i = 0; i < {np_}; ++i) p_[i] = ({T})p[i];
    errno = 0;
    st = {prefix}_model_init{sfx}(null_arg == 0 ? NULL : &m, null_arg == 1 ? NULL : p_, mode);
    *err = errno;
    return st;
}}
""")
    return "\n".join(out)


_BATCH = """
/* n calls of one thunk over rows of P, IN and OUT (central differences need
 * thousands of calls per state; one ctypes call each would dominate). */
typedef int (*hm_thunk)(const double *, int, const double *, double *, int, int *);
{P}_API void hm_batch(hm_thunk f, long n, int np, int nin, int nout, const double *P, const int *modes,
                       const double *IN, double *OUT, int null_arg, int *ST, int *ERR)
{{
    long k;
    for (k = 0; k < n; ++k)
        ST[k] = f(P + k * np, modes[k], IN + k * nin, OUT + k * nout, null_arg, ERR + k);
}}
"""


def thunk_source(meta: dict) -> str:
    headers = sorted(info["header"] for info in meta["precisions"].values())
    head = ["/* Call table written by tests/float/harness.py from "
            f"{meta['prefix']}_meta.json; do not edit. */",
            "#include <errno.h>", "#include <stddef.h>"] + [f'#include "{h}"' for h in headers] + [""]
    return ("\n".join(head) + "\n".join(_thunk(meta, e) for e in entries(meta)) + _extras(meta)
            + _BATCH.format(P=meta["prefix"].upper()))


def exported_symbols(so: Path) -> set[str]:
    """Global function symbols a shared library exports."""
    r = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True, check=True)
    return {ln.split()[-1] for ln in r.stdout.splitlines() if len(ln.split()) == 3 and ln.split()[1] == "T"}


def cache_dir() -> Path:
    """Where compiled call tables are kept between runs (keyed by content)."""
    return Path(tempfile.gettempdir()) / f"hmgen-float-harness-{os.getuid()}"


def cached_shared(tag: str, sources, include: Path, text: dict | None = None,
                  workdir: Path | str | None = None) -> Path:
    """Compile ``sources`` (plus files written from ``text``: {name: C
    source}) into a shared library, once per content.

    A full -O2 build of both precisions takes ~15 s on a busy machine, so the
    library is cached under a hash of everything that goes into it (the
    sources, every .c/.h/.inc of ``include``, the written text, the flags
    and the compiler); any change to generated/ rebuilds."""
    text = text or {}
    h = hashlib.sha256()
    for f in [*map(Path, sources), *sorted(Path(include).glob("*"))]:
        if f.is_file() and f.suffix in (".c", ".h", ".inc"):
            h.update(f.name.encode() + b"\0" + f.read_bytes())
    for name, body in sorted(text.items()):
        h.update(name.encode() + b"\0" + body.encode())
    h.update(repr((cbuild.cc(), cbuild.FLAGS["strict"], cbuild.FLAGS["shared"])).encode())
    digest = h.hexdigest()[:16]
    where = Path(workdir) if workdir is not None else cache_dir()
    so = where / f"lib{tag}-{digest}.so"
    if so.exists():
        return so
    src_dir = where / f"{tag}-{digest}"
    src_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for name, body in text.items():
        (src_dir / name).write_text(body, encoding="utf-8")
        written.append(src_dir / name)
    # Build under a private name and rename, so concurrent runs never load a
    # half-written library.
    tmp = so.with_name(f"{so.name}.{os.getpid()}.tmp")
    cbuild.compile_shared([*sources, *written], tmp, include=[include])
    os.replace(tmp, so)
    return so


def library_sources(meta: dict, gdir: Path) -> list[Path]:
    """The generated translation units of both precisions (each includes
    its .inc bodies)."""
    return [f for _, info in sorted(meta["precisions"].items())
            for f in (gdir / f"{meta['prefix']}{info['suffix']}.c", gdir / f"{meta['prefix']}{info['suffix']}_ws.c")
            if f.exists()]


class Harness:
    """The compiled call table of one mechanism (both precisions)."""

    def __init__(self, prefix: str, workdir: Path | str | None = None, generated: Path | str | None = None):
        self.meta = load_meta(prefix) if generated is None else json.loads(
            (Path(generated) / f"{prefix}_meta.json").read_text(encoding="utf-8"))
        self.prefix = prefix
        self.np = int(self.meta["dimensions"]["np"])
        self.nq = int(self.meta["dimensions"]["nq"])
        self.status = {k: int(v) for k, v in self.meta["status"].items()}
        self.status_name = {v: k for k, v in self.status.items()}
        gdir = Path(generated) if generated is not None else cbuild.paths(prefix).generated
        self.so = cached_shared(f"hm_calls_{prefix}", library_sources(self.meta, gdir), gdir,
                                {f"hm_calls_{prefix}.c": thunk_source(self.meta)}, workdir)
        self.lib = ctypes.CDLL(str(self.so))
        self.entries = {e.key: e for e in entries(self.meta)}
        for e in self.entries.values():
            f = getattr(self.lib, e.thunk)
            f.restype = ctypes.c_int
            f.argtypes = [_DP, ctypes.c_int, _DP, _DP, ctypes.c_int, ctypes.POINTER(ctypes.c_int)]
        self.lib.hm_batch.restype = None
        self.lib.hm_batch.argtypes = [ctypes.c_void_p, ctypes.c_long, ctypes.c_int, ctypes.c_int, ctypes.c_int,
                                      _DP, ctypes.POINTER(ctypes.c_int), _DP, _DP, ctypes.c_int,
                                      ctypes.POINTER(ctypes.c_int), ctypes.POINTER(ctypes.c_int)]
        for prec in self.meta["precisions"]:
            f = getattr(self.lib, f"hm_status_message_{prec}")
            f.restype, f.argtypes = ctypes.c_int, [ctypes.c_int, ctypes.POINTER(ctypes.c_int)]
            f = getattr(self.lib, f"hm_model_init_{prec}")
            f.restype = ctypes.c_int
            f.argtypes = [_DP, ctypes.c_int, ctypes.c_int, ctypes.POINTER(ctypes.c_int)]

    # -------------------------------------------------------------- calls
    def call(self, key, p, mode, inputs, null_arg=-1):
        """(status, out, errno_after) of entry ``key`` = (short, precision, form).

        ``inputs`` is the flat input vector (see :meth:`pack`); ``out`` the
        flat outputs, SENTINEL where the function wrote nothing."""
        e = self.entries[key]
        p = np.ascontiguousarray(p, dtype=np.float64)
        x = np.ascontiguousarray(inputs, dtype=np.float64).ravel()
        if p.size != self.np or x.size != e.n_in:
            raise ValueError(f"{e.symbol}: needs {self.np} parameters and {e.n_in} inputs, got {p.size}, {x.size}")
        if x.size == 0:
            x = np.zeros(1)
        out = np.full(max(e.n_out, 1), SENTINEL)
        err = ctypes.c_int(-1)
        st = getattr(self.lib, e.thunk)(p.ctypes.data_as(_DP), int(mode), x.ctypes.data_as(_DP),
                                        out.ctypes.data_as(_DP), int(null_arg), ctypes.byref(err))
        return int(st), out[:e.n_out], err.value

    def call_batch(self, key, P, modes, X, null_arg=-1):
        """Row-wise :meth:`call`: P (n, np), modes (n,), X (n, n_in) ->
        (statuses (n,), outputs (n, n_out), errno (n,))."""
        e = self.entries[key]
        P = np.ascontiguousarray(np.atleast_2d(P), dtype=np.float64)
        n = P.shape[0]
        X = np.ascontiguousarray(np.reshape(X, (n, e.n_in)), dtype=np.float64)
        if P.shape[1] != self.np:
            raise ValueError(f"{e.symbol}: needs {self.np} parameters per row, got {P.shape[1]}")
        Xc = X if e.n_in else np.zeros((n, 1))
        modes = np.ascontiguousarray(np.broadcast_to(modes, (n,)), dtype=np.intc)
        out = np.full((n, max(e.n_out, 1)), SENTINEL)
        st = np.zeros(n, dtype=np.intc)
        err = np.zeros(n, dtype=np.intc)
        ip = ctypes.POINTER(ctypes.c_int)
        self.lib.hm_batch(ctypes.cast(getattr(self.lib, e.thunk), ctypes.c_void_p), n, self.np, Xc.shape[1],
                          out.shape[1], P.ctypes.data_as(_DP), modes.ctypes.data_as(ip), Xc.ctypes.data_as(_DP),
                          out.ctypes.data_as(_DP), int(null_arg), st.ctypes.data_as(ip), err.ctypes.data_as(ip))
        return st.astype(int), out[:, :e.n_out], err.astype(int)

    def status_message(self, precision, code):
        err = ctypes.c_int(-1)
        ok = getattr(self.lib, f"hm_status_message_{precision}")(int(code), ctypes.byref(err))
        return bool(ok), err.value

    def model_init(self, precision, p, mode, null_arg=-1):
        p = np.ascontiguousarray(p, dtype=np.float64)
        err = ctypes.c_int(-1)
        st = getattr(self.lib, f"hm_model_init_{precision}")(p.ctypes.data_as(_DP), int(mode), int(null_arg),
                                                             ctypes.byref(err))
        return int(st), err.value

    # -------------------------------------------------------------- helpers
    def pack(self, key, values: dict) -> np.ndarray:
        """The flat input vector of ``key`` from {argument name: value}."""
        e = self.entries[key]
        parts = []
        for a in e.inputs:
            if a.name not in values:
                raise KeyError(f"{e.symbol}: no value for argument {a.name!r}")
            v = np.asarray(values[a.name], dtype=np.float64).ravel()
            if v.size != a.slots:
                raise ValueError(f"{e.symbol}: argument {a.name} needs {a.slots} values, got {v.size}")
            parts.append(v)
        return np.concatenate(parts) if parts else np.zeros(0)

    def functions(self):
        """Short names in the meta's order."""
        return [f["name"][len(self.prefix) + 1:] for f in self.meta["functions"]]

    def covered_symbols(self) -> set[str]:
        """Every C symbol the table calls."""
        syms = {e.symbol for e in self.entries.values()}
        for info in self.meta["precisions"].values():
            syms |= {f"{self.prefix}_status_message{info['suffix']}", f"{self.prefix}_model_init{info['suffix']}"}
        return syms
