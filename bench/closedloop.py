"""10 s of the paper's sliding-mode scenario: our C loop vs a MuJoCo loop.

* ours: ``runtime.cloop`` (build/libhmsim.so): controller sampled at dt = 1e-4 s
  with zero-order hold, plant integrated by RK4 with the validated-model
  fivebar_model_forward_dynamics (parameters checked once per run), q_dep
  recorded every ``output_every`` samples (the default), the whole horizon in
  one C call.  The RK2 option (explicit midpoint, 2 plant calls per step) is
  timed next to it with its error against RK4.
* MuJoCo, Python loop: the MJCF plant stepped by ``mj_step`` with MuJoCo's
  RK4 integrator at the same dt; the same controller (fivebar_sliding_mode of
  our library through runtime.binding, estimated parameters, sgn(s)) evaluated in
  Python every step from MuJoCo's q1, q2, dq1, dq2 - what a user who takes
  MuJoCo as the plant and our law as the controller would run.
* MuJoCo, C rollout: ``mujoco.rollout`` replays our loop's torque sequence
  open loop, so MuJoCo's own stepping cost is measured without Python.

The two closed loops simulate the same machine with different loop-closure
treatments (exact reduced coordinates vs a soft constraint), so their
trajectories agree closely but not bit for bit; the report gives the
largest joint-1/2 difference next to the times.

The benchmark sits below sim (it reaches the C through the runtime only),
so it reads the two cases it times from ``sim/scenarios/paper.toml`` itself
(:func:`scenario`): only the tables the loop takes, without sim.scenario's
validation, since the file is the shipped one that sim's tests validate.
tests/bench/test_closedloop_workload_is_the_scenarios.py checks that this
reading equals sim.scenario's field by field and that both give the same
run, bit for bit.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from hmgen.codegen import cbuild
from hmgen.runtime.binding import load_meta
from hmgen.runtime.cloop import Loop, Trajectory
from hmgen.runtime.errors import InvalidScenarioError
from hmgen.runtime.params import load_params
from hmgen.runtime.textfile import read_toml

from .harness import REPO, stats

SCENARIO = REPO / "sim" / "scenarios" / "paper.toml"
CASE = "smc_estimated"
SMOOTH_CASE = "smc_estimated_boundary_layer"


@dataclasses.dataclass(frozen=True, eq=False)
class Case:
    """The fields of a sliding-mode case that ``Loop.run_case`` reads."""

    name: str
    controller: str
    control: str
    gains: dict          # P (nq,) 1/s, Ks (nq,) N m, phi rad/s (0: sgn(s))
    p_model: np.ndarray  # (np,) the controller's parameters
    theta_hat0: tuple | None = None
    p_geometry: np.ndarray | None = None


@dataclasses.dataclass(frozen=True, eq=False)
class Workload:
    """The scenario's timing, plant, desired motion and the timed cases, as the C loop takes them."""

    horizon: float       # s
    dt: float            # s
    substeps: int
    nsteps: int
    mode: int
    output_every: int
    p_plant: np.ndarray  # (np,)
    trajectory: Trajectory
    q_offset: tuple      # rad, initial q - q_des(0)
    dq_offset: tuple     # rad/s
    cases: dict          # name -> Case

    def initial_state(self) -> np.ndarray:
        q, dq, _ = self.trajectory.evaluate(0.0)
        return np.concatenate([q + np.array(self.q_offset), dq + np.array(self.dq_offset)])

    def case(self, name: str) -> Case:
        return self.cases[name]


