"""ctypes driver of the C simulation loop ``build/libhmsim.so`` (sim/csrc/hmsim.c).

One :func:`run_case` is one C call: Python preallocates every output array,
C fills it and returns a status.  ``libhmsim.so`` is compiled from
``sim/csrc/hmsim.c`` together with the same ``generated/*.c`` sources the
verification stamp covers (``make sim`` builds it; :func:`build_library`
does the same for tests).
"""

from __future__ import annotations

import ctypes
import os
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import SimulationFault
from .scenario import MAX_SINES, NQ, Case, Scenario

REPO = Path(__file__).resolve().parent.parent
CSRC = Path(__file__).resolve().parent / "csrc"
DEFAULT_LIB = REPO / "build" / "libhmsim.so"
CSTD = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic"]

# Must match sim/csrc/hmsim.h.
COMPUTED_TORQUE, SLIDING_MODE = 0, 1
HMSIM_ERR_CONFIG, HMSIM_ERR_NONFINITE_STATE = -100, -101
SOURCES = {0: "none", 1: "controller", 2: "plant (fivebar_forward_dynamics)",
           3: "kinematics (fivebar_dependent_angles)", 4: "integrator (non-finite state)", 5: "configuration"}

_D = ctypes.c_double
_DP = ctypes.POINTER(ctypes.c_double)


class HmsimTrajectory(ctypes.Structure):
    _fields_ = [("offset", _D * NQ), ("rate", _D * NQ), ("nsines", ctypes.c_int * NQ),
                ("amplitude", (_D * MAX_SINES) * NQ), ("omega", (_D * MAX_SINES) * NQ),
                ("phase", (_D * MAX_SINES) * NQ)]


class HmsimController(ctypes.Structure):
    _fields_ = [("law", ctypes.c_int), ("continuous", ctypes.c_int), ("Kp", _D * NQ), ("Kv", _D * NQ),
                ("P", _D * NQ), ("Ks", _D * NQ), ("phi", _D)]


class HmsimTiming(ctypes.Structure):
    _fields_ = [("dt", _D), ("substeps", ctypes.c_int), ("nsteps", ctypes.c_long), ("mode", ctypes.c_int)]


class HmsimResult(ctypes.Structure):
    _fields_ = [("status", ctypes.c_int), ("source", ctypes.c_int), ("step", ctypes.c_long),
                ("nrows", ctypes.c_long), ("time", _D), ("state", _D * 4)]


@dataclass
class Run:
    """One simulated case; arrays have one row per sample ``t_k = k dt``."""

    case: str
    t: np.ndarray        # (n,) s
    x: np.ndarray        # (n, 4) q1 q2 [rad], dq1 dq2 [rad/s]
    xdes: np.ndarray     # (n, 6) q_des [rad], dq_des [rad/s], ddq_des [rad/s^2]
    tau: np.ndarray      # (n, 2) N m, torque computed at t_k
    q34: np.ndarray      # (n, 2) rad, plant's dependent angles
    complete: bool
    fault: SimulationFault | None = None
    wall_time: float = 0.0  # s, the C call alone

    @property
    def q(self):
        return self.x[:, :NQ]

    @property
    def dq(self):
        return self.x[:, NQ:]

    @property
    def q_des(self):
        return self.xdes[:, :NQ]

    @property
    def error(self):
        return self.q - self.q_des


def build_library(out: str | Path = DEFAULT_LIB, generated_dir: str | Path = REPO / "generated",
                  cc: str | None = None) -> Path:
    """Compile ``libhmsim.so`` with the strict flags (what ``make`` does in sim/sim.mk)."""
    out, gen = Path(out), Path(generated_dir)
    out.parent.mkdir(parents=True, exist_ok=True)
    srcs = sorted(str(p) for p in gen.glob("*.c"))
    tmp = out.with_name(out.name + f".{os.getpid()}.tmp")
    cmd = [cc or os.environ.get("CC", "cc"), *CSTD, "-fPIC", "-shared", "-o", str(tmp), str(CSRC / "hmsim.c"),
           *srcs, f"-I{gen}", f"-I{CSRC}", "-lm"]
    subprocess.run(cmd, check=True)
    os.replace(tmp, out)
    return out


