"""ctypes driver of the C simulation loop (sim/csrc/hmsim.c), for any mechanism.

One :func:`Loop.run_case` is one C call: Python preallocates every output
array, C fills it and returns a status.  ``build/libhmsim_<p>.so``
(``codegen.cbuild.paths(name).hmsim``) is hmsim.c compiled against the
mechanism's plant header together with the same generated sources the
verification stamp covers; ``make sim`` builds it, :func:`build_library`
does the same from Python.  The ctypes mirrors of hmsim's structs take their
array sizes from the mechanism's meta.json, and the loaded library is asked
for the sizes it was compiled with, so a mismatch is refused, not read past.

This is the loop's door, so it lives in the runtime with the other C
bindings: sim (through ``hmgen.sim.cloop``) and bench load the loop here.
It knows nothing of the scenario file: :meth:`Loop.run_case` reads the
attributes it needs from any scenario and case object (sim.scenario's, or
the benchmark's own), listed in its docstring.  The C itself stays in
sim/csrc, where sim/sim.mk builds it.
"""

from __future__ import annotations

import ctypes
import os
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hmgen.codegen import cbuild

from .binding import dimensions, load_meta
from .errors import InvalidScenarioError, SimulationFault
from .stale import is_stale
from .stamp import require_verified, stamp_beside

REPO = cbuild.REPO
# hmgen/runtime/ -> hmgen/sim/csrc, in a checkout and in the wheel alike
CSRC = Path(__file__).resolve().parents[1] / "sim" / "csrc"
#: The strict C flags (codegen/cbuild.py owns them).
CSTD = cbuild.FLAGS["strict"]

# Must match sim/csrc/hmsim.h.
MAX_SINES = 32  # HMSIM_MAX_SINES: sine terms per joint of a desired trajectory
COMPUTED_TORQUE, SLIDING_MODE, ADAPTIVE = 0, 1, 2
HMSIM_ERR_CONFIG, HMSIM_ERR_NONFINITE_STATE = -100, -101
#: hmsim_timing.integrator codes; "rk4" is the default, "rk2" (explicit
#: midpoint, half the plant calls) an option whose error
#: bench/closedloop.py measures against RK4.  "rk4" runs a period as one
#: fused library call (<p>_control_step_<law>) where the plant is exactly the
#: controller's model; "rk4-separate" is the same RK4 through the separate
#: law and plant calls, for comparing the two (hmsim.h, HMSIM_RK4_SEPARATE).
INTEGRATORS = {"rk4": 0, "rk2": 1, "rk4-separate": 2}
SOURCES = {0: "none", 1: "controller", 2: "plant (forward dynamics)", 3: "kinematics (dependent coordinates)",
           4: "integrator (non-finite state)", 5: "configuration"}

_D = ctypes.c_double
_DP = ctypes.POINTER(ctypes.c_double)


@dataclass(frozen=True)
class Trajectory:
    """Desired joints ``q_i(t) = offset_i + rate_i t + sum_k A_ik sin(w_ik t + ph_ik)``
    (hmsim_trajectory's law; at most :data:`MAX_SINES` terms per joint)."""

    offset: tuple[float, ...]                # rad, per joint
    rate: tuple[float, ...]                  # rad/s, per joint
    amplitude: tuple[tuple[float, ...], ...]  # rad, per joint
    omega: tuple[tuple[float, ...], ...]      # rad/s, per joint
    phase: tuple[tuple[float, ...], ...]      # rad, per joint

    @property
    def nq(self) -> int:
        return len(self.offset)

    def evaluate(self, t):
        """Return ``(q, dq, ddq)``, each of shape ``t.shape + (nq,)`` [rad, rad/s, rad/s^2]."""
        t = np.asarray(t, dtype=np.float64)
        q = np.empty(t.shape + (self.nq,))
        dq = np.empty_like(q)
        ddq = np.empty_like(q)
        for i in range(self.nq):
            a = self.offset[i] + self.rate[i] * t
            da = np.full_like(t, self.rate[i])
            dda = np.zeros_like(t)
            for A, w, ph in zip(self.amplitude[i], self.omega[i], self.phase[i]):
                s, c = np.sin(w * t + ph), np.cos(w * t + ph)
                a = a + A * s
                da = da + A * w * c
                dda = dda - A * w * w * s
            q[..., i], dq[..., i], ddq[..., i] = a, da, dda
        return q, dq, ddq