def read_workload(path=SCENARIO, names=(CASE, SMOOTH_CASE)) -> Workload:
    """The sliding-mode cases ``names`` of a scenario file, with sim.scenario's
    defaults (substeps 1, output_every 1, mode the meta's first, phi 0 without
    a boundary layer).  A case that is missing or not sliding mode is refused
    naming it, since the benchmark's MuJoCo twin runs that law only."""
    doc = read_toml(path, "scenario", InvalidScenarioError)
    mech = doc.get("mechanism") or cbuild.default_mechanism()
    meta = load_meta(cbuild.paths(mech).generated / f"{mech}_meta.json")
    q_names = meta.get("q_ind") or [f"q{i + 1}" for i in range(int((meta.get("dimensions") or meta)["nq"]))]
    simulation = doc["simulation"]
    dt, horizon = float(simulation["dt"]), float(simulation["horizon"])
    tr = [doc["trajectory"][q] for q in q_names]
    traj = Trajectory(tuple(float(t["offset"]) for t in tr), tuple(float(t["rate"]) for t in tr),
                      tuple(tuple(map(float, t.get("amplitude", ()))) for t in tr),
                      tuple(tuple(map(float, t.get("omega", ()))) for t in tr),
                      tuple(tuple(map(float, t.get("phase", [0.0] * len(t.get("amplitude", ()))))) for t in tr))
    ini = doc.get("initial", {})
    models = doc["models"]
    smc = doc.get("controller", {}).get("sliding_mode", {})
    cases = {}
    for name in names:
        c = next((c for c in doc.get("case", ()) if c.get("name") == name), None)
        if c is None or c.get("controller") != "sliding_mode":
            raise InvalidScenarioError(f"{path}: case {name!r}: the benchmark times a sliding_mode case of that "
                                       "name, and the scenario has none")
        bl = bool(c.get("boundary_layer", False))
        gains = {"P": tuple(map(float, c.get("P", smc["P"]))), "Ks": tuple(map(float, c.get("Ks", smc["Ks"]))),
                 "phi": float(c.get("phi", smc.get("phi", 0.0))) if bl else 0.0}
        cases[name] = Case(name, "sliding_mode", c.get("control", "sampled"), gains,
                           load_params(path.parent / models[c["model"]], mech))
    return Workload(horizon=horizon, dt=dt, substeps=int(simulation.get("substeps", 1)), nsteps=int(round(horizon / dt)),
                    mode=int(simulation.get("mode", meta.get("modes", {"values": [1]})["values"][0])),
                    output_every=int(simulation.get("output_every", 1)),
                    p_plant=load_params(path.parent / models["plant"], mech), trajectory=traj,
                    q_offset=tuple(map(float, ini.get("q_offset", [0.0] * len(q_names)))),
                    dq_offset=tuple(map(float, ini.get("dq_offset", [0.0] * len(q_names)))), cases=cases)


def scenario(horizon: float | None = None) -> Workload:
    sc = read_workload()
    if horizon is not None and horizon < sc.horizon:
        sc = dataclasses.replace(sc, horizon=horizon, nsteps=int(round(horizon / sc.dt)))
    return sc


def _cpu() -> float:
    """CPU seconds of the whole process.  Loop.run_case runs the C call in a
    worker thread when called from the main thread (so that Ctrl-C stops
    it), so this thread's clock would miss the work; the main thread only
    waits in short joins meanwhile."""
    return time.process_time()


def _loop() -> Loop:
    """The mechanism's libhmsim_<p>.so, compiled first if missing or older
    than its sources (runtime.cloop.Loop's own check)."""
    return Loop(build=True)


