"""The library's batch API for many states in one call, for any mechanism.

``libhmbatch_<p>.so`` (runtime/csrc/batch.c) exposes the generated
``<p>_batch_*`` functions of ``lib<p>.so`` under generic names.  Those run
the library's own checks and bodies for every state, vectorised across
states (generated/<p>_batch.h); each state gets its own status.

>>> from hmgen.runtime.batch import Batch
>>> b = Batch()                                   # the five-bar; Batch(name="slidercrank")
>>> tau = b.inverse_dynamics(p, +1, q, dq, ddq)   # q, dq, ddq: (n, nq) -> tau (n, nq)
>>> tau, status = b.inverse_dynamics(p, +1, q, dq, ddq, errors="status")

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
from .stale import is_stale

CSRC = Path(__file__).resolve().parent / "csrc"

_DP = ctypes.POINTER(ctypes.c_double)
# hmbatch_* -> number of state inputs (runtime/csrc/batch.c).
_FUNCTIONS = {"hmbatch_inverse_dynamics": 3, "hmbatch_forward_dynamics": 3, "hmbatch_mass_matrix": 1,
              "hmbatch_regressor": 3}


class BatchError(LibraryStatusError):
    """A state of a batch call failed.

    Attributes (besides those of :class:`LibraryStatusError`)
    ----------
    row : int
        Index of the first failing state.
    partial : numpy.ndarray
        The output array: every state whose status is OK is computed, the
        failed ones are NaN.
    statuses : numpy.ndarray
        (n,) int, each state's status (0 = OK).
    cause : type
        The :mod:`runtime.errors` class the per-call binding would have raised
        for the first failing state.
    """

    def __init__(self, status, function, message, inputs, row, partial, cause, statuses=None):
        super().__init__(status, function, message, inputs)
        self.row, self.partial, self.cause, self.statuses = row, partial, cause, statuses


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
    cbuild.compile_shared([CSRC / "batch.c"], tmp, include=[gen],
                          defines=[f'HM_PLANT_HEADER="{name}_plant.h"', f'HM_BATCH_HEADER="{name}_batch.h"'],
                          link=[f"-L{lib.parent}", "-l" + lib.stem.removeprefix("lib"), "-Wl,-rpath,$ORIGIN"])
    os.replace(tmp, out)
    return out


def _stale(out: Path, lib: Path, gen: Path) -> bool:
    return is_stale(out, [lib, CSRC / "batch.c", *gen.glob("*.h")])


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
    library : runtime.binding.Library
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
            raise FileNotFoundError(f"{self.path} does not exist; build it with runtime.batch.build_library")
        # The same lib<p>.so the batch library resolves (rpath $ORIGIN),
        # loaded first: its stamp check decides whether any of this C runs.
        self.library = binding.Library(self.path.parent / f"lib{paths.name}.so",
                                       meta_path if meta_path is not None else paths.meta)
        self.lib = ctypes.CDLL(str(self.path))
        self.nq, self.np = self.library.nq, self.library.np
        self.ntheta = int(self.library.meta["dimensions"]["ntheta"])
        got = (ctypes.c_int * 3)()
        self.lib.hmbatch_dimensions.restype = None
        self.lib.hmbatch_dimensions(got)
        if tuple(got) != (self.nq, self.np, self.ntheta):
            raise FileNotFoundError(f"{self.path} was built for (nq, np, ntheta) = {tuple(got)}, the meta.json says "
                                    f"{(self.nq, self.np, self.ntheta)}; rebuild it")
        self.lib.hmbatch_isa.restype = ctypes.c_char_p
        self.lib.hmbatch_isa.argtypes = []
        #: The instruction set the library's state loops run with ("avx512f", "avx2", "sse2", "scalar").
        self.isa = self.lib.hmbatch_isa().decode()
        for fname, n_in in _FUNCTIONS.items():
            f = getattr(self.lib, fname)
            f.restype = ctypes.c_int
            f.argtypes = [_DP, ctypes.c_int, ctypes.c_size_t, *[_DP] * n_in, _DP, ctypes.POINTER(ctypes.c_int)]

    def _run(self, fname, p, mode, inputs: dict, out_shape: tuple, errors: str):
        if errors not in ("raise", "status"):
            raise ValueError(f"errors must be 'raise' or 'status', got {errors!r}")
        p = np.ascontiguousarray(p, dtype=np.float64)
        if p.shape != (self.np,):
            raise ValueError(f"p must have shape ({self.np},), got {p.shape}")
        names = list(inputs)
        first = _rows(inputs[names[0]], None, self.nq, names[0])
        n = first.shape[0]
        arrays = [first] + [_rows(inputs[k], n, self.nq, k) for k in names[1:]]
        size = int(np.prod(out_shape))
        out = np.full((n, size), np.nan)
        status = np.zeros(n, dtype=np.intc)
        ptr = lambda a: a.ctypes.data_as(_DP)  # noqa: E731
        st = getattr(self.lib, fname)(ptr(p), int(mode), n, *map(ptr, arrays), ptr(out),
                                      status.ctypes.data_as(ctypes.POINTER(ctypes.c_int)))
        # Matrices are column-major per state (the library's storage order).
        result = out.reshape((n, *out_shape[::-1])).transpose(0, *range(len(out_shape), 0, -1)) \
            if len(out_shape) > 1 else out
        if errors == "status":
            return result, status
        if st != 0:
            bad = np.flatnonzero(status != 0)
            k = int(bad[0]) if bad.size else -1
            inputs_k = {"mode": mode, "row": k}
            if 0 <= k < n:
                inputs_k.update({nm: a[k] for nm, a in zip(names, arrays)})
            lib = self.library
            message = lib.status_message(st)
            if st == lib.status_codes.get("ERR_INVALID_PARAMETERS"):
                message += ": " + "; ".join(lib.parameter_problems(p))
            if bad.size > 1:
                message += f" (and {bad.size - 1} more of {n} states failed)"
            cause = lib._status_class.get(st, LibraryStatusError)
            raise BatchError(st, fname, message, inputs_k, k, result, cause, status)
        return result

    def inverse_dynamics(self, p, mode, q, dq, ddq, errors: str = "raise"):
        """tau (n, nq) [N m] for q, dq, ddq of shape (n, nq) [rad, rad/s, rad/s^2].

        ``errors="status"`` returns ``(tau, status)`` instead of raising,
        with ``status`` (n,) the library status of each state (0 = OK) and
        NaN rows where it is not.

        Raises
        ------
        BatchError
            When a state fails (``.row`` the first, ``.statuses`` all,
            ``.partial`` the output with NaN rows for the failed states).
        """
        return self._run("hmbatch_inverse_dynamics", p, mode, {"q": q, "dq": dq, "ddq": ddq}, (self.nq,), errors)

    def forward_dynamics(self, p, mode, q, dq, tau, errors: str = "raise"):
        """ddq (n, nq) [rad/s^2] for q, dq, tau of shape (n, nq) [rad, rad/s, N m]; see
        :meth:`inverse_dynamics` for ``errors``."""
        return self._run("hmbatch_forward_dynamics", p, mode, {"q": q, "dq": dq, "tau": tau}, (self.nq,), errors)

    def mass_matrix(self, p, mode, q, errors: str = "raise"):
        """D (n, nq, nq) [kg m^2] for q of shape (n, nq) [rad]; see :meth:`inverse_dynamics`."""
        return self._run("hmbatch_mass_matrix", p, mode, {"q": q}, (self.nq, self.nq), errors)

    def regressor(self, p, mode, q, dq, ddq, errors: str = "raise"):
        """Y (n, nq, ntheta) with tau = Y theta, for q, dq, ddq of shape (n, nq); see
        :meth:`inverse_dynamics`."""
        return self._run("hmbatch_regressor", p, mode, {"q": q, "dq": dq, "ddq": ddq}, (self.nq, self.ntheta), errors)
