"""Parameter vectors for the gate: read from files, or drawn around them.

A parameter file (``params/*.toml``) is flat TOML: ``mechanism = "<prefix>"``
and one ``<name> = <number>`` per parameter of the meta.  Unknown, missing
or non-finite entries raise :class:`ParameterFileError` naming the file and
the key.  (sim/params.py reads the same files for the simulator, with its
own geometry warnings; this reader only needs the numbers.)
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np

from .reference import Reference
from .sampling import coordinate_ranges


class ParameterFileError(ValueError):
    """A parameter file does not give exactly the meta's parameters."""


def _read(path: Path) -> dict:
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ParameterFileError(f"{path}: cannot read parameter file: {exc}") from None


def load(path: Path | str, meta: dict) -> np.ndarray:
    """The parameter vector (meta order) that file ``path`` gives."""
    path = Path(path)
    doc = _read(path)
    prefix = meta.get("prefix")
    names = [s["name"] for s in meta["parameters"]]
    mech = doc.get("mechanism", prefix)
    if mech != prefix:
        raise ParameterFileError(f"{path}: mechanism: the file is for {mech!r}, the library is {prefix!r}")
    values: dict[str, float] = {}
    for key, v in doc.items():
        if key == "mechanism":
            continue
        if key not in names:
            raise ParameterFileError(f"{path}: {key}: not a parameter of {prefix} (parameters: {', '.join(names)})")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
            raise ParameterFileError(f"{path}: {key}: must be a finite number, got {v!r}")
        values[key] = float(v)
    missing = [n for n in names if n not in values]
    if missing:
        raise ParameterFileError(f"{path}: missing parameter(s) {', '.join(missing)}")
    return np.array([values[n] for n in names])


def files_for(folder: Path | str, prefix: str) -> list[Path]:
    """The ``*.toml`` files directly in ``folder`` that declare
    ``mechanism = "<prefix>"``, sorted by name."""
    out = []
    for f in sorted(Path(folder).glob("*.toml")):
        try:
            if _read(f).get("mechanism") == prefix:
                out.append(f)
        except ParameterFileError:
            continue
    return out


def roles(meta: dict) -> list[str]:
    return [s["role"] for s in meta["parameters"]]


def assembled_fraction(ref: Reference, p, n=9) -> float:
    """Fraction of an n^nq grid of the independent coordinates (both modes)
    where the loop closes."""
    half = coordinate_ranges(ref, p)
    axes = [np.linspace(-h / 2, h / 2, n, endpoint=False) for h in half]  # one turn per angle
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, ref.nq)
    ok = sum(ref.assembles(p, mode, q) for mode in ref.mode_values for q in grid)
    return ok / (2 * len(grid))


def scaled(rng, meta: dict, p0, spread: float) -> np.ndarray:
    """p0 with lengths and offsets scaled by exp(U(-spread, spread)) (offsets
    may change sign and a zero offset becomes a small one), masses and
    inertias by exp(U(-1, 1)); gravity unchanged."""
    p = np.array(p0, float)
    r = roles(meta)
    typical = float(np.mean([abs(x) for x, ro in zip(p0, r) if ro == "length"] or [1.0]))
    for i, ro in enumerate(r):
        if ro == "length":
            p[i] *= math.exp(rng.uniform(-spread, spread))
        elif ro == "offset":
            p[i] = p[i] * rng.uniform(-0.5, 1.5) if p[i] else rng.uniform(-0.2, 0.2) * typical
        elif ro in ("mass", "inertia"):
            p[i] *= math.exp(rng.uniform(-1.0, 1.0))
    return p


def random_sets(ref: Reference, rng, p0, n_random=4, n_boundary=2, tries=300):
    """[(label, p)]: sets drawn around p0 that assemble on most of the grid,
    and sets whose loop does not close everywhere (assembly boundaries and
    near-singular states exist).  A mechanism that assembles everywhere for
    any scaling gets no boundary set; the caller reports that."""
    meta = ref.meta
    out = []
    for i in range(n_random):
        for _ in range(tries):
            p = scaled(rng, meta, p0, 0.3)
            if assembled_fraction(ref, p) >= 0.5:
                out.append((f"random{i}", p))
                break
    for i in range(n_boundary):
        for _ in range(tries):
            p = scaled(rng, meta, p0, 1.2)
            if 0.2 <= assembled_fraction(ref, p) < 0.97:
                out.append((f"boundary{i}", p))
                break
    return out
