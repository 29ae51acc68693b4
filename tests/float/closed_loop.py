"""The paper's closed loop (sim/scenarios/paper.toml) with the controller in
float and in double, the plant in double (tests/float/closed_loop.c).

Reads the scenario's numbers (horizon, dt, mode, plant and estimated
parameter files, desired path, gains, phi, initial offsets); types none.
"""

from __future__ import annotations

import ctypes
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import harness
from hmgen.verify import parameters as P

SCENARIO = harness.REPO / "sim" / "scenarios" / "paper.toml"
HERE = Path(__file__).resolve().parent
NQ = 2  # the C harness is the five-bar's; checked against the meta below
MAX_SINES = 8


class _Path(ctypes.Structure):
    _fields_ = [("offset", ctypes.c_double * NQ), ("rate", ctypes.c_double * NQ), ("nsines", ctypes.c_int * NQ),
                ("amplitude", (ctypes.c_double * MAX_SINES) * NQ), ("omega", (ctypes.c_double * MAX_SINES) * NQ),
                ("phase", (ctypes.c_double * MAX_SINES) * NQ)]


class _Controller(ctypes.Structure):
    _fields_ = [("law", ctypes.c_int), ("use_float", ctypes.c_int), ("reduce_turns", ctypes.c_int),
                ("Kp", ctypes.c_double * NQ), ("Kv", ctypes.c_double * NQ), ("P", ctypes.c_double * NQ),
                ("Ks", ctypes.c_double * NQ), ("phi", ctypes.c_double)]


LAWS = {"computed_torque": 0, "sliding_mode": 1}


@dataclass(frozen=True)
class Case:
    name: str
    label: str
    law: str
    model: str  # key of [models]
    phi: float  # sliding mode only


def paper_cases() -> list[Case]:
    """The scenario's sampled computed-torque (Table 2 model) and sliding-mode
    cases, the latter with its boundary layer and with sgn."""
    sc = scenario()
    phi = float(sc["controller"]["sliding_mode"]["phi"])
    out = []
    for c in sc["case"]:
        if c.get("control") != "sampled" or any(k in c for k in ("Kp", "Kv", "P", "Ks", "phi")):
            continue  # continuous-control and re-tuned variants are not the paper's
        if c["controller"] not in ("computed_torque", "sliding_mode"):
            continue  # the adaptive law is not one of the paper's, and has no float loop here
        bl = bool(c.get("boundary_layer", False))
        out.append(Case(c["name"], c["label"], c["controller"], c["model"], phi if bl else 0.0))
    return out


def scenario(path: Path = SCENARIO) -> dict:
    return tomllib.loads(Path(path).read_text(encoding="utf-8"))