class HmsimCvMotor(ctypes.Structure):
    """hmsim.h's hmsim_cv_motor."""

    _fields_ = [("joint", ctypes.c_int), ("inertia_index", ctypes.c_int), ("J", ctypes.c_double),
                ("k", ctypes.c_double), ("omega_sync", ctypes.c_double), ("tau_breakdown", ctypes.c_double),
                ("phase_lock", ctypes.c_int)]


def cv_struct(cv) -> HmsimCvMotor | None:
    """``cv`` is None or has sim.cv_motor.CvMotor's index, inertia_index, J, k,
    omega_sync, tau_breakdown and phase_lock."""
    if cv is None:
        return None
    return HmsimCvMotor(cv.index, cv.inertia_index, cv.J, cv.k, cv.omega_sync, cv.tau_breakdown,
                        1 if cv.phase_lock else 0)


def _interruptible(fn, *args):
    """``fn(*args)`` - one whole case in C - such that Ctrl-C stops the caller
    within a poll period (50 ms) instead of after the case.

    A ctypes call releases the GIL but Python runs signal handlers only
    between bytecodes of the main thread, so a KeyboardInterrupt (or any
    exception a handler raises, e.g. for SIGTERM) would wait for the call to
    return.  On the main thread the call runs in a daemon worker thread and
    the main thread waits in short joins, which a signal interrupts; the
    worker's arguments stay referenced by it, so an abandoned case keeps
    writing into live arrays until the process exits.  The call and its
    arguments are the same as in the main thread, so results are
    bit-identical.  Off the main thread (no signals arrive there) it is a
    plain call.
    """
    if threading.current_thread() is not threading.main_thread():
        return fn(*args)
    box = {}

    def work():
        try:
            box["value"] = fn(*args)
        except BaseException as exc:  # noqa: BLE001 - re-raised in the caller
            box["error"] = exc

    worker = threading.Thread(target=work, name="hmsim-case", daemon=True)
    worker.start()
    while worker.is_alive():
        worker.join(0.05)
    if "error" in box:
        raise box["error"]
    return box["value"]


@dataclass(frozen=True)
class Structs:
    """ctypes mirrors of hmsim.h's structs for one ``nq`` (and ``ntheta``:
    ``controller`` is None when the base-parameter count was not given)."""

    trajectory: type
    controller: type | None
    timing: type
    result: type
    actuation: type | None = None


_STRUCTS: dict[tuple, Structs] = {}


class HmsimLoad(ctypes.Structure):
    """hmsim.h's hmsim_load: a process force on the output point."""

    _fields_ = [("force", _D * 2), ("period", _D), ("start", _D), ("stop", _D), ("ramp", _D)]


def load_struct(load) -> HmsimLoad | None:
    """``load`` is None or has ``force`` (2,) [N], ``period``, ``start``,
    ``stop`` and ``ramp`` [s] (sim.scenario's Load)."""
    if load is None:
        return None
    return HmsimLoad((_D * 2)(*load.force), load.period, load.start, load.stop, load.ramp)


def actuation_struct(act, s: Structs):
    """``act`` is None or sim.scenario's Actuation (viscous, coulomb, coulomb_eps, tau_max)."""
    if act is None:
        return None
    return s.actuation(s.actuation._fields_[0][1](*act.viscous), s.actuation._fields_[1][1](*act.coulomb),
                       act.coulomb_eps, s.actuation._fields_[3][1](*act.tau_max))


