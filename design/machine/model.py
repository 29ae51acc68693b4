"""The derived model's CasADi Functions the co-design needs, cached on disk.

``codegen.casadi_model.casadi_model`` derives the mechanism (SymPy, ~15 s
for the five-bar, ~30 s for the seven-bar).  The few Functions used here are
serialised (CasADi's own format) under ``$HMGEN_CACHE`` if set, else in
the checkout's ``build/cache`` (``hmgen.codegen.cbuild.BUILD / "cache"``)
when running from a repository, and in ``~/.cache/hmgen`` only in an
installed package; keyed by a hash of the mechanism registry's sources,
the derivation and the code generation (derive/, codegen/) and the CasADi
version, so a changed description is derived again, never read stale.  A
cache file that cannot be read (truncated, corrupted) is derived and
written again, never a crash.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import casadi as ca

from hmgen.codegen import cbuild

#: short name -> what it is used for
NEEDED = ("inverse_dynamics", "output_kinematics", "dependent_angles", "mass_matrix", "output_force")


@dataclass(frozen=True)
class Model:
    mechanism: str
    nq: int
    nmodes: int
    functions: dict     # short name -> casadi.Function (no guard)
    guard: ca.Function  # (p, sigma, q) -> (q_dep, guard): closure margins then singularity measure
    meta: dict

    def f(self, name: str) -> ca.Function:
        return self.functions[name]

    def sigma(self, mode: int) -> list[float]:
        if self.nmodes == 1:
            return [float(mode)]
        return [-1.0 if (mode >> j) & 1 else 1.0 for j in range(self.nmodes)]


def _key(mechanism: str) -> str:
    h = hashlib.sha256()
    h.update(ca.__version__.encode())
    h.update(mechanism.encode())
    for top in ("derive", "codegen"):
        for f in sorted((cbuild.REPO / top).rglob("*.py")):
            h.update(f.relative_to(cbuild.REPO).as_posix().encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:16]


def cache_dir() -> Path:
    """Where the Functions are cached (see the module docstring)."""
    import hmgen

    env = os.environ.get("HMGEN_CACHE")
    if env:
        root = Path(env)
    elif hmgen.INSTALLED:
        root = Path.home() / ".cache" / "hmgen"
    else:
        root = cbuild.BUILD / "cache"
    return root / "design_machine"


def _read(d: Path, names) -> dict | None:
    """The cached Functions, or None when one is missing or unreadable (then they are derived again)."""
    fs = {}
    for n in names:
        f = d / f"{n}.casadi"
        if not f.is_file():
            return None
        try:
            fs[n] = ca.Function.load(str(f))
        except Exception:  # noqa: BLE001 - a truncated or corrupted file: derive again
            return None
    return fs


@lru_cache(maxsize=None)
def load_model(mechanism: str) -> Model:
    """The Functions of ``mechanism`` (derived once, then read from the cache)."""
    from hmgen.runtime.binding import load_meta

    meta = load_meta(cbuild.paths(mechanism).meta)
    d = cache_dir() / f"{mechanism}-{_key(mechanism)}"
    names = (*NEEDED, "guard")
    fs = _read(d, names)
    if fs is None:
        from hmgen.codegen.casadi_model import casadi_model

        m = casadi_model(mechanism)
        fs = {n: m.function(n) for n in NEEDED}
        fs["guard"] = m.raw("dependent_angles")
        d.mkdir(parents=True, exist_ok=True)
        for n, f in fs.items():
            tmp = d / f"{n}.casadi.{os.getpid()}.tmp"
            f.save(str(tmp))
            os.replace(tmp, d / f"{n}.casadi")
    guard = fs.pop("guard")
    return Model(mechanism, int(meta["nq"]), len(meta["mechanism"]["mode"]["symbols"]), fs, guard, meta)
