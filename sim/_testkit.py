"""Test support: a verified library and the C loop, without touching build/.

If ``build/verified.json`` verifies ``generated/`` and ``build/libfivebar.so``
exists, the tests use them (the C loop is compiled into a scratch directory).
Before the gate has run, :func:`environment` compiles both libraries from
``generated/`` into a scratch directory and writes a stamp *there* - never the
real one - so the loop can be tested while the gate is pending.
"""

from __future__ import annotations

import atexit
import shutil
import subprocess
import tempfile
import tomllib
from dataclasses import dataclass
from pathlib import Path

from .cloop import CSTD, REPO, build_library
from .errors import UnverifiedLibraryError
from .run import Paths
from .stamp import generated_hash, require_verified, write_stamp

SCENARIO = REPO / "sim" / "scenarios" / "paper.toml"
PARAMS = REPO / "params"


@dataclass(frozen=True)
class Env:
    paths: Paths
    real_stamp: bool  # True when build/verified.json verified generated/


_CACHE: dict[str, Env] = {}


def environment() -> Env:
    gen = REPO / "generated"
    h = generated_hash(gen)
    if h in _CACHE:
        return _CACHE[h]
    scratch = Path(tempfile.mkdtemp(prefix="hmsim-test-"))
    atexit.register(shutil.rmtree, scratch, ignore_errors=True)
    real = Paths()
    try:
        require_verified(real.generated, real.stamp)
        ok = real.lib.exists()
    except UnverifiedLibraryError:
        ok = False
    if ok:
        env = Env(Paths(real.lib, build_library(scratch / "libhmsim.so", gen), gen, real.stamp), True)
    else:
        g = scratch / "generated"
        shutil.copytree(gen, g)
        lib = scratch / "libfivebar.so"
        subprocess.run(["cc", *CSTD, "-fPIC", "-shared", "-o", str(lib), *sorted(map(str, g.glob("*.c"))), "-lm"],
                       check=True)
        stamp = write_stamp({"note": "scratch stamp written by sim/_testkit.py for tests only"}, g,
                            scratch / "verified.json")
        env = Env(Paths(lib, build_library(scratch / "libhmsim.so", g), g, stamp), False)
    _CACHE[h] = env
    return env


def paper_doc() -> dict:
    """paper.toml parsed, with model paths made absolute (for edited copies)."""
    with open(SCENARIO, "rb") as fh:
        doc = tomllib.load(fh)
    doc["models"] = {k: str((SCENARIO.parent / v).resolve()) for k, v in doc["models"].items()}
    return doc


def paper_text(horizon: float | None = None) -> str:
    """paper.toml's text with absolute model paths and, optionally, a shorter horizon."""
    text = SCENARIO.read_text(encoding="utf-8").replace('"../../params/', f'"{PARAMS}/')
    if horizon is not None:
        text = text.replace("horizon = 10.0 ", f"horizon = {horizon!r} ")
    return text