def run_ours(sc, repeats: int, qdep_every: int | None = None) -> dict:
    """Seconds per run of the case: the C call's wall time (``Run.wall_time``)
    and the process's CPU time around ``run_case`` (the time it ran, not the
    time other jobs held the core).  ``qdep_every`` None: the loop's default
    (``output_every``).  Also ``rk2_option``: see :func:`integrator_option`."""
    loop = _loop()
    case = sc.case(CASE)
    walls, cpus, run = [], [], None
    for _ in range(repeats):
        c0 = _cpu()
        run = loop.run_case(sc, case, qdep_every=qdep_every)
        cpus.append(_cpu() - c0)
        walls.append(run.wall_time)
    s = stats(np.array(walls))
    every = int(qdep_every) if qdep_every is not None else max(int(sc.output_every), 1)
    return {"seconds": s, "cpu_seconds": stats(np.array(cpus)), "steps": sc.nsteps,
            "matched_model": matched_model(loop, sc, case, repeats, qdep_every),
            "ns_per_step": s["median"] / sc.nsteps * 1e9, "real_time_factor": sc.horizon / s["median"], "run": run,
            "max_abs_error": float(np.max(np.abs(run.error))), "qdep_every": every,
            "rk2_option": integrator_option(sc, max(3, repeats // 2), reference=run)}


def matched_model(loop, sc, case, repeats: int, qdep_every: int | None = None) -> dict:
    """The case with the plant's own parameters as the controller's model,
    where the loop runs a period as one fused call (<p>_control_step_<law>),
    timed against the same RK4 through the separate calls (CPU seconds per
    run, interleaved), and their largest state difference."""
    exact = dataclasses.replace(case, name=case.name + "_exact_model", p_model=np.array(sc.p_plant))
    cpus: dict = {"rk4": [], "rk4-separate": []}
    runs = {}
    for _ in range(repeats):
        for integ in cpus:
            c0 = _cpu()
            runs[integ] = loop.run_case(sc, exact, qdep_every=qdep_every, integrator=integ)
            cpus[integ].append(_cpu() - c0)
    diff = float(np.max(np.abs(runs["rk4"].x - runs["rk4-separate"].x)))
    return {"fused": stats(np.array(cpus["rk4"])), "separate": stats(np.array(cpus["rk4-separate"])),
            "max_abs_state_difference": diff}


def integrator_option(sc, repeats: int, reference=None) -> dict:
    """The RK2 option (explicit midpoint) against the default RK4, repeats
    interleaved in this process: CPU time of each and RK2's deviation from
    the RK4 run (max |q_rk2 - q_rk4| over the horizon, and the two tracking
    errors).  The sampled sgn(s) law switches on the state, so the deviation
    is that of two closed loops, not RK2's truncation error alone."""
    loop = _loop()
    case = sc.case(CASE)
    cpu = {"rk4": [], "rk2": []}
    runs = {}
    for _ in range(repeats):
        for name in cpu:
            c0 = _cpu()
            runs[name] = loop.run_case(sc, case, integrator=name)
            cpu[name].append(_cpu() - c0)
    rk4 = reference if reference is not None else runs["rk4"]
    rk2 = runs["rk2"]
    nq = rk4.nq
    # The boundary-layer variant of the same law is smooth, so there the
    # difference is RK2's truncation error.
    smooth = sc.case(SMOOTH_CASE)
    s4, s2 = loop.run_case(sc, smooth), loop.run_case(sc, smooth, integrator="rk2")
    return {"smooth_case": SMOOTH_CASE,
            "smooth_max_abs_q_diff_vs_rk4": float(np.max(np.abs(s2.x[:, :nq] - s4.x[:, :nq]))),
            "smooth_max_abs_dq_diff_vs_rk4": float(np.max(np.abs(s2.x[:, nq:] - s4.x[:, nq:]))),
            "smooth_max_abs_error_rk4": float(np.max(np.abs(s4.error))),
"rk4_cpu_seconds": stats(np.array(cpu["rk4"])), "rk2_cpu_seconds": stats(np.array(cpu["rk2"])),
            "rk2_relative_cpu": float(np.median(np.array(cpu["rk2"]) / np.array(cpu["rk4"]))),
            "max_abs_q_diff_vs_rk4": float(np.max(np.abs(rk2.x[:, :nq] - rk4.x[:, :nq]))),
            "max_abs_dq_diff_vs_rk4": float(np.max(np.abs(rk2.x[:, nq:] - rk4.x[:, nq:]))),
            "max_abs_error_rk4": float(np.max(np.abs(rk4.error))),
            "max_abs_error_rk2": float(np.max(np.abs(rk2.error)))}


def qdep_variants(sc, repeats: int) -> dict:
    """The loop with q_dep recorded every sample, every ``output_every``
    samples and only at the ends, repeats interleaved in this process; each
    variant's CPU time relative to every-sample within the same repeat.
    Checks that the states do not change (q_dep feeds nothing)."""
    loop = _loop()
    case = sc.case(CASE)
    everies = {"every sample": 1, f"every {sc.output_every} samples (output_every)": max(int(sc.output_every), 1),
               "first and last only": sc.nsteps}
    cpu = {k: [] for k in everies}
    ref = None
    for _ in range(repeats):
        for name, every in everies.items():
            c0 = _cpu()
            run = loop.run_case(sc, case, qdep_every=every)
            cpu[name].append(_cpu() - c0)
            if ref is None:
                ref = run
            elif not (np.array_equal(run.x, ref.x) and np.array_equal(run.tau, ref.tau)):
                raise AssertionError(f"qdep_every={every} changed the simulated states or torques")
    base = np.array(cpu["every sample"])
    return {name: {"qdep_every": every, "cpu_seconds": stats(np.array(cpu[name])),
                   "ns_per_step": float(np.median(cpu[name])) / sc.nsteps * 1e9,
                   "relative_to_every_sample": float(np.median(np.array(cpu[name]) / base))}
            for name, every in everies.items()}


def instruction_profile(horizon: float = 0.2, qdep_every: int | None = None, integrator: str = "rk4") -> dict | None:
    """Instructions per closed-loop step by part (callgrind, inclusive,
    collected inside hmsim's loop only) over a short horizon; deterministic,
    so it says where the time goes even on a loaded machine.  ``qdep_every``
    None: the loop's default (``output_every``).  Each part counts the
    library's flat and validated-model forms of its function.  None without
    valgrind."""
    import re
    import shutil
    import subprocess
    import sys
    import tempfile

    if not shutil.which("valgrind") or not shutil.which("callgrind_annotate"):
        return None
    sc = scenario(horizon)
    every = int(qdep_every) if qdep_every is not None else max(int(sc.output_every), 1)
    driver = ("import sys\nfrom hmgen.bench import closedloop as c\nsc = c.scenario(float(sys.argv[1]))\n"
              "c._loop().run_case(sc, sc.case(c.CASE), qdep_every=int(sys.argv[2]), integrator=sys.argv[3])\n")
    with tempfile.TemporaryDirectory() as tmp:
        out = f"{tmp}/cg.out"
        subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}",
                        "--toggle-collect=hmsim_run_cv", sys.executable, "-c", driver, repr(horizon),
                        str(every), integrator], check=True, capture_output=True, cwd=REPO)
        text = subprocess.run(["callgrind_annotate", "--inclusive=yes", "--threshold=100", out], check=True,
                              capture_output=True, text=True).stdout
    incl = {}
    for m in re.finditer(r"^\s*([\d,]+) \(\s*[\d.]+%\)\s+\S*?:(\w+) \[", text, re.M):
        incl.setdefault(m.group(2), int(m.group(1).replace(",", "")))
    steps = sc.nsteps
    total = incl.get("hmsim_run_cv", 0)  # every entry point of the loop is hmsim_run_cv with NULL parts
    if total == 0:
        # Seen with valgrind 3.19: entered through libffi's call sequence, the
        # loop's frames are charged to libffi, so nothing is inside the toggle.
        return {"unavailable": "callgrind attributed no instructions to hmsim_run_cv (called through "
                               "ctypes/libffi, " + _valgrind_version() + "); no per-part profile"}
    prefix = cbuild_prefix()

    def both(fn):
        return incl.get(f"{prefix}_{fn}", 0) + incl.get(f"{prefix}_model_{fn}", 0)

    fd = "forward dynamics (4 per step, RK4)" if integrator == "rk4" else f"forward dynamics ({integrator})"
    parts = {fd: both("forward_dynamics"),
             "controller (sliding mode)": both("sliding_mode"),
             "dependent angles (q_dep output)": both("dependent_angles"),
             "desired trajectory (sin/cos)": incl.get("hmsim_desired", 0)}
    parts["loop, RK4 arithmetic, stores"] = total - sum(parts.values())
    checks = 0
    for m in re.finditer(r"^\s*([\d,]+) \(\s*[\d.]+%\)\s+\S*?:check_params \[", text, re.M):
        checks = int(m.group(1).replace(",", ""))
    return {"horizon": horizon, "steps": steps, "qdep_every": every, "integrator": integrator,
            "per_step": {k: v / steps for k, v in parts.items()}, "total_per_step": total / steps,
            "parameter_checks_per_step": checks / steps}