class Loop:
    def __init__(self, path: Path = SCENARIO):
        self.meta = harness.load_meta("fivebar")
        if int(self.meta["dimensions"]["nq"]) != NQ:
            raise ValueError(f"closed_loop.c is written for nq = {NQ}, the five-bar meta says "
                             f"{self.meta['dimensions']['nq']}")
        self.sc = scenario(path)
        self.base = Path(path).resolve().parent
        g = harness.cbuild.paths("fivebar").generated
        so = harness.cached_shared("hm_closed_loop", [*harness.library_sources(self.meta, g),
                                                      HERE / "closed_loop.c"], g)
        self.lib = ctypes.CDLL(str(so))
        dp = ctypes.POINTER(ctypes.c_double)
        self.lib.cl_run.restype = ctypes.c_int
        self.lib.cl_run.argtypes = [dp, dp, ctypes.c_int, ctypes.POINTER(_Path), ctypes.POINTER(_Controller),
                                    ctypes.c_double, ctypes.c_long, dp, dp, dp, ctypes.POINTER(ctypes.c_long)]
        sim = self.sc["simulation"]
        self.dt, self.horizon, self.mode = float(sim["dt"]), float(sim["horizon"]), int(sim["mode"])
        if int(sim.get("substeps", 1)) != 1:
            raise ValueError("closed_loop.c runs one RK4 step per control period; the scenario asks for "
                             f"substeps = {sim['substeps']}")
        self.path = _Path()
        for i, qn in enumerate(self.meta["q_ind"]):
            tr = self.sc["trajectory"][qn]
            self.path.offset[i], self.path.rate[i] = float(tr["offset"]), float(tr["rate"])
            self.path.nsines[i] = len(tr["amplitude"])
            for k, (a, w, ph) in enumerate(zip(tr["amplitude"], tr["omega"], tr["phase"], strict=True)):
                self.path.amplitude[i][k], self.path.omega[i][k], self.path.phase[i][k] = a, w, ph

    def params(self, key: str) -> np.ndarray:
        return P.load(self.base / self.sc["models"][key], self.meta)

    def x0(self) -> np.ndarray:
        """[q_des(0) + q_offset, dq_des(0) + dq_offset]."""
        q = np.array(self.path.offset[:], float)
        dq = np.array(self.path.rate[:], float)
        for i in range(NQ):
            for k in range(self.path.nsines[i]):
                a, w, ph = self.path.amplitude[i][k], self.path.omega[i][k], self.path.phase[i][k]
                q[i] += a * np.sin(ph)
                dq[i] += a * w * np.cos(ph)
        ini = self.sc.get("initial", {})
        return np.concatenate([q + np.asarray(ini.get("q_offset", [0.0] * NQ), float),
                               dq + np.asarray(ini.get("dq_offset", [0.0] * NQ), float)])

    def run(self, case: Case, use_float: bool, reduce_turns: bool = False, horizon: float | None = None):
        """(e, tau): (n + 1, NQ) tracking error [rad] and torque [N m]."""
        ctl = _Controller()
        ctl.law, ctl.use_float, ctl.reduce_turns = LAWS[case.law], int(use_float), int(reduce_turns)
        gains = self.sc["controller"][case.law]
        for name in ("Kp", "Kv") if case.law == "computed_torque" else ("P", "Ks"):
            getattr(ctl, name)[:] = [float(v) for v in gains[name]]
        ctl.phi = case.phi
        n = int(round((horizon if horizon is not None else self.horizon) / self.dt))
        e = np.zeros((n + 1, NQ))
        tau = np.zeros((n + 1, NQ))
        done = ctypes.c_long(0)
        dp = ctypes.POINTER(ctypes.c_double)
        pp, pm, x0 = (np.ascontiguousarray(a) for a in (self.params("plant"), self.params(case.model), self.x0()))
        st = self.lib.cl_run(pp.ctypes.data_as(dp), pm.ctypes.data_as(dp), self.mode, ctypes.byref(self.path),
                             ctypes.byref(ctl), self.dt, n, x0.ctypes.data_as(dp), e.ctypes.data_as(dp),
                             tau.ctypes.data_as(dp), ctypes.byref(done))
        if st != 0:
            raise RuntimeError(f"{case.name} ({'float' if use_float else 'double'} controller) stopped at sample "
                               f"{done.value} of {n + 1} with status {st}")
        return e, tau


def rms(a) -> np.ndarray:
    return np.sqrt(np.mean(np.asarray(a) ** 2, axis=0))


@dataclass
class Row:
    case: Case
    variant: str  # "float" | "float, turns reduced"
    rms_double: np.ndarray  # [rad] per joint
    rms_float: np.ndarray
    max_traj_diff: np.ndarray  # max |e_float - e_double| [rad]

    @property
    def rel_diff(self) -> np.ndarray:
        return np.abs(self.rms_float - self.rms_double) / self.rms_double


def compare_cases(loop: Loop, horizon: float | None = None, variants=((False, "float"),
                                                                      (True, "float, turns reduced"))):
    rows = []
    for case in paper_cases():
        e64, _ = loop.run(case, False, horizon=horizon)
        for reduce, label in variants:
            e32, _ = loop.run(case, True, reduce, horizon=horizon)
            rows.append(Row(case, label, rms(e64), rms(e32), np.max(np.abs(e32 - e64), axis=0)))
    return rows
