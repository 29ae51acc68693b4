"""What the machine's sensors would log during a simulated run, as the identification CSV.

The scenario's ``[sensors]`` table (absent: exact signals) models the
measurement channel only - encoder quantisation of q, Gaussian noise on the
torque, the torque channel ``delay_samples`` behind the angles - so the run
itself (and its metrics) is the same with or without it.

For the lead's ``python -m hmgen.sim run ... --measured-csv`` flag::

    from hmgen.sim.sensors import write_measured_csv
    write_measured_csv(run, scenario, out / f"{run.case}_measured.csv")
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hmgen.runtime.measured_csv import write_csv


def measured_signals(run, scenario, seed: int | None = None):
    """(t, q, tau) as logged: shapes (n,), (n, nq), (n, nq).

    ``tau`` is the torque the actuators applied (the controller's, after the
    ``[actuators]`` limits); friction is inside the machine and not logged.
    """
    sensors = getattr(scenario, "sensors", None)
    t = np.asarray(run.t, dtype=float)
    q = np.array(run.q, dtype=float)
    tau = np.array(run.tau, dtype=float)
    if sensors is None:
        return t, q, tau
    q, tau = apply_sensors(q, tau, sensors, np.random.default_rng(sensors.seed if seed is None else seed))
    return t, q, tau


def apply_sensors(q, tau, sensors, rng):
    """(q, tau) as the channel logs them: q quantised to the encoder's counts,
    Gaussian noise on tau, the torque channel ``delay_samples`` behind."""
    if sensors.counts_per_rev:
        step = 2 * np.pi / sensors.counts_per_rev
        q = np.round(q / step) * step
    tau = tau + rng.standard_normal(tau.shape) * np.asarray(sensors.torque_sigma, dtype=float)
    d = int(sensors.delay_samples)
    if d > 0:
        tau = np.vstack([np.repeat(tau[:1], d, axis=0), tau[:-d]])
    return q, tau


def write_measured_csv(run, scenario, path: str | Path, seed: int | None = None) -> Path:
    """Write :func:`measured_signals` of ``run`` in the ``t [s],<q_ind> [unit],tau1 [unit]..`` layout
    ident.identify reads."""
    t, q, tau = measured_signals(run, scenario, seed)
    return write_csv(path, t, q, tau, scenario.q_names, scenario.q_units)
