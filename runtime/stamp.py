"""Verification stamp: which generated sources the gate has checked.

The gate (``python -m hmgen.verify --mechanism NAME``, :mod:`verify.stamp`) writes
``codegen.cbuild.paths(NAME).stamp`` after every check passes; the
simulation calls :func:`require_verified` before it loads a library.  The
stamp records a hash of the *sources* in the mechanism's generated folder
(not of the ``.so``, whose bytes depend on the compiler), so editing or
regenerating them without re-running the gate is caught.  This module only
reads stamps: writing one is the gate's job alone.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from hmgen.codegen import cbuild

from .errors import UnverifiedLibraryError

# Every kind of file the generator writes into a mechanism's folder (the
# .inc bodies are #included by the .c files, so they are sources too).
_SUFFIXES = (".c", ".h", ".inc", ".json")


_HASHES: dict = {}


def generated_hash(generated_dir: Path | str | None = None) -> str:
    """sha256 over the names and bytes of every source directly in
    ``generated_dir`` (default: the default mechanism's folder; the folders
    of other mechanisms inside it are not part of it)."""
    d = Path(generated_dir) if generated_dir is not None else cbuild.paths().generated
    files = sorted(f for f in d.iterdir() if f.is_file() and f.suffix in _SUFFIXES)
    if not files:
        raise UnverifiedLibraryError(f"{d} holds no generated sources")
    # Every library load checks the stamp; the sources (megabytes) are read
    # again only when a file's name, size or modification time changed.
    key = (str(d.resolve()), tuple((f.name, st.st_size, st.st_mtime_ns) for f in files for st in [f.stat()]))
    if key not in _HASHES:
        h = hashlib.sha256()
        for f in files:
            h.update(f.name.encode() + b"\0")
            h.update(f.read_bytes())
            h.update(b"\0")
        _HASHES[key] = h.hexdigest()
    return _HASHES[key]


def stamp_beside(lib_path: Path | str, name: str) -> Path:
    """Where the stamp of a library build lives: next to it (``build/<p>.verified.json``)."""
    return Path(lib_path).parent / f"{name}.verified.json"


def require_verified(generated_dir: Path | str | None = None, stamp_path: Path | str | None = None) -> dict:
    """Return the stamp if it matches ``generated_dir``; raise otherwise.

    Defaults are the default mechanism's folder and stamp."""
    paths = cbuild.paths()
    generated_dir = Path(generated_dir) if generated_dir is not None else paths.generated
    stamp_path = Path(stamp_path) if stamp_path is not None else paths.stamp
    if not stamp_path.exists():
        raise UnverifiedLibraryError(
            f"no verification stamp at {stamp_path}: run `make verify` before simulating")
    try:
        stamp = json.loads(stamp_path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise UnverifiedLibraryError(f"verification stamp {stamp_path} is unreadable: {exc}") from exc
    want = generated_hash(generated_dir)
    got = stamp.get("generated_sha256")
    if got != want:
        raise UnverifiedLibraryError(
            f"verification stamp {stamp_path} was made for generated sources {str(got)[:12]}..., "
            f"but {generated_dir} now hashes to {want[:12]}...: run `make verify`")
    return stamp
