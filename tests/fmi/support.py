"""The second paths the FMU tests compare against, and a small FMI master.

Nothing here imports ``hmgen.fmi``: the references are hmgen's library
(ctypes) and its C loop, stepped by code that shares nothing with the FMU's
C wrapper, so a mistake in the wrapper (a value reference, an order, a
unit, a held input, a split step) shows as a difference.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import hmgen


@dataclass
class Plant:
    """One mechanism's library with the parameters and mode its FMU was written with."""

    name: str
    lib: object
    p: np.ndarray
    mode: int

    @property
    def nq(self) -> int:
        return self.lib.nq


def rk4_reference(plant: Plant, x0, tau, force, h: float, n: int) -> np.ndarray:
    """Classical RK4 in numpy over the library's forward dynamics, with the
    output-point force ``force`` held constant and the generalised force
    J(q)^T F re-evaluated at every stage.  ``tau`` is one torque held over
    all steps, shape (nq,), or one per step held over it (zero-order hold),
    shape (n, nq).  Returns shape (n + 1, 2 nq)."""
    lib, p, m, nq = plant.lib, plant.p, plant.mode, plant.nq
    force = np.asarray(force, float)
    taus = np.broadcast_to(np.asarray(tau, float), (n, nq))

    def f(x, u):
        if np.any(force):
            u = u + lib.output_force(p, m, x[:nq], force)
        return np.concatenate([x[nq:], lib.forward_dynamics(p, m, x[:nq], x[nq:], u)])

    out = np.empty((n + 1, 2 * nq))
    x = out[0] = np.asarray(x0, float)
    for k in range(n):
        u = taus[k]
        k1 = f(x, u)
        k2 = f(x + 0.5 * h * k1, u)
        k3 = f(x + 0.5 * h * k2, u)
        k4 = f(x + h * k3, u)
        x = out[k + 1] = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return out


def library_rk4_reference(plant: Plant, x0, taus, h: float) -> np.ndarray:
    """hmgen's C loop's integrator: the library's own ``<p>_rk4_step(p, mode,
    x, tau, h, x_next)`` (through ``hmgen.library(name).rk4_step``), one
    call per step with that step's torque held (``taus``, shape (n, nq)).
    Returns shape (n + 1, 2 nq)."""
    lib, p, m = plant.lib, plant.p, plant.mode
    taus = np.asarray(taus, float)
    out = np.empty((len(taus) + 1, 2 * plant.nq))
    x = out[0] = np.asarray(x0, float)
    for k, u in enumerate(taus):
        x = out[k + 1] = lib.rk4_step(p, m, x, u, h)
    return out


def torque_sequence(tau0, h: float, n: int) -> np.ndarray:
    """An open-loop torque per step, t_k = k h: ``tau0`` modulated by +-50 %
    with a different period on each joint.  Shape (n, nq)."""
    tau0 = np.asarray(tau0, float)
    t = np.arange(n)[:, None] * h
    period = 0.7 + 0.3 * np.arange(len(tau0))[None, :]
    return tau0[None, :] * (1.0 + 0.5 * np.sin(2.0 * np.pi * t / period))


def shared_result(folder, key: str, compute) -> np.ndarray:
    """``compute()``, stored as ``folder/key.npy`` and read back by every
    later caller, pytest workers included (one computes, the others wait)."""
    import fcntl
    import os
    from pathlib import Path

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{key}.npy"
    with open(folder / f"{key}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not path.exists():
            tmp = folder / f"{key}.{os.getpid()}.tmp.npy"
            np.save(tmp, compute())
            os.replace(tmp, path)
    return np.load(path)


def stable_equilibrium(plant: Plant, q_start, seconds: float = 5.0, h: float = 1e-3) -> np.ndarray:
    """A stable rest configuration near ``q_start``: the library's RK4 with
    strong viscous damping until the machine hangs still."""
    lib, p, m, nq = plant.lib, plant.p, plant.mode, plant.nq
    x = np.concatenate([np.asarray(q_start, float), np.zeros(nq)])
    c = 20.0 * float(np.max(np.diag(lib.mass_matrix(p, m, x[:nq]))))
    for _ in range(int(round(seconds / h))):
        x = lib.rk4_step(p, m, x, -c * x[nq:], h)
    assert np.max(np.abs(x[nq:])) < 1e-3, f"{plant.name}: did not come to rest ({x[nq:]})"
    return x[:nq]


def swing(plant: Plant, q_start) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A bounded open-loop test motion: released at rest 0.3 rad from a
    stable equilibrium, with constant torques of a tenth of gravity's there
    and a small force on the output point.  Returns (x0, tau, F)."""
    q_eq = stable_equilibrium(plant, q_start)
    q0 = q_eq + 0.3
    g = plant.lib.gravity_vector(plant.p, plant.mode, q0)
    tau = 0.1 * g
    return np.concatenate([q0, np.zeros(plant.nq)]), tau, np.array([0.3, -0.2])


class Log:
    """Collects an FMU's log lines (FMPy logger callback)."""

    def __init__(self):
        self.lines: list[tuple[int, str]] = []

    def fmi2(self, component, instance, status, category, message):
        self.lines.append((int(status), message.decode() if isinstance(message, bytes) else str(message)))

    def fmi3(self, env, status, category, message):
        self.lines.append((int(status), message.decode() if isinstance(message, bytes) else str(message)))

    def fmi2_callbacks(self):
        """FMI 2 callbacks whose logger formats the FMU's printf-style message
        (FMPy's native proxy) and hands it to this log."""
        from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                               fmi2CallbackLoggerTYPE)
        from fmpy import calloc, free
        from fmpy.logging import addLoggerProxy
        from ctypes import byref
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(self.fmi2)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(cb))
        self._keep = cb  # the C side holds pointers into it
        return cb

    def errors(self) -> list[str]:
        return [m for s, m in self.lines if s >= 3]


def value_references(md) -> dict[str, int]:
    return {v.name: v.valueReference for v in md.modelVariables}


def start_values(md) -> dict[str, float]:
    return {v.name: float(v.start) for v in md.modelVariables if v.start is not None}


def plant_of(md, name: str) -> Plant:
    lib = hmgen.library(name)
    start = start_values(md)
    return Plant(name, lib, np.array([start[n] for n in lib.param_names]), int(start["mode"]))