def structs(nq: int, max_sines: int = MAX_SINES, ntheta: int | None = None) -> Structs:
    """The struct classes for ``nq`` independent coordinates and ``ntheta``
    base parameters (the controller's adaptive fields; cached)."""
    key = (nq, max_sines, ntheta)
    if key not in _STRUCTS:
        class Trajectory(ctypes.Structure):
            _fields_ = [("offset", _D * nq), ("rate", _D * nq), ("nsines", ctypes.c_int * nq),
                        ("amplitude", (_D * max_sines) * nq), ("omega", (_D * max_sines) * nq),
                        ("phase", (_D * max_sines) * nq)]

        class Controller(ctypes.Structure):
            _fields_ = [("law", ctypes.c_int), ("continuous", ctypes.c_int), ("Kp", _D * nq), ("Kv", _D * nq),
                        ("P", _D * nq), ("Ks", _D * nq), ("phi", _D),
                        ("KD", _D * nq), ("Gamma", _D * (ntheta or 0)), ("theta_hat0", _D * (ntheta or 0)),
                        ("project", ctypes.c_int), ("theta_min", _D * (ntheta or 0)),
                        ("theta_max", _D * (ntheta or 0))]

        class Timing(ctypes.Structure):
            _fields_ = [("dt", _D), ("substeps", ctypes.c_int), ("nsteps", ctypes.c_long), ("mode", ctypes.c_int),
                        ("qdep_every", ctypes.c_long), ("integrator", ctypes.c_int)]

        class Result(ctypes.Structure):
            _fields_ = [("status", ctypes.c_int), ("source", ctypes.c_int), ("step", ctypes.c_long),
                        ("nrows", ctypes.c_long), ("time", _D), ("state", _D * (2 * nq))]

        class Actuation(ctypes.Structure):
            _fields_ = [("viscous", _D * nq), ("coulomb", _D * nq), ("coulomb_eps", _D), ("tau_max", _D * nq)]

        _STRUCTS[key] = Structs(Trajectory, Controller if ntheta is not None else None, Timing, Result, Actuation)
    return _STRUCTS[key]


@dataclass
class Run:
    """One simulated case; arrays have one row per sample ``t_k = k dt``.

    ``qdep`` rows that the loop did not record (``qdep_every`` > 1) are NaN;
    ``qdep_recorded`` marks the others.  ``theta_hat`` (adaptive cases only)
    is the estimate the controller used at each sample, ``theta_hat0`` the
    one it started from.
    """

    case: str
    t: np.ndarray        # (n,) s
    x: np.ndarray        # (n, 2 nq) q [rad], dq [rad/s]
    xdes: np.ndarray     # (n, 3 nq) q_des [rad], dq_des [rad/s], ddq_des [rad/s^2]
    tau: np.ndarray      # (n, nq) N m, torque computed at t_k
    qdep: np.ndarray     # (n, ndep) plant's dependent coordinates [rad; m for a slider]
    complete: bool
    fault: SimulationFault | None = None
    wall_time: float = 0.0  # s, the C call alone
    theta_hat: np.ndarray | None = None   # (n, ntheta), adaptive cases only

    @property
    def nq(self) -> int:
        return self.tau.shape[1]

    @property
    def q(self):
        return self.x[:, :self.nq]

    @property
    def dq(self):
        return self.x[:, self.nq:]

    @property
    def q_des(self):
        return self.xdes[:, :self.nq]

    @property
    def error(self):
        return self.q - self.q_des

    @property
    def qdep_recorded(self) -> np.ndarray:
        return np.all(np.isfinite(self.qdep), axis=1)


def _generated_dir(name: str | None, generated: Path | str | None) -> Path:
    return Path(generated) if generated is not None else cbuild.paths(name).generated


def _name_in(generated: Path) -> str:
    """The mechanism whose meta.json a generated folder holds."""
    metas = sorted(generated.glob("*_meta.json"))
    if len(metas) != 1:
        raise FileNotFoundError(f"{generated} must hold exactly one *_meta.json, found {[m.name for m in metas]}")
    return metas[0].name.removesuffix("_meta.json")


def build_library(out: str | Path | None = None, generated_dir: str | Path | None = None,
                  cc: str | None = None, name: str | None = None) -> Path:
    """Compile ``libhmsim_<p>.so`` with the strict flags (what sim/sim.mk does).

    Parameters
    ----------
    out : path, optional
        Default ``codegen.cbuild.paths(name).hmsim``.
    generated_dir : path, optional
        Folder of the mechanism's generated sources (default: its own).
    cc : str, optional
        Compiler (default ``$CC`` or ``cc``).
    name : str, optional
        Mechanism (default: the one in ``generated_dir``, else the registry's first).
    """
    if name is None and generated_dir is not None:
        name = _name_in(Path(generated_dir))
    gen = _generated_dir(name, generated_dir)
    name = name or cbuild.default_mechanism()
    out = Path(out) if out is not None else cbuild.paths(name).hmsim
    tmp = out.with_name(out.name + f".{os.getpid()}.tmp")
    old_cc = os.environ.get("CC")
    try:
        if cc is not None:
            os.environ["CC"] = cc
        # The double-precision translation unit is the whole model the loop
        # calls (<p>_f32.c, the single-precision twin, is not needed).
        own = gen / f"{name}.c"
        sources = [own] if own.exists() else sorted(gen.glob("*.c"))
        cbuild.compile_shared([CSRC / "hmsim.c", *sources], tmp, include=[gen, CSRC],
                              flags=("strict", "shared", "loop"), defines=[f'HM_PLANT_HEADER="{name}_plant.h"'])
    finally:
        if cc is not None:
            if old_cc is None:
                os.environ.pop("CC", None)
            else:
                os.environ["CC"] = old_cc
    os.replace(tmp, out)
    return out


