"""Run CasADi's code generator - the only place that does.

All CasADi bodies go into one translation unit, ``<prefix>_model.c``, with
dense outputs and ``int`` indices.  CasADi writes its own version into the
file; we prepend our banner so the file says what generated it.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import casadi as ca

from .files import write_if_changed

CASADI_OPTIONS = {
    "with_header": True,
    "casadi_int": "int",
    "casadi_real": "double",
    "verbose": False,
}


# CasADi's calling convention hands every body its work arrays and memory
# index (iw, w, mem) whether it uses them or not; -Wextra would reject the
# unused ones.  The pragma is scoped to this translation unit, which holds
# CasADi's output only, so our own layer stays under the full warning set.
_UNUSED_PARAMETER_PRAGMA = """#if defined(__GNUC__)
#pragma GCC diagnostic ignored "-Wunused-parameter"
#endif
"""


def emit(exported, prefix: str, banner: str, out_dir: Path) -> dict:
    """Generate ``<prefix>_model.c/.h`` into ``out_dir``; return work sizes."""
    name = f"{prefix}_model"
    cg = ca.CodeGenerator(f"{name}.c", CASADI_OPTIONS)
    sizes = {"arg": 1, "res": 1, "iw": 1, "w": 1}
    for e in exported:
        f = e.casadi
        cg.add(f)
        sizes["arg"] = max(sizes["arg"], f.sz_arg())
        sizes["res"] = max(sizes["res"], f.sz_res())
        sizes["iw"] = max(sizes["iw"], f.sz_iw())
        sizes["w"] = max(sizes["w"], f.sz_w())
    with tempfile.TemporaryDirectory() as tmp:
        cg.generate(tmp + "/")
        for suffix in (".c", ".h"):
            body = (Path(tmp) / f"{name}{suffix}").read_text(encoding="utf-8")
            pre = _UNUSED_PARAMETER_PRAGMA if suffix == ".c" else ""
            write_if_changed(out_dir / f"{name}{suffix}", banner + pre + body)
    return sizes
