"""Zero-phase low-pass filtering, differentiation and decimation of sampled signals.

The filter is a Butterworth low-pass of order :data:`ORDER` run forwards and
backwards (``scipy.signal.sosfiltfilt``): no phase lag, so filtered q and
filtered tau stay aligned, and the magnitude response is the Butterworth's
squared (-6 dB at the cut-off).  dq and ddq are central differences of the
filtered q; the cut-off keeps the noise those differences amplify out.

The cut-off, unless given, is chosen from the data: the frequency below which
all but :data:`RESIDUAL_SHARE` of the energy of the (detrended, Hann
windowed) q lies, times :data:`CUTOFF_FACTOR`, and at most :data:`MAX_CUTOFF`
of the sampling rate.  A higher cut-off lets more encoder noise into dq,
and a noisy dq biases the smooth-Coulomb column near velocity reversals
(the tanh of a noisy argument is a flattened step): on the shipped
closed-loop experiment a 51 Hz cut-off put fc_q2 2.5 standard errors low,
22 Hz leaves no visible bias.  After filtering the signals carry nothing above
about the cut-off, so they are decimated to about twice the cut-off: the
residuals of neighbouring kept samples are then nearly uncorrelated, which
the standard errors of least squares assume.

Parallel filtering: the model tau = Y theta is linear in theta, so the same
linear filter applied to tau and to every column of Y (evaluated at the full
rate from the filtered q) keeps the equation exact.  Filtering tau alone
would not: the regressor is nonlinear in q, and a smooth-Coulomb column
switches within milliseconds where a velocity changes sign, which the
filtered tau smears over the filter's impulse response.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal

ORDER = 4
RESIDUAL_SHARE = 1e-6
CUTOFF_FACTOR = 5.0
MAX_CUTOFF = 0.2
#: Samples dropped at each end after filtering, in cut-off periods: the
#: filter's start-up transient (padding notwithstanding) and the one-sided
#: differences at the ends.
EDGE_PERIODS = 2.0


class FilterError(ValueError):
    pass


@dataclass(frozen=True)
class Filtered:
    """Filtered and differentiated coordinates at the full rate.

    ``index``: the samples kept after edge trimming and decimation;
    :func:`parallel` filters another signal and picks them.
    """

    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    index: np.ndarray
    sos: np.ndarray
    pad: int
    cutoff_hz: float
    cutoff_source: str
    decimation: int
    fs: float

    def describe(self) -> dict:
        return {"type": f"Butterworth low-pass, order {ORDER}, applied forwards and backwards (zero phase)",
                "cutoff_hz": self.cutoff_hz, "cutoff_source": self.cutoff_source,
                "differentiation": "central differences of the filtered q",
                "applied_to": "q; then, in parallel, tau and every regressor column", "sampling_hz": self.fs, "decimation": self.decimation,
                "edge_samples_dropped": int(self.index[0]) if self.index.size else 0}


def choose_cutoff(q: np.ndarray, fs: float) -> float:
    """Cut-off [Hz] from the spectrum of the (linearly detrended) coordinates."""
    n = q.shape[0]
    window = np.hanning(n)
    f = np.fft.rfftfreq(n, 1.0 / fs)
    top = 0.0
    for j in range(q.shape[1]):
        x = signal.detrend(q[:, j], type="linear")
        power = np.abs(np.fft.rfft(x * window)) ** 2
        total = float(np.sum(power[1:]))
        if total <= 0.0:
            continue
        share = np.cumsum(power[1:]) / total
        top = max(top, float(f[1 + np.searchsorted(share, 1.0 - RESIDUAL_SHARE)]))
    if top <= 0.0:
        raise FilterError("the coordinates do not move; nothing to identify")
    return min(CUTOFF_FACTOR * top, MAX_CUTOFF * fs)


def prepare(q: np.ndarray, dt: float, cutoff_hz: float | None = None,
            decimation: int | None = None) -> Filtered:
    fs = 1.0 / dt
    source = "given"
    if cutoff_hz is None:
        cutoff_hz, source = choose_cutoff(q, fs), "from the spectrum of q"
    if not 0.0 < cutoff_hz < 0.5 * fs:
        raise FilterError(f"cut-off {cutoff_hz:g} Hz must lie in (0, {0.5 * fs:g}) Hz (the Nyquist frequency)")
    sos = signal.butter(ORDER, cutoff_hz, btype="low", fs=fs, output="sos")
    pad = min(q.shape[0] - 1, int(6 * fs / cutoff_hz))
    qf = signal.sosfiltfilt(sos, q, axis=0, padtype="odd", padlen=pad)
    dq = np.gradient(qf, dt, axis=0)
    ddq = np.gradient(dq, dt, axis=0)
    if decimation is None:
        decimation = max(1, int(fs / (2.0 * cutoff_hz)))
    edge = int(np.ceil(EDGE_PERIODS * fs / cutoff_hz)) + 2
    index = np.arange(edge, q.shape[0] - edge, decimation)
    if index.size == 0:
        raise FilterError(f"{q.shape[0]} samples leave nothing after dropping {edge} at each end "
                          f"(2 periods of the {cutoff_hz:g} Hz cut-off); record longer")
    return Filtered(q=qf, dq=dq, ddq=ddq, index=index, sos=sos, pad=pad,
                    cutoff_hz=float(cutoff_hz), cutoff_source=source, decimation=int(decimation), fs=fs)


def parallel(f: Filtered, x: np.ndarray) -> np.ndarray:
    """``x`` (full rate along axis 0) through the same zero-phase filter, at the kept samples."""
    return signal.sosfiltfilt(f.sos, x, axis=0, padtype="odd", padlen=f.pad)[f.index]