def library_is_stale(lib: Path, gen: Path) -> bool:
    # Only the loop's own sources go into libhmsim (batch.c does not).
    return is_stale(lib, [*(f for f in gen.iterdir() if f.suffix in (".c", ".h", ".inc")),
                          *CSRC.glob("hmsim.*")])


class Loop:
    """The loaded C loop of one mechanism plus the status messages of the library it embeds.

    Parameters
    ----------
    lib_path : path, optional
        ``libhmsim_<p>.so`` (default ``codegen.cbuild.paths(name).hmsim``).
    generated_dir : path, optional
        The generated sources it was built from (default: the mechanism's);
        a library older than them is refused.
    name : str, optional
        Mechanism (default: the one in ``generated_dir``, else the registry's first).
    build : bool
        Compile the library first if it is missing or stale (default: refuse).
    """

    def __init__(self, lib_path: str | Path | None = None, generated_dir: str | Path | None = None, *,
                 name: str | None = None, build: bool = False, stamp_path: str | Path | None = None,
                 unverified_by: str | None = None):
        if name is None and generated_dir is not None:
            name = _name_in(Path(generated_dir))
        name = name or cbuild.default_mechanism()
        gen = _generated_dir(name, generated_dir)
        self.name = name
        self.path = Path(lib_path) if lib_path is not None else cbuild.paths(name).hmsim
        # The loop compiles the generated sources into itself: it runs only
        # sources the gate has stamped (the stamp lies beside the loop library).
        self.stamp = None if unverified_by else require_verified(gen, stamp_path or stamp_beside(self.path, name))
        if build and (not self.path.exists() or library_is_stale(self.path, gen)):
            build_library(self.path, gen, name=name)
        if not self.path.exists():
            raise FileNotFoundError(f"{self.path} does not exist; run `make sim` (or build it with "
                                    "runtime.cloop.build_library)")
        if library_is_stale(self.path, gen):
            raise FileNotFoundError(f"{self.path} is older than the sources it is built from "
                                    f"({gen}, {CSRC}); rebuild it with `make sim`")
        self.meta = load_meta(gen / f"{name}_meta.json")
        # Unit of each independent coordinate ("rad", "m"), for fault messages.
        self.units = [c.get("unit", "rad") for c in self.meta.get("coordinates", []) if c.get("independent")]
        dims = dimensions(self.meta)
        self.nq, self.ndep, self.np = dims["nq"], dims["ndep"], dims["np"]
        self.ntheta = int(dims.get("ntheta", 0))
        self.lib = ctypes.CDLL(str(self.path))
        got = (ctypes.c_int * 4)()
        self.lib.hmsim_dimensions.restype = None
        self.lib.hmsim_dimensions(got)
        want = (self.nq, self.ndep, self.np, MAX_SINES)
        if tuple(got) != want:
            raise FileNotFoundError(f"{self.path} was compiled for (nq, ndep, np, max sines) = {tuple(got)}, but "
                                    f"{name}_meta.json and MAX_SINES say {want}; rebuild it with `make sim`")
        try:
            ad = self.lib.hmsim_adaptive_dimensions
        except AttributeError:
            raise FileNotFoundError(f"{self.path} predates the adaptive law (no hmsim_adaptive_dimensions); "
                                    "rebuild it with `make sim`") from None
        got2 = (ctypes.c_int * 2)()
        ad.restype = None
        ad(got2)
        if got2[0] != self.ntheta:
            raise FileNotFoundError(f"{self.path} was compiled for ntheta = {got2[0]}, but {name}_meta.json says "
                                    f"{self.ntheta}; rebuild it with `make sim`")
        #: Whether the plant header exports the adaptive law (HMPLANT_ADAPTIVE).
        self.has_adaptive = bool(got2[1])
        self.structs = structs(self.nq, MAX_SINES, self.ntheta)
        S = self.structs
        f = self.lib.hmsim_run
        f.restype = ctypes.c_int
        f.argtypes = [_DP, _DP, ctypes.POINTER(S.trajectory), ctypes.POINTER(S.controller),
                      ctypes.POINTER(S.timing), _DP, _DP, _DP, _DP, _DP, _DP, ctypes.POINTER(S.result)]
        f = self.lib.hmsim_run_loaded
        f.restype = ctypes.c_int
        f.argtypes = [_DP, _DP, ctypes.POINTER(S.trajectory), ctypes.POINTER(S.controller),
                      ctypes.POINTER(S.timing), ctypes.POINTER(HmsimLoad), _DP, _DP, _DP, _DP, _DP, _DP,
                      ctypes.POINTER(S.result)]
        f = self.lib.hmsim_run_actuated
        f.restype = ctypes.c_int
        f.argtypes = [_DP, _DP, ctypes.POINTER(S.trajectory), ctypes.POINTER(S.controller),
                      ctypes.POINTER(S.timing), ctypes.POINTER(HmsimLoad), ctypes.POINTER(S.actuation), _DP, _DP,
                      _DP, _DP, _DP, _DP, ctypes.POINTER(S.result)]
        f = self.lib.hmsim_run_adaptive
        f.restype = ctypes.c_int
        f.argtypes = [_DP, _DP, ctypes.POINTER(S.trajectory), ctypes.POINTER(S.controller),
                      ctypes.POINTER(S.timing), ctypes.POINTER(HmsimLoad), ctypes.POINTER(S.actuation), _DP, _DP,
                      _DP, _DP, _DP, _DP, _DP, ctypes.POINTER(S.result)]
        self.lib.hmsim_base_parameters.restype = ctypes.c_int
        self.lib.hmsim_base_parameters.argtypes = [_DP, _DP]
        f = self.lib.hmsim_run_cv
        f.restype = ctypes.c_int
        f.argtypes = [_DP, _DP, ctypes.POINTER(S.trajectory), ctypes.POINTER(S.controller),
                      ctypes.POINTER(S.timing), ctypes.POINTER(HmsimLoad), ctypes.POINTER(S.actuation),
                      ctypes.POINTER(HmsimCvMotor), _DP, _DP, _DP, _DP, _DP, _DP, _DP, ctypes.POINTER(S.result)]
        self.lib.hmsim_cv_torque.restype = _D
        self.lib.hmsim_cv_torque.argtypes = [ctypes.POINTER(HmsimCvMotor), _D]
        self.lib.hmsim_load_force.restype = ctypes.c_int
        self.lib.hmsim_load_force.argtypes = [ctypes.POINTER(HmsimLoad), _D, _DP]
        self.lib.hmsim_desired.restype = ctypes.c_int
        self.lib.hmsim_desired.argtypes = [ctypes.POINTER(S.trajectory), _D, _DP, _DP, _DP]
        self.lib.hmsim_status_message.restype = ctypes.c_char_p
        self.lib.hmsim_status_message.argtypes = [ctypes.c_int]

    def status_message(self, status: int) -> str:
        if status == HMSIM_ERR_CONFIG:
            return "invalid simulation configuration"
        if status == HMSIM_ERR_NONFINITE_STATE:
            return "non-finite state after an RK4 step"
        return self.lib.hmsim_status_message(int(status)).decode("ascii")

    def trajectory_struct(self, scenario):
        return trajectory_struct(scenario, self.structs)

    def base_parameters(self, p) -> np.ndarray:
        """The base parameters theta (ntheta,) of parameter vector ``p`` (the library's own map)."""
        p = np.ascontiguousarray(p, dtype=np.float64)
        if p.shape != (self.np,):
            raise ValueError(f"p has shape {p.shape}, {self.name} needs ({self.np},)")
        theta = np.zeros(self.ntheta)
        st = self.lib.hmsim_base_parameters(p.ctypes.data_as(_DP), theta.ctypes.data_as(_DP))
        if st != 0:
            raise SimulationFault(st, f"base parameters: {self.status_message(st)}", 0.0, 0, [])
        return theta

    def load_force(self, load, times) -> np.ndarray:
        """The process load's force (len(times), 2) [N], as the loop applies it."""
        ls = load_struct(load)
        out = np.zeros((len(times), 2))
        buf = (_D * 2)()
        for i, tk in enumerate(times):
            self.lib.hmsim_load_force(ctypes.byref(ls), float(tk), buf)
            out[i] = buf[0], buf[1]
        return out

    def run_case(self, scenario, case, raise_on_fault: bool = True,
                 qdep_every: int | None = None, integrator: str = "rk4") -> Run:
        """Simulate ``case`` over the scenario's horizon in one C call.

        ``scenario`` has ``trajectory`` (a :class:`Trajectory`), ``dt``,
        ``substeps``, ``nsteps``, ``mode``, ``output_every``, ``p_plant``
        (np,), ``initial_state()`` (2 nq,) and optionally ``load``,
        ``actuation`` and ``cv_motor`` (None: absent); ``case`` has ``name``,
        ``controller``, ``control``, ``gains``, ``p_model`` (np,),
        ``theta_hat0`` and ``p_geometry`` - sim.scenario's Scenario and Case.

        ``qdep_every`` (default ``scenario.output_every``, the samples the
        saved files keep): record the plant's dependent coordinates only at
        every that many samples (and the last); the others stay NaN.  They
        feed nothing else, so states, torques and metrics do not change; 1
        records every sample.

        ``integrator``: "rk4" (default), "rk2" (explicit midpoint, an
        option: two plant calls per step instead of four, at O(h^2) error)
        or "rk4-separate" (RK4 never through the fused control step).

        Raises
        ------
        SimulationFault
            If the plant or the controller returned a non-OK status (unless
            ``raise_on_fault`` is false: then the partial run is returned
            with ``complete = False`` and ``fault`` set).
        """
        nq = self.nq
        if scenario.initial_state().shape != (2 * nq,):
            raise ValueError(f"scenario has {scenario.initial_state().size // 2} coordinates, the loop of "
                             f"{self.name} {nq}")
        n = scenario.nsteps + 1
        t = np.zeros(n)
        x = np.zeros((n, 2 * nq))
        xdes = np.zeros((n, 3 * nq))
        tau = np.zeros((n, nq))
        qdep = np.full((n, self.ndep), np.nan)
        S = self.structs
        adaptive = case.controller == "adaptive"
        if adaptive and not self.has_adaptive:
            raise ValueError(f"case {case.name!r}: {self.name}'s library has no adaptive law (no HMPLANT_ADAPTIVE "
                             "in its plant header); regenerate it with `make derive`")
        traj = trajectory_struct(scenario, S)
        every = max(int(scenario.output_every), 1) if qdep_every is None else int(qdep_every)
        if integrator not in INTEGRATORS:
            raise InvalidScenarioError(f"integrator must be one of {sorted(INTEGRATORS)}, got {integrator!r}")
        timing = S.timing(scenario.dt, scenario.substeps, scenario.nsteps, scenario.mode, every,
                          INTEGRATORS[integrator])
        p_plant = np.ascontiguousarray(scenario.p_plant, dtype=np.float64)
        p_model = np.ascontiguousarray(case.p_model, dtype=np.float64)
        for what, p in (("plant", p_plant), (f"case {case.name!r} model", p_model)):
            if p.shape != (self.np,):
                raise InvalidScenarioError(f"{what}: p has shape {p.shape}, {self.name} needs ({self.np},)")
        theta = None
        if adaptive:
            # The law's p gives only the geometry and g; the inertial model
            # is the estimate, which starts at the case's model's theta.
            theta0 = self.base_parameters(p_model) if case.theta_hat0 is None else np.asarray(case.theta_hat0, float)
            lo, hi = case.gains.get("theta_min"), case.gains.get("theta_max")
            if lo is not None and not np.all((np.asarray(lo) <= theta0) & (theta0 <= np.asarray(hi))):
                i = int(np.flatnonzero((theta0 < np.asarray(lo)) | (theta0 > np.asarray(hi)))[0])
                raise InvalidScenarioError(
                    f"case {case.name!r}: the initial estimate theta_hat0[{i}] = {theta0[i]:.6g} (from its model's "
                    f"base parameters unless theta_hat0 is given) lies outside its projection box "
                    f"[{lo[i]:.6g}, {hi[i]:.6g}] (theta_min, theta_max)")
            if case.p_geometry is not None:
                p_model = np.ascontiguousarray(case.p_geometry, dtype=np.float64)
            theta = np.zeros((n, self.ntheta))
            ctrl = controller_struct(case, S, theta0)
        else:
            ctrl = controller_struct(case, S)
        x0 = np.ascontiguousarray(scenario.initial_state(), dtype=np.float64)
        res = S.result()
        ptr = lambda a: a.ctypes.data_as(_DP)  # noqa: E731
        t0 = time.perf_counter()
        load = load_struct(getattr(scenario, "load", None))
        act = actuation_struct(getattr(scenario, "actuation", None), S)
        cv = cv_struct(getattr(scenario, "cv_motor", None))
        # One entry point: hmsim_run, _loaded, _actuated and _adaptive are
        # hmsim_run_cv with the parts they lack passed as NULL.
        st = _interruptible(self.lib.hmsim_run_cv, ptr(p_plant), ptr(p_model), ctypes.byref(traj), ctypes.byref(ctrl),
                                   ctypes.byref(timing), ctypes.byref(load) if load is not None else None,
                                   ctypes.byref(act) if act is not None else None,
                                   ctypes.byref(cv) if cv is not None else None, ptr(x0), ptr(t), ptr(x),
                                   ptr(xdes), ptr(tau), ptr(qdep), ptr(theta) if adaptive else None,
                                   ctypes.byref(res))
        wall = time.perf_counter() - t0
        if st == 0:
            return Run(case.name, t, x, xdes, tau, qdep, True, None, wall, theta)
        where = SOURCES.get(res.source, "unknown")
        fault = SimulationFault(st, f"{self.status_message(st)} in {where}, case {case.name!r}",
                                res.time, res.step, list(res.state), units=self.units)
        fault.source = where
        fault.nrows = res.nrows
        if raise_on_fault:
            raise fault
        k = res.nrows
        return Run(case.name, t[:k], x[:k], xdes[:k], tau[:k], qdep[:k], False, fault, wall,
                   None if theta is None else theta[:k])


