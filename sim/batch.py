"""Inverse and forward dynamics for many states in one C call, for any mechanism.

``libhmbatch_<p>.so`` (sim/csrc/batch.c, compiled against the mechanism's
plant header) loops over the rows in C, calling the public
``<p>_inverse_dynamics`` / ``<p>_forward_dynamics`` of ``lib<p>.so`` once
per row, so every check of the library applies to every row and the
per-call ctypes cost is paid once per batch.

>>> from sim.batch import Batch
>>> b = Batch()                                   # the five-bar; Batch(name="slidercrank")
>>> tau = b.inverse_dynamics(p, +1, q, dq, ddq)   # q, dq, ddq: (n, nq) -> tau (n, nq)

The library is built on first use (next to ``lib<p>.so``, as
``codegen.cbuild.paths(name).batch``) when it is missing or older than its
sources; :func:`build_library` builds it explicitly.
"""

from __future__ import annotations

import ctypes
import os
from pathlib import Path

import numpy as np

from hmgen.codegen import cbuild

from . import binding
from .errors import LibraryStatusError

CSRC = Path(__file__).resolve().parent / "csrc"

_DP = ctypes.POINTER(ctypes.c_double)


class BatchError(LibraryStatusError):
    """A row of a batch call failed.

    Attributes (besides those of :class:`LibraryStatusError`)
    ----------
    row : int
        Index of the first failing row; rows before it were computed.
    partial : numpy.ndarray
        The output array, shape (n, nq): rows ``0..row-1`` valid, the rest NaN.
    cause : type
        The :mod:`sim.errors` class the per-call binding would have raised.
    """

    def __init__(self, status, function, message, inputs, row, partial, cause):
        super().__init__(status, function, message, inputs)
        self.row, self.partial, self.cause = row, partial, cause


def build_library(out: str | Path | None = None, lib: str | Path | None = None, name: str | None = None,
                  generated: str | Path | None = None) -> Path:
    """Compile ``libhmbatch_<p>.so`` next to ``lib<p>.so``.

    Parameters
    ----------
    out : path, optional
        Default ``codegen.cbuild.paths(name).batch``.
    lib : path, optional
        The ``lib<p>.so`` to link against (default: the mechanism's); the
        batch library finds it through an ``$ORIGIN`` rpath, so both must
        stay in the same folder.
    name : str, optional
        Mechanism (default: the registry's first).
    generated : path, optional
        Folder of its generated headers (default: the mechanism's).
    """
    paths = cbuild.paths(name)
    name = paths.name
    out = Path(out) if out is not None else paths.batch
    lib = Path(lib) if lib is not None else paths.lib
    gen = Path(generated) if generated is not None else paths.generated
    if not lib.exists():
        raise FileNotFoundError(f"{lib} does not exist; run `make lib`")
    tmp = out.with_name(out.name + f".{os.getpid()}.tmp")
    cbuild.compile_shared([CSRC / "batch.c"], tmp, include=[gen], defines=[f'HM_PLANT_HEADER="{name}_plant.h"'],
                          link=[f"-L{lib.parent}", "-l" + lib.stem.removeprefix("lib"), "-Wl,-rpath,$ORIGIN"])
    os.replace(tmp, out)
    return out


def _stale(out: Path, lib: Path, gen: Path) -> bool:
    if not out.exists():
        return True
    import hmgen
    if hmgen.INSTALLED:
        return False  # installers do not keep mtimes; the wheel's build made it from these sources
    newest = max([lib.stat().st_mtime, (CSRC / "batch.c").stat().st_mtime]
                 + [f.stat().st_mtime for f in gen.glob("*.h")])
    return out.stat().st_mtime < newest