class Loop:
    """The loaded C loop plus the status messages of the library it embeds."""

    def __init__(self, lib_path: str | Path = DEFAULT_LIB, generated_dir: str | Path = REPO / "generated"):
        self.path = Path(lib_path)
        if not self.path.exists():
            raise FileNotFoundError(f"{self.path} does not exist; run `make sim` (or build it with "
                                    "sim.cloop.build_library)")
        gen = Path(generated_dir)
        newest = max((f.stat().st_mtime for f in gen.iterdir() if f.suffix in (".c", ".h")), default=0.0)
        # Only the loop's own sources go into libhmsim.so (batch.c does not).
        newest = max([newest] + [f.stat().st_mtime for f in CSRC.glob("hmsim.*")])
        if self.path.stat().st_mtime < newest:
            raise FileNotFoundError(f"{self.path} is older than the sources it is built from "
                                    f"({gen}, {CSRC}); rebuild it with `make sim`")
        self.lib = ctypes.CDLL(str(self.path))
        f = self.lib.hmsim_run
        f.restype = ctypes.c_int
        f.argtypes = [_DP, _DP, ctypes.POINTER(HmsimTrajectory), ctypes.POINTER(HmsimController),
                      ctypes.POINTER(HmsimTiming), _DP, _DP, _DP, _DP, _DP, _DP, ctypes.POINTER(HmsimResult)]
        self.lib.hmsim_desired.restype = ctypes.c_int
        self.lib.hmsim_desired.argtypes = [ctypes.POINTER(HmsimTrajectory), _D, _DP, _DP, _DP]
        self.lib.fivebar_status_message.restype = ctypes.c_char_p
        self.lib.fivebar_status_message.argtypes = [ctypes.c_int]

    def status_message(self, status: int) -> str:
        if status == HMSIM_ERR_CONFIG:
            return "invalid simulation configuration"
        if status == HMSIM_ERR_NONFINITE_STATE:
            return "non-finite state after an RK4 step"
        return self.lib.fivebar_status_message(int(status)).decode("ascii")

    def run_case(self, scenario: Scenario, case: Case, raise_on_fault: bool = True) -> Run:
        """Simulate ``case`` over the scenario's horizon in one C call.

        Raises
        ------
        SimulationFault
            If the plant or the controller returned a non-OK status (unless
            ``raise_on_fault`` is false: then the partial run is returned
            with ``complete = False`` and ``fault`` set).
        """
        import time

        n = scenario.nsteps + 1
        t = np.zeros(n)
        x = np.zeros((n, 4))
        xdes = np.zeros((n, 6))
        tau = np.zeros((n, NQ))
        q34 = np.zeros((n, NQ))
        traj = trajectory_struct(scenario)
        ctrl = controller_struct(case)
        timing = HmsimTiming(scenario.dt, scenario.substeps, scenario.nsteps, scenario.mode)
        p_plant = np.ascontiguousarray(scenario.p_plant, dtype=np.float64)
        p_model = np.ascontiguousarray(case.p_model, dtype=np.float64)
        x0 = np.ascontiguousarray(scenario.initial_state(), dtype=np.float64)
        res = HmsimResult()
        ptr = lambda a: a.ctypes.data_as(_DP)  # noqa: E731
        t0 = time.perf_counter()
        st = self.lib.hmsim_run(ptr(p_plant), ptr(p_model), ctypes.byref(traj), ctypes.byref(ctrl),
                                ctypes.byref(timing), ptr(x0), ptr(t), ptr(x), ptr(xdes), ptr(tau), ptr(q34),
                                ctypes.byref(res))
        wall = time.perf_counter() - t0
        if st == 0:
            return Run(case.name, t, x, xdes, tau, q34, True, None, wall)
        where = SOURCES.get(res.source, "unknown")
        fault = SimulationFault(st, f"{self.status_message(st)} in {where}, case {case.name!r}",
                                res.time, res.step, list(res.state))
        fault.source = where
        fault.nrows = res.nrows
        if raise_on_fault:
            raise fault
        k = res.nrows
        return Run(case.name, t[:k], x[:k], xdes[:k], tau[:k], q34[:k], False, fault, wall)


def trajectory_struct(scenario: Scenario) -> HmsimTrajectory:
    tr = scenario.trajectory
    s = HmsimTrajectory()
    for i in range(NQ):
        s.offset[i] = tr.offset[i]
        s.rate[i] = tr.rate[i]
        s.nsines[i] = len(tr.amplitude[i])
        for k, (a, w, ph) in enumerate(zip(tr.amplitude[i], tr.omega[i], tr.phase[i])):
            s.amplitude[i][k], s.omega[i][k], s.phase[i][k] = a, w, ph
    return s


def controller_struct(case: Case) -> HmsimController:
    c = HmsimController()
    c.continuous = 1 if case.control == "continuous" else 0
    g = case.gains
    if case.controller == "computed_torque":
        c.law = COMPUTED_TORQUE
        c.Kp[:], c.Kv[:] = g["Kp"], g["Kv"]
    else:
        c.law = SLIDING_MODE
        c.P[:], c.Ks[:], c.phi = g["P"], g["Ks"], g["phi"]
    return c




def default_loop() -> Loop:
    return Loop(os.environ.get("HMSIM_LIB", DEFAULT_LIB))