def trajectory_struct(scenario, s: Structs | None = None):
    """hmsim_trajectory of ``scenario.trajectory`` (a :class:`Trajectory`)."""
    tr = scenario.trajectory
    nq = len(tr.offset)
    s = s or structs(nq)
    out = s.trajectory()
    for i in range(nq):
        out.offset[i] = tr.offset[i]
        out.rate[i] = tr.rate[i]
        out.nsines[i] = len(tr.amplitude[i])
        for k, (a, w, ph) in enumerate(zip(tr.amplitude[i], tr.omega[i], tr.phase[i])):
            out.amplitude[i][k], out.omega[i][k], out.phase[i][k] = a, w, ph
    return out


def controller_struct(case, s: Structs, theta_hat0=None):
    """hmsim_controller of ``case``; ``theta_hat0`` (ntheta,) is the adaptive law's initial estimate."""
    if s.controller is None:
        raise ValueError("controller_struct needs structs(nq, max_sines, ntheta)")
    c = s.controller()
    c.continuous = 1 if case.control == "continuous" else 0
    g = case.gains
    if case.controller == "computed_torque":
        c.law = COMPUTED_TORQUE
        c.Kp[:], c.Kv[:] = g["Kp"], g["Kv"]
    elif case.controller == "adaptive":
        c.law = ADAPTIVE
        c.P[:], c.KD[:], c.Gamma[:] = g["P"], g["KD"], g["Gamma"]
        c.theta_hat0[:] = [float(v) for v in theta_hat0]
        if g.get("theta_min") is not None:
            c.project = 1
            c.theta_min[:], c.theta_max[:] = g["theta_min"], g["theta_max"]
    else:
        c.law = SLIDING_MODE
        c.P[:], c.Ks[:], c.phi = g["P"], g["Ks"], g["phi"]
    return c


def default_loop(name: str | None = None) -> Loop:
    """The mechanism's loop at its build path (or ``$HMSIM_LIB``), compiled on first use."""
    env = os.environ.get("HMSIM_LIB") if name is None else None
    if env:
        return Loop(env)
    return Loop(name=name, build=True)
