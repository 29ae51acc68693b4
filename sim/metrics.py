"""Tracking and effort metrics of one simulated case, over the whole horizon.

The statistics are small pure functions of sample arrays (one row per sample
``t_k = k dt``, one column per joint) so that each can be tested against a
closed-form answer; :func:`case_metrics` only assembles them for one run.
"""

from __future__ import annotations

import numpy as np

from .cloop import Run
from .scenario import Case, Scenario

#: Significant digits kept in metrics.json / metrics.csv.  Twelve is far more
#: than the physics warrants and few enough that the text is stable.
DIGITS = 12

#: The statistics written for every case and every boundary-layer sweep point.
STATISTICS = ("rms_error", "max_error", "rms_torque", "max_torque", "chattering")


def rms(a) -> np.ndarray:
    """Root mean square over the samples: ``sqrt(mean(a[k]^2))``, shape (n, m) -> (m,)."""
    a = np.asarray(a, dtype=np.float64)
    # Scaled by the peak so that a run that blew up to 1e200 before it
    # faulted still gets a finite rms (a**2 would overflow to inf).
    m = peak(a) if len(a) else np.zeros(a.shape[1:])
    scale = np.where((m > 0) & np.isfinite(m), m, 1.0)
    return scale * np.sqrt(np.mean((a / scale) ** 2, axis=0))


def peak(a) -> np.ndarray:
    """Largest magnitude over the samples: ``max |a[k]|``, shape (n, m) -> (m,)."""
    return np.max(np.abs(np.asarray(a, dtype=np.float64)), axis=0)


def chattering(tau) -> np.ndarray:
    """Mean torque change per control period, ``mean |tau[k+1] - tau[k]|``, shape (n, m) -> (m,).

    A torque switching between +K and -K every sample scores 2K, a constant
    one 0.  A single sample has no step; it scores 0 rather than NaN.
    """
    tau = np.asarray(tau, dtype=np.float64)
    if len(tau) < 2:
        return np.zeros(tau.shape[1:])
    return np.mean(np.abs(np.diff(tau, axis=0)), axis=0)


def run_statistics(run: Run) -> dict:
    """The :data:`STATISTICS` of ``run`` as per-joint lists ``[joint 1, joint 2]``.

    A run that failed at its first sample has no samples: every statistic is
    None rather than NaN.
    """
    if len(run.t) == 0:
        return dict.fromkeys(STATISTICS)
    e, tau = run.error, run.tau
    return {
        "rms_error": rms(e).tolist(),
        "max_error": peak(e).tolist(),
        "rms_torque": rms(tau).tolist(),
        "max_torque": peak(tau).tolist(),
        "chattering": chattering(tau).tolist(),
    }


def switching_law(case: Case) -> str | None:
    """How the sliding-mode term switches; None for every other controller."""
    if case.controller == "sliding_mode":
        return "sat(s/phi)" if case.boundary_layer else "sgn(s)"
    return None


def case_metrics(scenario: Scenario, case: Case, run: Run) -> dict:
    """Per-joint metrics; lists are ``[joint 1, joint 2]``.

    rms_error, max_error [rad]: of ``e = q - q_des`` over every sample.
    rms_torque, max_torque [N m]: of the torque computed at every sample.
    chattering [N m per step]: mean ``|tau[k+1] - tau[k]|`` over the samples.
    """
    out = {
        "controller": case.controller,
        "model": case.model,
        "model_file": case.model_path.name,
        "control": case.control,
        "switching": switching_law(case),
        "gains": {k: (list(v) if isinstance(v, tuple) else v) for k, v in case.gains.items()},
        "dt": scenario.dt,
        "complete": run.complete,
        "samples": int(len(run.t)),
        **run_statistics(run),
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
