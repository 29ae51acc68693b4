"""Inverse and forward dynamics for many states in one C call.

``libhmbatch.so`` (sim/csrc/batch.c) loops over the rows in C, calling the
public ``fivebar_inverse_dynamics`` / ``fivebar_forward_dynamics`` of
``build/libfivebar.so`` once per row, so every check of the library applies
to every row and the per-call ctypes cost is paid once per batch.

>>> from sim.batch import Batch
>>> b = Batch()
>>> tau = b.inverse_dynamics(p, +1, q, dq, ddq)   # q, dq, ddq: (n, 2) -> tau (n, 2)

Build: ``make build/libhmbatch.so`` (bench/bench.mk) or :func:`build_library`.
"""

from __future__ import annotations

import ctypes
import os
import subprocess
from pathlib import Path

import numpy as np

from . import binding
from .errors import LibraryStatusError

REPO = Path(__file__).resolve().parent.parent
CSRC = Path(__file__).resolve().parent / "csrc"
DEFAULT_LIB = REPO / "build" / "libhmbatch.so"
CSTD = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic"]

_DP = ctypes.POINTER(ctypes.c_double)


class BatchError(LibraryStatusError):
    """A row of a batch call failed.

    Attributes (besides those of :class:`LibraryStatusError`)
    ----------
    row : int
        Index of the first failing row; rows before it were computed.
    partial : numpy.ndarray
        The output array, shape (n, 2): rows ``0..row-1`` valid, the rest NaN.
    cause : type
        The :mod:`sim.errors` class the per-call binding would have raised.
    """

    def __init__(self, status, function, message, inputs, row, partial, cause):
        super().__init__(status, function, message, inputs)
        self.row, self.partial, self.cause = row, partial, cause


def build_library(out: str | Path = DEFAULT_LIB, fivebar_lib: str | Path = binding.DEFAULT_LIB,
                  cc: str | None = None) -> Path:
    """Compile libhmbatch.so next to libfivebar.so (what bench/bench.mk does).

    The library is linked against ``fivebar_lib`` with an ``$ORIGIN`` rpath,
    so both must stay in the same folder.
    """
    out, lib = Path(out), Path(fivebar_lib)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + f".{os.getpid()}.tmp")
    cmd = [cc or os.environ.get("CC", "cc"), *CSTD, "-fPIC", "-shared", "-fvisibility=hidden",
           f"-I{REPO / 'generated'}", "-o", str(tmp), str(CSRC / "batch.c"), f"-L{lib.parent}",
           "-l" + lib.stem.removeprefix("lib"), "-Wl,-rpath,$ORIGIN", "-lm"]
    subprocess.run(cmd, check=True)
    os.replace(tmp, out)
    return out


def _rows(x, n: int | None, name: str) -> np.ndarray:
    a = np.ascontiguousarray(x, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != 2 or (n is not None and a.shape[0] != n):
        want = f"({n}, 2)" if n is not None else "(n, 2)"
        raise ValueError(f"{name} must have shape {want}, got {a.shape}")
    return a


class Batch:
    """ctypes view of ``libhmbatch.so``.

    Parameters
    ----------
    lib_path : path, optional
        Default ``build/libhmbatch.so`` (or ``$HMBATCH_LIB``).
    """

    def __init__(self, lib_path: str | Path | None = None):
        self.path = Path(lib_path or os.environ.get("HMBATCH_LIB", DEFAULT_LIB))
        if not self.path.exists():
            raise FileNotFoundError(f"{self.path} does not exist; run `make build/libhmbatch.so`")
        self.lib = ctypes.CDLL(str(self.path))
        # The same libfivebar.so the batch library resolved (rpath $ORIGIN),
        # for the status messages and the exception classes.
        self.fivebar = binding.FiveBar(self.path.parent / "libfivebar.so")
        self.np = self.fivebar.np
        for name in ("hmbatch_inverse_dynamics", "hmbatch_forward_dynamics"):
            f = getattr(self.lib, name)
            f.restype = ctypes.c_int
            f.argtypes = [_DP, ctypes.c_int, ctypes.c_long, _DP, _DP, _DP, _DP, ctypes.POINTER(ctypes.c_long)]

    def _run(self, name, p, mode, q, dq, third, third_name):
        p = np.ascontiguousarray(p, dtype=np.float64)
        if p.shape != (self.np,):
            raise ValueError(f"p must have shape ({self.np},), got {p.shape}")
        q = _rows(q, None, "q")
        n = q.shape[0]
        dq, third = _rows(dq, n, "dq"), _rows(third, n, third_name)
        out = np.full((n, 2), np.nan)
        failed = ctypes.c_long(-1)
        ptr = lambda a: a.ctypes.data_as(_DP)  # noqa: E731
        st = getattr(self.lib, name)(ptr(p), int(mode), n, ptr(q), ptr(dq), ptr(third), ptr(out),
                                     ctypes.byref(failed))
        if st != 0:
            k = int(failed.value)
            inputs = {"mode": mode, "row": k}
            if 0 <= k < n:
                inputs.update(q=q[k], dq=dq[k], **{third_name: third[k]})
            message = self.fivebar.status_message(st)
            if st == self.fivebar.status_codes.get("ERR_INVALID_PARAMETERS"):
                message += ": " + "; ".join(self.fivebar.parameter_problems(p))
            cause = self.fivebar._status_class.get(st, LibraryStatusError)
            raise BatchError(st, name, message, inputs, k, out, cause)
        return out

    def inverse_dynamics(self, p, mode, q, dq, ddq) -> np.ndarray:
        """tau (n, 2) [N m] for q, dq, ddq of shape (n, 2) [rad, rad/s, rad/s^2].

        Raises
        ------
        BatchError
            At the first row the library refuses (``.row``, ``.status``,
            ``.partial`` with the rows before it).
        """
        return self._run("hmbatch_inverse_dynamics", p, mode, q, dq, ddq, "ddq")

    def forward_dynamics(self, p, mode, q, dq, tau) -> np.ndarray:
        """ddq (n, 2) [rad/s^2] for q, dq, tau of shape (n, 2) [rad, rad/s, N m]; see
        :meth:`inverse_dynamics` for errors."""
        return self._run("hmbatch_forward_dynamics", p, mode, q, dq, tau, "tau")
