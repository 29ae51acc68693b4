"""Writing the verification stamp (only the gate does this).

The stamp records a hash of the generated *sources* (not of the ``.so``,
whose bytes depend on the compiler), so editing or regenerating them without
re-running the gate is caught by :func:`runtime.stamp.require_verified`, which
computes the same hash with :func:`runtime.stamp.generated_hash`.
"""

from __future__ import annotations

import json
from pathlib import Path

from hmgen.runtime.stamp import generated_hash


def write_stamp(report: dict, generated_dir: Path | str, stamp_path: Path | str) -> Path:
    """Write the stamp atomically; ``report`` holds the gate's worst errors."""
    stamp_path = Path(stamp_path)
    stamp_path.parent.mkdir(parents=True, exist_ok=True)
    body = {"generated_sha256": generated_hash(generated_dir), **report}
    tmp = stamp_path.with_suffix(stamp_path.suffix + ".tmp")
    tmp.write_text(json.dumps(body, indent=2, sort_keys=True, default=_plain) + "\n", encoding="utf-8")
    tmp.replace(stamp_path)
    return stamp_path


def _plain(x):
    # numpy scalars and tuples from the report
    if hasattr(x, "item"):
        return x.item()
    raise TypeError(f"cannot write {type(x).__name__} into the stamp")
