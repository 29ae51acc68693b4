"""Tracking and effort metrics of one simulated case, over the whole horizon."""

from __future__ import annotations

import numpy as np

from .cloop import Run
from .scenario import Case, Scenario

#: Significant digits kept in metrics.json / metrics.csv.  Twelve is far more
#: than the physics warrants and few enough that the text is stable.
DIGITS = 12


def case_metrics(scenario: Scenario, case: Case, run: Run) -> dict:
    """Per-joint metrics; lists are ``[joint 1, joint 2]``.

    rms_error, max_error [rad]: of ``e = q - q_des`` over every sample.
    rms_torque, max_torque [N m]: of the torque computed at every sample.
    chattering [N m per step]: mean ``|tau[k+1] - tau[k]|`` over the samples.
    """
    e = run.error
    tau = run.tau
    dtau = np.abs(np.diff(tau, axis=0)) if len(tau) > 1 else np.zeros((1, 2))
    if len(run.t) == 0:  # failed at the first sample: no statistics rather than NaN
        e = tau = dtau = None
    stat = lambda f, a: None if a is None else f(a).tolist()  # noqa: E731
    out = {
        "controller": case.controller,
        "model": case.model,
        "model_file": case.model_path.name,
        "control": case.control,
        "switching": ("sat(s/phi)" if case.boundary_layer else "sgn(s)") if case.controller == "sliding_mode" else None,
        "gains": {k: (list(v) if isinstance(v, tuple) else v) for k, v in case.gains.items()},
        "dt": scenario.dt,
        "complete": run.complete,
        "samples": int(len(run.t)),
        "rms_error": stat(lambda a: np.sqrt(np.mean(a**2, axis=0)), e),
        "max_error": stat(lambda a: np.max(np.abs(a), axis=0), e),
        "rms_torque": stat(lambda a: np.sqrt(np.mean(a**2, axis=0)), tau),
        "max_torque": stat(lambda a: np.max(np.abs(a), axis=0), tau),
        "chattering": stat(lambda a: np.mean(a, axis=0), dtau),
    }
    if not run.complete:
        f = run.fault
        out["fault"] = {"status": f.status, "time": f.time, "step": f.step, "message": str(f)}
    return out


def rounded(obj):
    """Copy of ``obj`` with every float rounded to :data:`DIGITS` significant digits."""
    if isinstance(obj, float):
        return float(f"{obj:.{DIGITS}g}")
    if isinstance(obj, dict):
        return {k: rounded(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [rounded(v) for v in obj]
    return obj
