"""One fresh generation of every registered description per test session.

Several tests need the C that ``python -m hmgen.codegen`` writes *now* (not the
committed copy): the ASan test over every description, the generality
tests, the determinism test.  Generating the larger descriptions costs tens
of CPU seconds, so the first caller generates all of them at once, in
parallel, into a temporary folder that lives until the interpreter exits,
and every later caller reuses it.

``HMGEN_CODEGEN_TREE=DIR`` runs the code generator of another checkout (for
example ``git archive 02b84b9 | tar -x -C DIR``) on the same registry, to
show what a test says about older code.
"""

from __future__ import annotations

import atexit
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from hmgen.codegen import cbuild

REPO = Path(__file__).resolve().parent.parent
TREE = Path(os.environ.get("HMGEN_CODEGEN_TREE", REPO)).resolve()
HASH_SEED = "0"

_root: Path | None = None


def run_parallel(jobs, what: str) -> None:
    """Run [(key, argv, cwd, env)] at most cpu_count at a time; raise
    RuntimeError with the stderr of the first failure."""
    procs, pending, width = [], list(jobs), max(1, os.cpu_count() or 1)
    failure = None
    while pending or procs:
        while pending and len(procs) < width:
            key, argv, cwd, env = pending.pop(0)
            procs.append((key, argv, subprocess.Popen(argv, cwd=cwd, env=env, stdout=subprocess.PIPE,
                                                      stderr=subprocess.PIPE, text=True)))
        key, argv, proc = procs.pop(0)
        _, err = proc.communicate(timeout=900)
        if proc.returncode != 0 and failure is None:
            failure = f"{what} failed for {key}:\n{' '.join(map(str, argv))}\n{err[-4000:]}"
    if failure:
        raise RuntimeError(failure)


def available(tree: Path = TREE) -> list[str]:
    """Registered mechanisms whose description module exists in ``tree``
    (an older checkout may predate some)."""
    return [n for n, spec in cbuild.mechanisms().items()
            if (tree / (_in_tree(spec, tree).partition(":")[0].replace(".", "/") + ".py")).exists()]


def _namespaced(tree: Path) -> bool:
    """Whether ``tree`` is laid out under the hmgen namespace (older checkouts are not)."""
    return (tree / "hmgen" / "__init__.py").is_file()


def _in_tree(spec: str, tree: Path) -> str:
    """A registry spec as ``tree`` spells it: the folder path, without the namespace."""
    return spec.removeprefix("hmgen.")


def _module(tree: Path, spec: str) -> tuple[str, str]:
    """(the codegen module, the spec) to run in ``tree``."""
    return ("hmgen.codegen", spec) if _namespaced(tree) else ("codegen", _in_tree(spec, tree))


def generate(folder: Path, names, seed: str = HASH_SEED, tree: Path = TREE) -> None:
    """Generate mechanisms ``names`` into ``folder/<name>/``."""
    env = {**os.environ, "PYTHONPATH": str(tree), "PYTHONHASHSEED": seed}
    specs = cbuild.mechanisms()
    jobs = []
    for n in names:
        module, spec = _module(tree, specs[n])
        jobs.append((n, [sys.executable, "-m", module, "--mechanism", spec, "--out", str(folder / n), "--quiet"],
                     tree, env))
    run_parallel(jobs, "codegen")


def under_test(name: str) -> Path:
    """The generated folder a test of the generator's *output* compiles:
    the committed one (`make check-generated` in CI, and the slow test
    tests/codegen/test_generation_is_deterministic.py, prove it equals a fresh
    generation), or a fresh one with ``HMGEN_TEST_FRESH=1`` or
    ``HMGEN_CODEGEN_TREE`` set, to test generator changes not yet derived."""
    if os.environ.get("HMGEN_TEST_FRESH") or "HMGEN_CODEGEN_TREE" in os.environ:
        return folder(name)
    return cbuild.paths(name).generated


def folder(name: str) -> Path:
    """The fresh generated folder of mechanism ``name``."""
    global _root
    if _root is None:
        root = Path(tempfile.mkdtemp(prefix="hmgen_fresh_"))
        atexit.register(shutil.rmtree, root, True)
        generate(root, available())
        _root = root
    out = _root / name
    if not out.is_dir():
        raise KeyError(f"{name!r} is not a registered mechanism of {TREE} ({', '.join(available())})")
    return out


def double_sources(gen: Path, meta: dict) -> list[Path]:
    """The .c files of the double-precision library: every source except the
    other precisions' (meta "precisions", e.g. ``<p>_f32.c``), which the
    double API does not need and which would double a sanitizer build."""
    prefix = meta.get("prefix") or next(gen.glob("*_meta.json")).name.removesuffix("_meta.json")
    others = {f"{prefix}{p['suffix']}{unit}.c" for p in meta.get("precisions", {}).values() if p.get("suffix")
              for unit in ("", "_ws")}
    return sorted(p for p in gen.glob("*.c") if p.name not in others)
