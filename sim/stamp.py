"""Verification stamp: which generated sources the gate has checked.

The gate (``python -m tests.reference.gate``) writes ``build/verified.json``
after every check passes; the simulation calls :func:`require_verified`
before it loads the library.  The stamp records a hash of the *sources* in
``generated/`` (not of the ``.so``, whose bytes depend on the compiler), so
editing or regenerating ``generated/`` without re-running the gate is caught.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from .errors import UnverifiedLibraryError

REPO = Path(__file__).resolve().parent.parent
GENERATED = REPO / "generated"
STAMP = REPO / "build" / "verified.json"
_SUFFIXES = (".c", ".h", ".inc", ".json")


def generated_hash(generated_dir: Path | str = GENERATED) -> str:
    """sha256 over the names and bytes of every source in ``generated_dir``."""
    d = Path(generated_dir)
    files = sorted(f for f in d.iterdir() if f.is_file() and f.suffix in _SUFFIXES)
    if not files:
        raise UnverifiedLibraryError(f"{d} holds no generated sources")
    h = hashlib.sha256()
    for f in files:
        h.update(f.name.encode() + b"\0")
        h.update(f.read_bytes())
        h.update(b"\0")
    return h.hexdigest()


def write_stamp(report: dict, generated_dir: Path | str = GENERATED, stamp_path: Path | str = STAMP) -> Path:
    """Write the stamp atomically; ``report`` holds the gate's worst errors."""
    stamp_path = Path(stamp_path)
    stamp_path.parent.mkdir(parents=True, exist_ok=True)
    body = {"generated_sha256": generated_hash(generated_dir), **report}
    tmp = stamp_path.with_suffix(stamp_path.suffix + ".tmp")
    tmp.write_text(json.dumps(body, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    tmp.replace(stamp_path)
    return stamp_path


def require_verified(generated_dir: Path | str = GENERATED, stamp_path: Path | str = STAMP) -> dict:
    """Return the stamp if it matches ``generated_dir``; raise otherwise."""
    stamp_path = Path(stamp_path)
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
