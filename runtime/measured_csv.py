"""The measured-data CSV layout: what the simulator's sensors write and identification reads.

One header row ``t [s],<q name> [unit],...,tau1 [unit],...`` (the coordinate
names and units from the mechanism's meta ``coordinates``; a generalised
force is a torque [N m] on an angle [rad] and a force [N] on a displacement
[m]), then one row per sample.  A reader takes a header cell without a
bracketed unit as SI (older files) and refuses a unit that is not the
column's.  Both sides import the layout from here, so the simulator does
not depend on identification.
"""

from __future__ import annotations

import csv
import re
from pathlib import Path

import numpy as np

TIME_UNIT = "s"
#: Generalised force on a coordinate of each unit.
FORCE_UNITS = {"rad": "N m", "m": "N"}
_CELL = re.compile(r"^\s*(?P<name>[^\[\]]*?)\s*(?:\[(?P<unit>[^\[\]]*)\])?\s*$")


class UnknownUnitError(ValueError):
    """A coordinate unit with no generalised-force unit in :data:`FORCE_UNITS`."""


def expected_columns(q_names) -> tuple[list[str], list[str]]:
    return list(q_names), [f"tau{i + 1}" for i in range(len(q_names))]


def coordinate_units(meta: dict | None, q_names) -> tuple[str, ...]:
    """Unit of each of ``q_names`` from the meta's ``coordinates`` records (rad where a meta has none)."""
    units = {c["name"]: c.get("unit", "rad") for c in (meta or {}).get("coordinates", [])}
    return tuple(units.get(n, "rad") for n in q_names)


def column_units(q_names, q_units=None) -> dict[str, str]:
    """Column name -> unit for ``t``, the coordinates and their generalised forces."""
    q_units = tuple(q_units) if q_units is not None else ("rad",) * len(q_names)
    qcols, taucols = expected_columns(q_names)
    out = {"t": TIME_UNIT}
    for q, tau, unit in zip(qcols, taucols, q_units):
        if unit not in FORCE_UNITS:
            raise UnknownUnitError(f"coordinate {q}: unit {unit!r} has no generalised force "
                                   f"(known: {', '.join(FORCE_UNITS)})")
        out[q] = unit
        out[tau] = FORCE_UNITS[unit]
    return {name: out[name] for name in ["t", *qcols, *taucols]}


def header(q_names, q_units=None) -> list[str]:
    return [f"{name} [{unit}]" for name, unit in column_units(q_names, q_units).items()]


def split_cell(cell: str) -> tuple[str, str | None]:
    """``"q1 [rad]"`` -> ``("q1", "rad")``; ``"q1"`` -> ``("q1", None)``."""
    m = _CELL.match(cell)
    if m is None:
        return cell.strip(), None
    unit = m.group("unit")
    return m.group("name"), None if unit is None else unit.strip()


def same_unit(a: str, b: str) -> bool:
    """Units equal up to how the product is written (``N m``, ``N*m``, ``N.m``, ``Nm``)."""
    def norm(u):
        return re.sub(r"[\s*.\u00b7]", "", u)
    return norm(a) == norm(b)


def write_csv(path: str | Path, t, q, tau, q_names, q_units=None) -> Path:
    """Write samples in the layout identification reads (17 significant digits)."""
    path = Path(path)
    cols = header(q_names, q_units)
    t, q, tau = np.asarray(t), np.atleast_2d(q), np.atleast_2d(tau)
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for k in range(t.shape[0]):
            w.writerow([repr(float(t[k]))] + [repr(float(x)) for x in q[k]] + [repr(float(x)) for x in tau[k]])
    return path
