"""Writing generated files without touching unchanged ones.

A rewrite with the same bytes would still bump the modification time, and
make (and the simulator's staleness check) would then take a current
library for an outdated one.
"""

from __future__ import annotations

from pathlib import Path


def write_if_changed(path: Path, text: str) -> bool:
    """Write ``text`` to ``path`` unless it already holds exactly these
    bytes; return whether the file was written."""
    data = text.encode("utf-8")
    if path.exists() and path.read_bytes() == data:
        return False
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(data)
    tmp.replace(path)
    return True
