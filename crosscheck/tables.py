"""Yu (2006) Tables 1 and 2, read from ``params/`` through the project's parameter loader.

The values live once, in ``params/table1.toml`` (true plant) and
``params/table2.toml`` (the controller's estimate), keyed by the meta's
parameter names; the report quotes them by name ("Table 1", "Table 2").
"""

from __future__ import annotations

from pathlib import Path

from .meta import Meta

PARAMS_DIR = Path(__file__).resolve().parent.parent / "params"
TABLE_FILES = {"Table 1": "table1.toml", "Table 2": "table2.toml"}


def load_table(path: Path, meta: Meta) -> tuple:
    """One parameter file as a tuple in the meta's ``p[]`` order (raises ``runtime.errors.InvalidParametersError``)."""
    from hmgen.runtime.params import load_params

    # No geometry scan: it needs the compiled library, and the cross-check
    # must run from the derivation alone.
    return tuple(float(x) for x in load_params(path, meta=meta.doc, check_geometry=False))


def paper_tables(meta: Meta, folder: Path = PARAMS_DIR) -> dict:
    """``{"Table 1": p, "Table 2": p}``."""
    return {label: load_table(Path(folder) / name, meta) for label, name in TABLE_FILES.items()}
