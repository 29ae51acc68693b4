"""The measured-data CSV layout: what the simulator's sensors write and identification reads.

One header row ``t,<q names>,tau1..tauN`` (the coordinate names from the
mechanism's meta), then one row per sample.  Both sides import the layout
from here, so the simulator does not depend on identification.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np


def expected_columns(q_names) -> tuple[list[str], list[str]]:
    return list(q_names), [f"tau{i + 1}" for i in range(len(q_names))]


def write_csv(path: str | Path, t, q, tau, q_names) -> Path:
    """Write samples in the layout :func:`read_csv` reads (17 significant digits)."""
    path = Path(path)
    qcols, taucols = expected_columns(q_names)
    t, q, tau = np.asarray(t), np.atleast_2d(q), np.atleast_2d(tau)
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["t", *qcols, *taucols])
        for k in range(t.shape[0]):
            w.writerow([repr(float(t[k]))] + [repr(float(x)) for x in q[k]] + [repr(float(x)) for x in tau[k]])
    return path
