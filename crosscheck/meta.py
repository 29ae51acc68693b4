"""The five-bar's generated contract, as far as the cross-check needs it.

The derivation decides the parameter names and their order in ``p[]``; the
generator records them in ``generated/fivebar/fivebar_meta.json`` (``docs/contract.md``).
The cross-check reads them from there, so a parameter renamed or reordered
in the mechanism description reaches the report without a second edit.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

from hmgen.codegen.cbuild import paths
from hmgen.derive.mechanisms.fivebar import FIVEBAR

META_PATH = paths(FIVEBAR.name).meta


class MetaError(ValueError):
    """The generated meta file is missing, unreadable or inconsistent."""


@dataclass(frozen=True)
class Meta:
    """Parameter names and roles in ``p[]`` order, and the singularity threshold.

    Attributes
    ----------
    path : Path
    names : tuple of str
        ``names[i]`` is the name of ``p[i]``.
    roles : tuple of str
        length | offset | mass | inertia | gravity, per parameter.
    singularity_tol : float
        The library refuses configurations with ``|sin(q4 - q3)|`` below this.
    doc : dict
        The whole meta document (for the parameter loader).
    """

    path: Path
    names: tuple
    roles: tuple
    singularity_tol: float
    doc: dict = field(default_factory=dict, compare=False, repr=False)

    def index(self, name: str) -> int:
        try:
            return self.names.index(name)
        except ValueError:
            raise MetaError(f"{self.path}: no parameter named {name!r} (parameters: {', '.join(self.names)})") \
                from None

    def with_role(self, *roles: str) -> tuple:
        """Names of the parameters whose role is one of ``roles``, in ``p[]`` order."""
        return tuple(n for n, r in zip(self.names, self.roles) if r in roles)


def load_meta(path: str | Path = META_PATH) -> Meta:
    """Read the parameter list of a ``<p>_meta.json``; raise :class:`MetaError` naming the key at fault."""
    path = Path(path)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise MetaError(f"{path}: cannot read the generated meta ({exc.strerror}); run `make derive`") from exc
    except json.JSONDecodeError as exc:
        raise MetaError(f"{path}: not valid JSON: {exc}") from exc
    params = doc.get("parameters")
    if not isinstance(params, list) or not params:
        raise MetaError(f"{path}: 'parameters' missing or empty")
    rows = {}
    for k, row in enumerate(params):
        if not isinstance(row, dict) or not {"index", "name", "role"} <= set(row):
            raise MetaError(f"{path}: parameters[{k}] needs 'index', 'name' and 'role'")
        if row["index"] in rows:
            raise MetaError(f"{path}: parameters[{k}]: index {row['index']} given twice")
        rows[row["index"]] = row
    if sorted(rows) != list(range(len(rows))):
        raise MetaError(f"{path}: parameter indices are not 0..{len(rows) - 1}: {sorted(rows)}")
    tol = doc.get("singularity_tol")
    if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not math.isfinite(tol) or tol <= 0:
        raise MetaError(f"{path}: 'singularity_tol' must be a positive number, got {tol!r}")
    ordered = [rows[i] for i in range(len(rows))]
    return Meta(path, tuple(str(r["name"]) for r in ordered), tuple(str(r["role"]) for r in ordered), float(tol),
                doc)
