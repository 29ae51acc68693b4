"""Does the fitted model explain the data to the measurement noise?  If not, why not.

Least squares always returns numbers; when the data are not this machine's
(q1 and q2 swapped, a geometry file with other link lengths, another
mechanism's record) they are biased, and the residual alone cannot tell,
because the noise level is estimated from that same residual.  So the noise
is estimated independently, from the raw torque columns: third differences
of a signal sampled far faster than its dynamics are the noise's (20 sigma^2
in variance), and a median-based spread ignores the few samples where a
Coulomb term switches.  Through the identification's zero-phase filter that
white noise keeps a known share (the filter's impulse response energy); the
residual per joint over that level is :attr:`Verdict.ratio`, about 1 for data
the model explains.

A ratio far above 1 has a likely cause, found by trying each on the data:

1. the independent-coordinate columns (or the torque columns) swapped;
2. the torque channel some samples behind the angles;
3. the geometry file's link lengths not the machine's: the lengths are
   refitted, and an F-test on the drop of the residual decides (it sees a
   length a few per cent off even where the ratio stays near 1, because the
   noise cancels in the comparison);
4. none of these: the wrong mechanism, or an effect the model lacks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize, signal

from hmgen.runtime.errors import HmgenError

from . import estimate, filtering

#: Order of the differences the noise is estimated from; 3 cancels a
#: quadratic trend, so a 1 kHz record of 10 Hz motion leaves ~1e-6 of it.
DIFF_ORDER = 3
#: Relative floor of the explained level (of the filtered torque's rms): a
#: noise-free record still carries round-off, encoder quantisation and the
#: numerical differentiation's error (measured 3e-5 on the 16-bit five-bar).
FLOOR = 1e-3
#: Ratio above 1 allowed per 1/sqrt(samples): the ratio of a correct record
#: spreads about 0.7/sqrt(n) (five seeds of the 256-sample five-bar test:
#: 0.88 to 1.09), so 4/sqrt(n) is far outside chance.
RATIO_SPREAD = 4.0
#: F statistic above which refitting the lengths is taken to explain the data
#: better (F(4, 500) has its 1e-6 tail near 8; residuals of neighbouring kept
#: samples are not quite independent, hence the margin).
F_CRIT = 25.0
#: Smallest length change (relative, common scale removed) worth naming.
MIN_LENGTH_CHANGE = 2e-3
#: Torque-channel shifts tried [samples].
MAX_SHIFT = 10


class ModelMismatchError(HmgenError, ValueError):
    """The identified model does not explain the data to the measurement noise.

    Attributes
    ----------
    verdict : Verdict
        The ratio per joint and the likely cause.
    """

    def __init__(self, message, verdict):
        super().__init__(message)
        self.verdict = verdict


@dataclass(frozen=True)
class Verdict:
    """noise_sigma: (nq,) raw torque noise [N m or N]; explained: (nq,) what it
    (and :data:`FLOOR`) leaves in the filtered residual; ratio: (nq,) residual
    rms over explained; cause: None if consistent, else one line."""

    noise_sigma: np.ndarray
    explained: np.ndarray
    ratio: np.ndarray
    limit: float
    cause: str | None

    @property
    def consistent(self) -> bool:
        return self.cause is None


def torque_noise(tau: np.ndarray) -> np.ndarray:
    """White-noise sigma per column of ``tau`` (n, nq) from its third differences."""
    d = np.diff(tau, n=DIFF_ORDER, axis=0)
    spread = 1.4826 * np.median(np.abs(d - np.median(d, axis=0)), axis=0)
    return spread / math.sqrt(math.comb(2 * DIFF_ORDER, DIFF_ORDER))


def noise_gain(filt: filtering.Filtered) -> float:
    """rms of the filtered white noise per unit sigma (sqrt of the impulse response's energy)."""
    n = 4 * filt.pad + 1
    x = np.zeros(n)
    x[n // 2] = 1.0
    h = signal.sosfiltfilt(filt.sos, x, padtype="odd", padlen=filt.pad)
    return float(np.sqrt(np.sum(h ** 2)))


class _Fit:
    """Refits of one record under altered inputs: the residual, weighted by the explained level."""

    def __init__(self, lib, meas, p, mode, filt, eps, explained):
        self.lib, self.meas, self.p, self.mode, self.filt, self.eps = lib, meas, p, mode, filt, eps
        self.explained = explained

    def residual(self, p=None, q_perm=None, tau_perm=None, shift=0) -> np.ndarray:
        """Weighted residual (n, nq) of the least-squares fit with the lengths of ``p``, the
        columns reordered and the torques ``shift`` samples earlier; raises LoopError if a
        sample cannot assemble."""
        meas, filt = self.meas, self.filt
        if q_perm is not None:
            filt = filtering.prepare(meas.q[:, q_perm], meas.dt, filt.cutoff_hz, filt.decimation)
        tau, w = meas.tau, 1.0 / self.explained
        if tau_perm is not None:
            tau, w = tau[:, tau_perm], w[tau_perm]
        if shift:
            tau = np.roll(tau, -shift, axis=0)   # the wrapped samples fall in the trimmed edges
        rows = meas.first_row + np.arange(meas.t.size)
        Y = estimate.regressor_rows(self.lib, self.p if p is None else p, self.mode, filt.q, filt.dq, filt.ddq,
                                    self.eps, rows=rows)
        Yf = filtering.parallel(filt, Y)
        tauf = filtering.parallel(filt, tau)
        n, nq, nc = Yf.shape
        A = (Yf * w[None, :, None]).reshape(n * nq, nc)
        b = (tauf * w).reshape(n * nq)
        scale = np.linalg.norm(A, axis=0)
        scale[scale == 0.0] = 1.0
        beta, *_ = np.linalg.lstsq(A / scale, b, rcond=None)
        return (b - (A / scale) @ beta).reshape(n, nq)

    def ratio(self, **kw) -> float | None:
        """Worst joint's residual over the explained level, or None if a sample cannot assemble."""
        try:
            return float(np.max(np.sqrt(np.mean(self.residual(**kw) ** 2, axis=0))))
        except estimate.LoopError:
            return None


def _swaps(fit, meas, limit):
    q, tau = meas.q_names, meas.tau_names
    for i in range(len(q)):
        for j in range(i + 1, len(q)):
            perm = list(range(len(q)))
            perm[i], perm[j] = j, i
            for what, kw in ((f"{q[i]} and {q[j]}", {"q_perm": perm}),
                             (f"{tau[i]} and {tau[j]}", {"tau_perm": perm}),
                             (f"{q[i]},{tau[i]} and {q[j]},{tau[j]}", {"q_perm": perm, "tau_perm": perm})):
                r = fit.ratio(**kw)
                if r is not None and r <= limit:
                    return (f"columns {what} look swapped: exchanged, the residual falls to "
                            f"{r:.2g} x the noise; fix the CSV header")
    return None


def _shift(fit, meas, limit):
    best = None
    for d in range(-MAX_SHIFT, MAX_SHIFT + 1):
        r = fit.ratio(shift=d) if d else None
        if r is not None and (best is None or r < best[1]):
            best = (d, r)
    if best is None or best[1] > limit:
        return None
    d, r = best
    way = f"lag the angles by {d}" if d > 0 else f"lead the angles by {-d}"
    return (f"the torque columns {way} samples ({abs(d) * meas.dt:.3g} s): shifted, the residual falls to "
            f"{r:.2g} x the noise; align the channels")


def _lengths(fit, lib, p):
    """(F statistic, relative length changes with the common scale removed, ratio after) of a length refit."""
    idx = [k for k, s in enumerate(lib.meta["parameters"]) if s["role"] == "length"]
    if len(idx) < 2:
        return 0.0, {}, None   # one length: only the scale, which the base parameters absorb
    r0 = fit.residual()
    n, nq = r0.shape

    def res(x):
        q = p.copy()
        q[idx] = p[idx] * np.exp(x)
        try:
            return fit.residual(p=q).ravel()
        except estimate.LoopError:
            return np.full(n * nq, 1e3)
    sol = optimize.least_squares(res, np.zeros(len(idx)), diff_step=1e-4, x_scale=0.01, max_nfev=40)
    rss0, rss1 = float(np.sum(r0 ** 2)), float(np.sum(sol.fun ** 2))
    # All lengths scaled together leave every angle, and so the fit, unchanged.
    k = len(idx) - 1
    dof = n * nq - fit.lib.ntheta - 2 * nq - k
    f = ((rss0 - rss1) / k) / (rss1 / dof) if rss1 > 0 and dof > 0 else 0.0
    rel = np.exp(sol.x - np.median(sol.x)) - 1.0
    changes = {lib.param_names[i]: (float(p[i]), float(rel[m])) for m, i in enumerate(idx)}
    return f, changes, np.sqrt(np.mean(sol.fun.reshape(n, nq) ** 2, axis=0))


def check(lib, meas, p, mode, filt, est, eps) -> Verdict:
    """Compare the fit's residual with the measurement noise; name the likely cause of a misfit."""
    sigma = torque_noise(meas.tau)
    tau_rms = np.sqrt(np.mean(est.measured ** 2, axis=0))
    explained = np.sqrt((sigma * noise_gain(filt)) ** 2 + (FLOOR * tau_rms) ** 2)
    explained = np.where(explained > 0, explained, 1.0)
    ratio = est.residual_rms / explained
    limit = 1.0 + RATIO_SPREAD / math.sqrt(est.samples_used)
    fit = _Fit(lib, meas, p, mode, filt, eps, explained)
    worst = float(np.max(ratio))
    head = (f"{meas.path}: the fit leaves {worst:.3g} x the residual the torque noise explains "
            f"(limit {limit:.3g}; noise sigma {', '.join(f'{s:.3g}' for s in sigma)})")
    cause = None
    if worst > limit:
        cause = _swaps(fit, meas, limit) or _shift(fit, meas, limit)
    if cause is None:
        f, changes, after = _lengths(fit, lib, p)
        big = {k: v for k, v in changes.items() if abs(v[1]) >= MIN_LENGTH_CHANGE}
        if f > F_CRIT and big and after is not None and np.max(after) <= limit:
            named = sorted(big.items(), key=lambda kv: -abs(kv[1][1]))[:2]
            cause = ("the geometry file's link lengths do not match the machine: refitted, the residual "
                     f"falls to {np.max(after):.2g} x the noise (F = {f:.3g}) with "
                     + ", ".join(f"{k} {v[1]:+.1%} (file {v[0]:g})" for k, v in named)
                     + " relative to the others; measure the lengths, or use the machine's parameter file")
        elif worst > limit:
            cause = (f"neither swapped columns, a delay nor other link lengths explain it: is the record from "
                     f"a {lib.prefix}? (wrong --mechanism or geometry file), or the machine has an effect "
                     "the model lacks")
    if cause is not None:
        cause = f"{head}: {cause}"
    return Verdict(noise_sigma=sigma, explained=explained, ratio=ratio, limit=limit, cause=cause)
