"""Read a measurement CSV and refuse data that would give a silently wrong answer.

Layout: a header row naming ``t``, then the mechanism's independent
coordinates (meta ``q_ind``), then one torque per coordinate named
``tau1..tauN``, each name optionally followed by its unit in brackets
(``q1 [rad]``; :mod:`runtime.measured_csv`).  The values are SI (s, rad or
m, N m or N); a header unit other than the column's is refused, naming the
column, rather than converted.  Extra columns are ignored with a note.  Rows are numbered as a spreadsheet shows them: the
header is row 1, the first sample row 2.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hmgen.runtime.errors import HmgenError
from hmgen.runtime.measured_csv import (column_units, expected_columns, same_unit, split_cell,
                                        write_csv)  # noqa: F401  (the layout read_csv reads)

#: Fewest samples accepted; the estimate needs far more rows than unknowns
#: after filtering and decimation, and the edges are trimmed.
MIN_SAMPLES = 200
#: Largest accepted deviation of a sampling interval from the median one,
#: relative.  Logged timestamps round to microseconds; real gaps are larger.
UNIFORM_TOL = 1e-3


class DataError(HmgenError, ValueError):
    """The measurement file cannot be used; the message names the row or column."""


@dataclass(frozen=True)
class Measurements:
    """Checked samples of one experiment.

    Attributes
    ----------
    t : (n,) s, uniformly spaced, increasing
    q : (n, nq) coordinates
    tau : (n, nq) generalised forces
    dt : float, sampling interval [s]
    q_names, tau_names : column names in the file
    first_row : spreadsheet row of sample 0 (for messages)
    notes : remarks worth reporting (ignored columns, ...)
    """

    t: np.ndarray
    q: np.ndarray
    tau: np.ndarray
    dt: float
    q_names: tuple
    tau_names: tuple
    path: str
    first_row: int = 2
    notes: list = field(default_factory=list)

    def row(self, k: int) -> int:
        """Spreadsheet row of sample ``k``."""
        return self.first_row + int(k)


def read_csv(path: str | Path, q_names, min_samples: int = MIN_SAMPLES, q_units=None) -> Measurements:
    """Load ``path`` and check it (see module docstring); ``q_units``: the
    coordinates' units (default rad each), which fix the torques' too.

    Raises
    ------
    DataError
        Unreadable file, missing column, non-numeric or non-finite cell
        (row and column named), a header unit that is not the column's, too
        few samples, ``t`` not increasing or not uniform (row named).
    """
    path = Path(path)
    qcols, taucols = expected_columns(q_names)
    from hmgen.runtime.textfile import read_text

    rows = list(csv.reader(io.StringIO(read_text(path, "measured CSV", DataError), newline="")))
    if not rows:
        raise DataError(f"{path}: empty file (expected a header row t,{','.join(qcols + taucols)})")
    cells = [split_cell(h) for h in rows[0]]
    header = [name for name, _ in cells]
    wanted = ["t", *qcols, *taucols]
    units = column_units(q_names, q_units)
    missing = [c for c in wanted if c not in header]
    if missing:
        raise DataError(f"{path}: row 1 (header): missing column(s) {', '.join(missing)} "
                        f"(expected {','.join(wanted)}, each optionally with its unit: "
                        f"{','.join(f'{n} [{u}]' for n, u in units.items())}; "
                        f"got {','.join(rows[0])})")
    notes = []
    for name, unit in cells:
        if name in units and unit is not None and not same_unit(unit, units[name]):
            raise DataError(f"{path}: row 1 (header): column {name} is in [{unit}], identification needs "
                            f"[{units[name]}]: convert the column to {units[name]} (values are read as SI)")
    if not any(unit for name, unit in cells if name in units):
        notes.append("the header gives no units; read as SI (" + ", ".join(f"{n} [{u}]" for n, u in units.items())
                     + ")")
    extra = [c for c in header if c not in wanted]
    if extra:
        notes.append(f"ignored column(s) {', '.join(extra)}")
    index = [header.index(c) for c in wanted]
    body = rows[1:]
    try:
        values = np.array([[r[c] for c in index] for r in body], dtype=float)
    except (ValueError, IndexError):
        values = None  # the slow pass below finds and names the bad cell
    if values is None or not np.all(np.isfinite(values)):
        values = _checked(path, body, header, index, wanted)
    n = values.shape[0]
    if n < min_samples:
        raise DataError(f"{path}: {n} samples, at least {min_samples} are needed")
    t = values[:, 0]
    steps = np.diff(t)
    bad = np.flatnonzero(steps <= 0.0)
    if bad.size:
        k = int(bad[0]) + 1
        raise DataError(f"{path}: row {k + 2}: t = {t[k]!r} s does not increase (previous row t = {t[k - 1]!r} s)")
    dt = float(np.median(steps))
    off = np.flatnonzero(np.abs(steps - dt) > UNIFORM_TOL * dt)
    if off.size:
        k = int(off[0]) + 1
        raise DataError(f"{path}: row {k + 2}: sampling not uniform: t step {steps[k - 1]:.6g} s, "
                        f"median {dt:.6g} s (resample the data first)")
    nq = len(qcols)
    return Measurements(t=t, q=values[:, 1:1 + nq], tau=values[:, 1 + nq:], dt=dt, q_names=tuple(qcols),
                        tau_names=tuple(taucols), path=str(path), notes=notes)


def _checked(path, body, header, index, wanted) -> np.ndarray:
    values = np.empty((len(body), len(wanted)))
    for k, r in enumerate(body):
        rowno = k + 2
        if len(r) < len(header):
            raise DataError(f"{path}: row {rowno}: {len(r)} fields, the header has {len(header)}")
        for j, col in enumerate(index):
            cell = r[col].strip()
            try:
                v = float(cell)
            except ValueError:
                raise DataError(f"{path}: row {rowno}, column {wanted[j]}: not a number: {cell!r}") from None
            if not math.isfinite(v):
                raise DataError(f"{path}: row {rowno}, column {wanted[j]}: non-finite value {cell!r} "
                                "(remove or repair the row; gaps are not interpolated)")
            values[k, j] = v
    return values