def _valgrind_version() -> str:
    import subprocess

    return subprocess.run(["valgrind", "--version"], capture_output=True, text=True).stdout.strip()


def cbuild_prefix() -> str:
    from hmgen.codegen import cbuild

    return cbuild.default_mechanism()


def run_mujoco(sc, lib, ours_run, repeats: int) -> dict:
    import mujoco
    import mujoco.rollout

    from .mujoco_fivebar import MjFiveBar

    case = sc.case(CASE)
    g = case.gains
    P, Ks, phi = np.asarray(g["P"], float), np.asarray(g["Ks"], float), float(g["phi"])
    p_model = np.asarray(case.p_model, float)
    mj = MjFiveBar(sc.p_plant, timestep=sc.dt, integrator="RK4")
    m, d = mj.model, mj.data
    x0 = sc.initial_state()
    n = sc.nsteps
    t = np.arange(n + 1) * sc.dt
    qd, dqd, ddqd = sc.trajectory.evaluate(t)
    i1, i2 = mj.vadr[0], mj.vadr[2]

    def reset():
        mujoco.mj_resetData(m, d)
        mj.set_state(x0[:2], lib.dependent_angles(sc.p_plant, sc.mode, x0[:2]), x0[2:])
        mujoco.mj_forward(m, d)

    walls, x = [], None
    for _ in range(repeats):
        reset()
        x = np.empty((n + 1, 4))
        t0 = time.perf_counter()
        for k in range(n):
            q = np.array([d.qpos[i1], d.qpos[i2]])
            dq = np.array([d.qvel[i1], d.qvel[i2]])
            x[k, :2], x[k, 2:] = q, dq
            d.ctrl[:] = lib.sliding_mode(p_model, sc.mode, P, Ks, phi, q, dq, qd[k], dqd[k], ddqd[k])
            mujoco.mj_step(m, d)
        walls.append(time.perf_counter() - t0)
        x[n] = [d.qpos[i1], d.qpos[i2], d.qvel[i1], d.qvel[i2]]
    s = stats(np.array(walls))
    diff = float(np.max(np.abs(x[:, :2] - ours_run.x[:, :2])))
    out = {"python_loop": {"seconds": s, "ns_per_step": s["median"] / n * 1e9,
                           "real_time_factor": sc.horizon / s["median"],
                           "max_abs_error": float(np.max(np.abs(x[:, :2] - qd))),
                           "max_abs_diff_vs_ours": diff}}

    # Open-loop C rollout of our torque sequence.
    reset()
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    s0 = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, s0, spec)
    ctrl = np.ascontiguousarray(ours_run.tau[:n][None, :, :])
    walls = []
    state = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        state, _ = mujoco.rollout.rollout(m, d, s0[None, :], ctrl)
        walls.append(time.perf_counter() - t0)
    s = stats(np.array(walls))
    # state rows: [time, qpos, qvel, ...] after each step
    qpos_end = state[0, -1, 1:1 + m.nq]
    out["rollout"] = {"seconds": s, "ns_per_step": s["median"] / n * 1e9,
                      "real_time_factor": sc.horizon / s["median"],
                      "final_q_diff_vs_ours": float(np.max(np.abs(qpos_end[mj.qadr[[0, 2]]] - ours_run.x[n, :2])))}
    return out
