"""Whether a compiled library must be built again from its sources."""

from __future__ import annotations

from pathlib import Path


def is_stale(out: Path | str, sources) -> bool:
    """``out`` is missing, or older than the newest of ``sources`` (paths).

    In an installed package never: an installer writes files in archive
    order, so their mtimes say nothing, and the wheel's build compiled
    ``out`` from exactly these sources."""
    out = Path(out)
    if not out.exists():
        return True
    import hmgen

    if hmgen.INSTALLED:
        return False
    return out.stat().st_mtime < max((Path(s).stat().st_mtime for s in sources), default=0.0)