def _rows(x, n: int | None, nq: int, name: str) -> np.ndarray:
    a = np.ascontiguousarray(x, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != nq or (n is not None and a.shape[0] != n):
        want = f"({n}, {nq})" if n is not None else f"(n, {nq})"
        raise ValueError(f"{name} must have shape {want}, got {a.shape}")
    return a


class Batch:
    """ctypes view of ``libhmbatch_<p>.so``.

    Parameters
    ----------
    lib_path : path, optional
        Default ``codegen.cbuild.paths(name).batch`` (or ``$HMBATCH_LIB``
        for the default mechanism), built on first use.
    name : str, optional
        Mechanism (default: the registry's first).
    meta_path : path, optional
        Its meta.json (default: the mechanism's).

    Attributes
    ----------
    library : sim.binding.Library
        The ``lib<p>.so`` next to the batch library, for status messages and
        exception classes.
    """

    def __init__(self, lib_path: str | Path | None = None, name: str | None = None,
                 meta_path: str | Path | None = None):
        paths = cbuild.paths(name)
        if lib_path is None and name is None:
            lib_path = os.environ.get("HMBATCH_LIB")
        if lib_path is None:
            self.path = paths.batch
            if _stale(self.path, paths.lib, paths.generated):
                build_library(self.path, paths.lib, paths.name, paths.generated)
        else:
            self.path = Path(lib_path)
        if not self.path.exists():
            raise FileNotFoundError(f"{self.path} does not exist; build it with sim.batch.build_library")
        self.lib = ctypes.CDLL(str(self.path))
        # The same lib<p>.so the batch library resolved (rpath $ORIGIN).
        self.library = binding.Library(self.path.parent / f"lib{paths.name}.so",
                                       meta_path if meta_path is not None else paths.meta)
        self.nq, self.np = self.library.nq, self.library.np
        got = (ctypes.c_int * 2)()
        self.lib.hmbatch_dimensions.restype = None
        self.lib.hmbatch_dimensions(got)
        if tuple(got) != (self.nq, self.np):
            raise FileNotFoundError(f"{self.path} was built for (nq, np) = {tuple(got)}, the meta.json says "
                                    f"{(self.nq, self.np)}; rebuild it")
        for fname in ("hmbatch_inverse_dynamics", "hmbatch_forward_dynamics"):
            f = getattr(self.lib, fname)
            f.restype = ctypes.c_int
            f.argtypes = [_DP, ctypes.c_int, ctypes.c_long, _DP, _DP, _DP, _DP, ctypes.POINTER(ctypes.c_long)]

    def _run(self, fname, p, mode, q, dq, third, third_name):
        p = np.ascontiguousarray(p, dtype=np.float64)
        if p.shape != (self.np,):
            raise ValueError(f"p must have shape ({self.np},), got {p.shape}")
        q = _rows(q, None, self.nq, "q")
        n = q.shape[0]
        dq, third = _rows(dq, n, self.nq, "dq"), _rows(third, n, self.nq, third_name)
        out = np.full((n, self.nq), np.nan)
        failed = ctypes.c_long(-1)
        ptr = lambda a: a.ctypes.data_as(_DP)  # noqa: E731
        st = getattr(self.lib, fname)(ptr(p), int(mode), n, ptr(q), ptr(dq), ptr(third), ptr(out),
                                      ctypes.byref(failed))
        if st != 0:
            k = int(failed.value)
            inputs = {"mode": mode, "row": k}
            if 0 <= k < n:
                inputs.update(q=q[k], dq=dq[k], **{third_name: third[k]})
            lib = self.library
            message = lib.status_message(st)
            if st == lib.status_codes.get("ERR_INVALID_PARAMETERS"):
                message += ": " + "; ".join(lib.parameter_problems(p))
            cause = lib._status_class.get(st, LibraryStatusError)
            raise BatchError(st, fname, message, inputs, k, out, cause)
        return out

    def inverse_dynamics(self, p, mode, q, dq, ddq) -> np.ndarray:
        """tau (n, nq) [N m] for q, dq, ddq of shape (n, nq) [rad, rad/s, rad/s^2].

        Raises
        ------
        BatchError
            At the first row the library refuses (``.row``, ``.status``,
            ``.partial`` with the rows before it).
        """
        return self._run("hmbatch_inverse_dynamics", p, mode, q, dq, ddq, "ddq")

    def forward_dynamics(self, p, mode, q, dq, tau) -> np.ndarray:
        """ddq (n, nq) [rad/s^2] for q, dq, tau of shape (n, nq) [rad, rad/s, N m]; see
        :meth:`inverse_dynamics` for errors."""
        return self._run("hmbatch_forward_dynamics", p, mode, q, dq, tau, "tau")
