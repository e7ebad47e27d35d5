"""Selected bins of a zero-padded discrete Fourier transform, in one compiled loop.

The spin ripple's frequency is the peak of the 8x zero-padded spectrum of a run's free
phase (:func:`tetherdeploy.spin_spectrum.dominant_frequency`). A whole 8x transform of
7 000 samples costs more than the rest of a run's summary together, and only the few
bins around the peak are read; :func:`padded_dft_magnitudes` evaluates just those bins
by direct summation, the same numbers as the padded FFT's to rounding.
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["detrended_windowed", "padded_dft_magnitudes"]

#: Samples between exact phasors: the rotation recurrence in between drifts by about
#: this many roundings (1e-14 relative), far below the transform's own rounding.
_RESEED = 64


@numba.njit(cache=True)
def _magnitudes(x, bins, pad, out):
    n = x.size
    nb = bins.size
    two_pi = 2.0 * math.pi
    step_re = np.empty(nb)
    step_im = np.empty(nb)
    z_re = np.empty(nb)
    z_im = np.empty(nb)
    acc_re = np.zeros(nb)
    acc_im = np.zeros(nb)
    for b in range(nb):
        step_re[b] = math.cos(two_pi * bins[b] / pad)
        step_im[b] = -math.sin(two_pi * bins[b] / pad)
    for start in range(0, n, _RESEED):
        for b in range(nb):  # exact phasors, the angle reduced in integers
            angle = two_pi * ((bins[b] * start) % pad) / pad
            z_re[b] = math.cos(angle)
            z_im[b] = -math.sin(angle)
        for m in range(start, min(start + _RESEED, n)):
            xm = x[m]
            for b in range(nb):  # independent bins side by side: no latency chain
                acc_re[b] += xm * z_re[b]
                acc_im[b] += xm * z_im[b]
                r = z_re[b] * step_re[b] - z_im[b] * step_im[b]
                z_im[b] = z_re[b] * step_im[b] + z_im[b] * step_re[b]
                z_re[b] = r
    for b in range(nb):
        out[b] = math.sqrt(acc_re[b] * acc_re[b] + acc_im[b] * acc_im[b])


@numba.njit(cache=True)
def _detrend_window(t, y, window, out):
    n = t.size
    t_mean = 0.0
    y_mean = 0.0
    for m in range(n):
        t_mean += t[m] - t[0]
        y_mean += y[m]
    t_mean /= n
    y_mean /= n
    sty = 0.0
    stt = 0.0
    for m in range(n):
        tc = (t[m] - t[0]) - t_mean
        sty += tc * (y[m] - y_mean)
        stt += tc * tc
    slope = sty / stt
    varies = False
    for m in range(n):
        x = (y[m] - y_mean) - slope * ((t[m] - t[0]) - t_mean)
        varies = varies or x != 0.0
        out[m] = x * window[m]
    return varies


def detrended_windowed(t: np.ndarray, signal: np.ndarray, window: np.ndarray):
    """Return ``signal`` less its least-squares line in ``t``, times ``window``, and
    whether anything is left before the window (False: a straight line).

    ``t`` (s) and ``signal`` of one size ``n >= 2``, ``window`` of ``n`` weights.
    """
    out = np.empty(signal.size)
    varies = _detrend_window(np.ascontiguousarray(t, dtype=float),
                             np.ascontiguousarray(signal, dtype=float),
                             np.ascontiguousarray(window, dtype=float), out)
    return out, bool(varies)


def padded_dft_magnitudes(x: np.ndarray, bins: np.ndarray, pad: int) -> np.ndarray:
    """Return ``|rfft(x, pad)[bins]|``: bins of the transform of ``x`` zero-padded to
    ``pad`` samples, by direct summation (``O(x.size * bins.size)``).

    Parameters
    ----------
    x : ndarray, shape (n,)
        Real samples, ``n <= pad``.
    bins : ndarray of int
        Bin numbers, each in ``[0, pad // 2]`` (bin ``k`` is ``k / pad`` cycles a sample).
    pad : int
        Length of the zero-padded transform.
    """
    x = np.ascontiguousarray(x, dtype=float)
    bins = np.ascontiguousarray(bins, dtype=np.int64)
    out = np.empty(bins.size)
    _magnitudes(x, bins, np.int64(pad), out)
    return out
