"""A small co-simulation master: a plant FMU and a controller FMU in a loop.

FMPy's low-level FMI 2 API, fixed step h.  At each sample t_k = k h the
master reads the plant's q, dq, gives them and the desired q, dq, ddq at
t_k to the controller, reads its torque, hands the torque to the plant and
steps both over [t_k, t_k + h]: the torque is held over the step, which is
hmgen's sampled controller with zero-order hold.  The connections are made
by name (q1 -> q1, tau_q1 -> tau_q1), as a tool's user would draw them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import FmuError


@dataclass
class Trace:
    """One closed-loop run; one row per sample t_k (k = 0 .. n)."""

    t: np.ndarray       # (n + 1,) s
    x: np.ndarray       # (n + 1, 2 nq) plant q, dq
    xdes: np.ndarray    # (n + 1, 3 nq) q_des, dq_des, ddq_des given to the controller
    tau: np.ndarray     # (n + 1, nq) the controller's torque at t_k
    complete: bool
    message: str = ""   # why it stopped early
    theta_hat: np.ndarray | None = None  # (n + 1, ntheta) an adaptive controller's estimate used at t_k


class _Slave:
    def __init__(self, path, name: str, start: dict | None):
        import fmpy
        from fmpy.fmi2 import FMU2Slave

        self.md = fmpy.read_model_description(str(path))
        if not self.md.fmiVersion.startswith("2") or self.md.coSimulation is None:
            raise FmuError(f"{path}: the master takes FMI 2.0 Co-Simulation FMUs")
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=fmpy.extract(str(path)),
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        for k, v in (start or {}).items():
            if k not in self.vr:
                raise FmuError(f"{path}: no variable {k!r}")
            if isinstance(v, int) and not isinstance(v, bool):
                self.fmu.setInteger([self.vr[k]], [v])
            else:
                self.fmu.setReal([self.vr[k]], [float(v)])
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def refs(self, names):
        return [self.vr[n] for n in names]

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def closed_loop(plant_fmu, controller_fmu, q_names, desired, h: float, n: int,
                plant_start: dict | None = None, controller_start: dict | None = None) -> Trace:
    """Run ``n`` steps of length ``h`` [s].

    ``desired(t)`` returns (q_des, dq_des, ddq_des) at the times ``t``
    (array, shape (n + 1,)), each of shape (n + 1, nq).  A step either FMU
    refuses ends the run (``complete`` false, the rows so far kept)."""
    from fmpy.fmi1 import FMICallException

    nq = len(q_names)
    t = np.arange(n + 1) * h
    qd, dqd, ddqd = (np.asarray(a, dtype=float).reshape(n + 1, nq) for a in desired(t))
    xdes = np.concatenate([qd, dqd, ddqd], axis=1)
    x = np.full((n + 1, 2 * nq), np.nan)
    tau = np.full((n + 1, nq), np.nan)
    plant = _Slave(plant_fmu, "plant", plant_start)
    ctrl = _Slave(controller_fmu, "controller", controller_start)
    try:
        state = plant.refs(list(q_names) + [f"{q}_dot" for q in q_names])
        ctrl_in = ctrl.refs(list(q_names) + [f"{q}_dot" for q in q_names] + [f"{q}_des" for q in q_names]
                            + [f"{q}_dot_des" for q in q_names] + [f"{q}_ddot_des" for q in q_names])
        torque_out, torque_in = ctrl.refs([f"tau_{q}" for q in q_names]), plant.refs([f"tau_{q}" for q in q_names])
        est = [v.valueReference for v in ctrl.md.modelVariables if v.name.startswith("theta_hat_")]
        theta = np.full((n + 1, len(est)), np.nan) if est else None
        for k in range(n + 1):
            try:
                x[k] = plant.fmu.getReal(state)
                ctrl.fmu.setReal(ctrl_in, list(x[k]) + list(xdes[k]))
                tau[k] = ctrl.fmu.getReal(torque_out)
                if est:
                    theta[k] = ctrl.fmu.getReal(est)
                if k == n:
                    break
                plant.fmu.setReal(torque_in, list(tau[k]))
                plant.fmu.doStep(t[k], h)
                ctrl.fmu.doStep(t[k], h)
            except FMICallException as e:
                keep = k if np.isnan(tau[k]).any() else k + 1
                return Trace(t[:keep], x[:keep], xdes[:keep], tau[:keep], False, f"step {k}, t = {t[k]:g} s: {e}",
                             None if theta is None else theta[:keep])
        return Trace(t, x, xdes, tau, True, theta_hat=theta)
    finally:
        plant.close()
        ctrl.close()
