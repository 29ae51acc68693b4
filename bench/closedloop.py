"""10 s of the paper's sliding-mode scenario: our C loop vs a MuJoCo loop.

* ours: ``sim.cloop`` (build/libhmsim.so): controller sampled at dt = 1e-4 s
  with zero-order hold, plant integrated by RK4 with fivebar_forward_dynamics,
  the whole horizon in one C call.
* MuJoCo, Python loop: the MJCF plant stepped by ``mj_step`` with MuJoCo's
  RK4 integrator at the same dt; the same controller (fivebar_sliding_mode of
  our library through sim.binding, estimated parameters, sgn(s)) evaluated in
  Python every step from MuJoCo's q1, q2, dq1, dq2 - what a user who takes
  MuJoCo as the plant and our law as the controller would run.
* MuJoCo, C rollout: ``mujoco.rollout`` replays our loop's torque sequence
  open loop, so MuJoCo's own stepping cost is measured without Python.

The two closed loops simulate the same machine with different loop-closure
treatments (exact reduced coordinates vs a soft constraint), so their
trajectories agree closely but not bit for bit; the report gives the
largest joint-1/2 difference next to the times.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from hmgen.sim.cloop import Loop
from hmgen.sim.scenario import load_scenario

from .harness import REPO, stats

SCENARIO = REPO / "sim" / "scenarios" / "paper.toml"
CASE = "smc_estimated"


def scenario(horizon: float | None = None):
    sc = load_scenario(SCENARIO)
    if horizon is not None and horizon < sc.horizon:
        sc = dataclasses.replace(sc, horizon=horizon, nsteps=int(round(horizon / sc.dt)))
    return sc


def _loop() -> Loop:
    """build/libhmsim.so, or a private fresh build of it.

    sim.cloop.Loop refuses a library older than any file in sim/csrc/, and
    sim/csrc/batch.c (the batch API) lives there too, while sim/sim.mk only
    rebuilds libhmsim.so for hmsim.c/h: after batch.c changes, make considers
    libhmsim.so current but Loop calls it stale.  Then we compile the same
    sources with the same flags into build/bench_hmsim.so and time that.
    """
    try:
        return Loop(REPO / "build" / "libhmsim.so")
    except FileNotFoundError:
        from hmgen.sim.cloop import build_library

        own = REPO / "build" / "bench_hmsim.so"
        try:
            return Loop(own)
        except FileNotFoundError:
            return Loop(build_library(own))


def run_ours(sc, repeats: int) -> dict:
    loop = _loop()
    case = sc.case(CASE)
    walls, run = [], None
    for _ in range(repeats):
        run = loop.run_case(sc, case)
        walls.append(run.wall_time)
    s = stats(np.array(walls))
    return {"seconds": s, "steps": sc.nsteps, "ns_per_step": s["median"] / sc.nsteps * 1e9,
            "real_time_factor": sc.horizon / s["median"], "run": run,
            "max_abs_error": float(np.max(np.abs(run.error)))}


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
