"""The spin ripple's frequency: the peak of a zero-padded, windowed spectrum.

Part of the flight path behind :func:`tetherdeploy.simulation.simulate`.

References
----------
.. [1] docs/method.md, "System and equations of motion", "Feedforward law, as
       implemented" and "Closed-loop re-planning".
"""

from __future__ import annotations

import functools
import math

import numpy as np
import scipy.fft

from tetherdeploy.core.spectrum import detrended_windowed, padded_dft_magnitudes

__all__ = [
    "dominant_frequency",
]


@functools.lru_cache(maxsize=8)
def _hann(n: int) -> np.ndarray:
    """Return the Hann window of ``n`` samples (read only: shared between calls)."""
    w = np.hanning(n)
    w.flags.writeable = False
    return w


#: Below this many samples the whole 8x zero-padded transform is cheaper than the search.
_DIRECT_SPECTRUM = 2048


def dominant_frequency(t: np.ndarray, signal: np.ndarray) -> float:
    """Return the angular frequency of the strongest line of ``signal``, rad/s.

    The signal (uniformly sampled at ``t``, s) is detrended, Hann-windowed and zero-padded
    8x; the peak of its spectrum is refined by a parabola through the log magnitudes. NaN
    when fewer than 16 samples or no variation.

    The peak is found without the whole padded transform (most of a run's summary cost):
    a 2x padded FFT names the candidate lines (its local maxima within 80 % of its
    largest), only the 8x bins around them are summed directly, and the largest is
    climbed to a local maximum of the 8x spectrum. The result is that of the whole
    transform to rounding (tests/test_simulate.py compares both on many signals).
    """
    n = signal.size
    if n < 16 or not np.all(np.isfinite(signal)):
        return math.nan
    dt = (t[-1] - t[0]) / (n - 1)
    # Detrended by the least-squares line through the samples (closed form), windowed.
    x, varies = detrended_windowed(t, signal, _hann(n))
    if not varies:
        return math.nan
    pad = scipy.fft.next_fast_len(8 * n, real=True)  # an awkward length costs 30x
    k, magnitude = _padded_peak(x, pad)
    shift = 0.0
    if 1 <= k < pad // 2:
        a, b, c = magnitude(k - 1), magnitude(k), magnitude(k + 1)
        if a > 0 and b > 0 and c > 0:
            a, b, c = math.log(a), math.log(b), math.log(c)
            denom = a - 2.0 * b + c
            shift = 0.5 * (a - c) / denom if denom != 0 else 0.0
    return float(2.0 * np.pi * (k + shift) / (pad * dt))


def _whole_transform_peak(x: np.ndarray, pad: int):
    """:func:`_padded_peak` from the whole ``|rfft(x, pad)|``."""
    spectrum = np.abs(scipy.fft.rfft(x, pad))
    return 1 + int(np.argmax(spectrum[1:])), lambda j: float(spectrum[j])


def _padded_peak(x: np.ndarray, pad: int):
    """Return the bin ``k >= 1`` of the largest ``|rfft(x, pad)|`` and a function giving
    any bin's magnitude."""
    top = pad // 2
    if x.size < _DIRECT_SPECTRUM:
        return _whole_transform_peak(x, pad)
    coarse_pad = 1 << (2 * x.size - 1).bit_length()  # any length: it only names lines
    coarse = np.abs(scipy.fft.rfft(x, coarse_pad))
    inner = coarse[1:]
    right = np.append(coarse[2:], -np.inf)
    lines = 1 + np.flatnonzero((inner >= 0.8 * inner.max()) & (inner >= coarse[:-1])
                               & (inner >= right))
    if lines.size > 8:  # no clear line: the whole transform
        return _whole_transform_peak(x, pad)
    ratio = pad / coarse_pad
    bins = np.unique(np.concatenate([
        np.arange(max(1, math.floor((j - 1) * ratio)), min(top, math.ceil((j + 1) * ratio))
                  + 1) for j in lines]))
    known = dict(zip(bins.tolist(), padded_dft_magnitudes(x, bins, pad).tolist(), strict=True))

    def magnitude(j: int) -> float:
        if j not in known:
            known[j] = float(padded_dft_magnitudes(x, np.array([j]), pad)[0])
        return known[j]

    k = max(known, key=lambda j: (known[j], -j))  # the first of equal largest, as argmax
    while True:  # climb to a local maximum of the padded spectrum
        up = [j for j in (k - 1, k + 1) if 1 <= j <= top and magnitude(j) > known[k]]
        if not up:
            return k, magnitude
        k = max(up, key=lambda j: known[j])
