"""Measurements + geometry -> identified base parameters, friction and one physical realisation."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import consistency, data, estimate, filtering
from .realise import RealisationError, Realiser


@dataclass
class Identification:
    lib: object
    mode: int
    measurements: data.Measurements
    filtered: filtering.Filtered
    estimate: estimate.Estimate
    p_prior: np.ndarray
    p_realised: np.ndarray | None
    realisation_error: str | None
    coulomb_eps: float
    t_used: np.ndarray
    consistency: consistency.Verdict | None = None

    @property
    def theta(self):
        return self.estimate.value[:self.lib.ntheta]

    @property
    def friction(self):
        return self.estimate.value[self.lib.ntheta:]


def stacked(lib, p, mode, meas: data.Measurements, filt: filtering.Filtered, eps: float):
    """Parallel-filtered regressor (n, nq, ncols) and torque (n, nq) at the kept samples."""
    rows = meas.first_row + np.arange(meas.t.size)
    Y = estimate.regressor_rows(lib, p, mode, filt.q, filt.dq, filt.ddq, eps, rows=rows)
    return filtering.parallel(filt, Y), filtering.parallel(filt, meas.tau)


def identify(lib, meas: data.Measurements, p_prior: np.ndarray, mode: int = 1, cutoff_hz: float | None = None,
             decimation: int | None = None, eps: float = estimate.COULOMB_EPS,
             accept_misfit: bool = False) -> Identification:
    """Raises :class:`consistency.ModelMismatchError` when the fit does not explain the
    data to the measurement noise, naming the likely cause; ``accept_misfit`` returns
    the (biased) identification instead, its ``consistency`` saying why."""
    filt = filtering.prepare(meas.q, meas.dt, cutoff_hz, decimation)
    Yf, tauf = stacked(lib, p_prior, mode, meas, filt, eps)
    names = list(lib.theta_names) + estimate.friction_names(lib.q_names)
    est = estimate.solve(Yf, tauf, names, lib.ntheta)
    est.coulomb_eps = eps
    verdict = consistency.check(lib, meas, p_prior, mode, filt, est, eps)
    if not verdict.consistent and not accept_misfit:
        raise consistency.ModelMismatchError(verdict.cause, verdict)
    p_real, why = None, None
    try:
        p_real = Realiser(lib, p_prior).realise(est.value[:lib.ntheta])
    except RealisationError as exc:
        why = str(exc)
    return Identification(lib=lib, mode=mode, measurements=meas, filtered=filt, estimate=est, p_prior=p_prior,
                          p_realised=p_real, realisation_error=why, coulomb_eps=eps, t_used=meas.t[filt.index],
                          consistency=verdict)


def validate(ident: Identification, meas: data.Measurements) -> dict:
    """Torque prediction error of the identified model on another record (same filter)."""
    f0 = ident.filtered
    filt = filtering.prepare(meas.q, meas.dt, f0.cutoff_hz, f0.decimation)
    Yf, tauf = stacked(ident.lib, ident.p_prior, ident.mode, meas, filt, ident.coulomb_eps)
    pred = Yf @ ident.estimate.value
    err = tauf - pred
    rms = np.sqrt(np.mean(err ** 2, axis=0))
    return {"file": meas.path, "samples_used": int(err.shape[0]), "prediction_rms": rms.tolist(),
            "noise_sigma": ident.estimate.noise_sigma.tolist(),
            "ratio_to_noise": (rms / ident.estimate.noise_sigma).tolist(),
            "t": meas.t[filt.index], "measured": tauf, "predicted": pred}
