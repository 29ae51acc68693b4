"""MuJoCo at an older pinned version, next to the one the bench extra installs.

The benchmark's MuJoCo rows use the ``mujoco`` the venv imports: the latest
the registry serves, as a user installs it today.  Earlier reports measured
4.0.0, and newer MuJoCo is faster, so for continuity the same C harness is
also built against a second wheel, installed with ``pip install --target``
into ``build/peers/mujoco-<version>`` (outside the venv: one Python process
cannot import two versions of one package).  Each version's timing runs in
a child process whose ``sys.path`` starts with its folder; inside it, as in
the main run, MuJoCo and our library are timed in one C process, so each
ratio is same-process.

``python -m hmgen.bench.mujoco_continuity N_STATES REPEATS CALLS`` (run by
:func:`measure` in the child) prints the rows as JSON.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tomllib
from pathlib import Path

from .harness import BUILD, REPO

PYPROJECT = REPO / "pyproject.toml"


def pins() -> list[str]:
    """The continuity pins (``name==version``: mujoco and the companion
    packages of the same version it imports), declared once in
    pyproject.toml; [] for none."""
    doc = tomllib.loads(PYPROJECT.read_text(encoding="utf-8"))
    return list(doc.get("tool", {}).get("hmgen", {}).get("bench-continuity", []))


def folder(pins: list[str]) -> Path:
    name, _, version = pins[0].partition("==")
    return BUILD / "peers" / f"{name}-{version}"


def install(pins: list[str]) -> str | None:
    """Install ``pins`` into their folder unless there; None, or why not."""
    target = folder(pins)
    stamp = target / ".complete"
    if stamp.exists() and stamp.read_text().split() == pins:
        return None
    # the rest of their dependencies are the venv's (the latest mujoco's), hence --no-deps
    r = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--disable-pip-version-check",
                        "--no-deps", "--upgrade", "--target", str(target), *pins], capture_output=True, text=True)
    if r.returncode != 0:
        return f"pip install {' '.join(pins)} failed: {(r.stderr or r.stdout).strip().splitlines()[-1:]}"
    stamp.write_text("\n".join(pins) + "\n")
    return None


def measure(pins: list[str], n_states: int, repeats: int, calls: int) -> dict:
    """The MuJoCo C-harness rows (defaults model, cycled and fixed state)
    with ``pins`` installed, or {"skipped": why}."""
    why = install(pins)
    if why:
        return {"skipped": why}
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(folder(pins)), os.environ.get("PYTHONPATH", "")])}
    r = subprocess.run([sys.executable, "-m", "hmgen.bench.mujoco_continuity", str(n_states), str(repeats),
                        str(calls)], capture_output=True, text=True, env=env, cwd=REPO)
    if r.returncode != 0:
        return {"skipped": f"the {pins[0]} run failed: {r.stderr.strip().splitlines()[-3:]}"}
    return json.loads(r.stdout)


def _child(n_states: int, repeats: int, calls: int) -> dict:
    import mujoco

    from hmgen.runtime import binding

    from . import baselines, harness

    lib = binding.library()
    st = harness.table1_states(lib, n_states)
    rows = {f"defaults/{mode}": baselines.time_mujoco_c(lib, st, repeats, calls, "defaults", mode)
            for mode in ("cycle", "fixed")}
    return {"version": mujoco.__version__, "rows": rows}


if __name__ == "__main__":
    n, rep, calls = (int(a) for a in sys.argv[1:4])
    json.dump(_child(n, rep, calls), sys.stdout, default=lambda o: o.tolist() if hasattr(o, "tolist") else float(o))
