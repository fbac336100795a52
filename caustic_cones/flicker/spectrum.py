"""Power spectra of flicker series: Welch, and an autoregressive (maximum-entropy) fit.

All spectra are one-sided power spectral densities in (unit of the series)^2 / Hz,
normalised so that the integral over [0, fs/2] is the variance.

Welch: scipy.signal.welch, Hann window, ``nperseg`` samples (default: the largest
power of two with at least 8 half-overlapping segments, between 64 and 1024).

AR(p) by Burg's method: x(n) = sum_k a_k x(n-k) + e(n), var(e) = s2, of order
p = N / 75 clipped to [8, 40] (16 for a 10 s video at 120 fps).  A fixed rule rather
than the Akaike criterion: AIC jumps between orders for two nearly equal series (a
video and the true series it was made from), which moved their peaks 0.3 Hz apart.
Its spectrum

    S(f) = 2/fs * s2 / |1 - sum_k a_k exp(-i 2 pi f k / fs)|^2

has no window leakage, so a resonance keeps its height; the dominant frequency is the
highest local maximum of S above ``min_hz`` (default 1 Hz, below which a flame's
slow drift and the 1/f background dominate), refined on a 1 mHz grid.
"""
import numpy as np

from ..core.errors import InputError

MIN_DOMINANT_HZ = 1.0
# The dominant-frequency search runs from MIN_DOMINANT_HZ to the Nyquist rate on a 0.01 Hz grid, so a
# frame rate needs a Nyquist rate above 1 Hz, and above 10 000 fps the grid alone is 500 000 points.
MIN_FPS, MAX_FPS = 3.0, 10000.0


def check_fps(fps, what):
    """``fps`` as a float, or InputError naming ``what`` (e.g. '--fps', 'video.mp4: frame rate')."""
    try:
        value = float(fps)
    except (TypeError, ValueError):
        raise InputError(f"{what} {fps!r} must be a number of frames per second") from None
    if not MIN_FPS <= value <= MAX_FPS:
        raise InputError(f"{what} {value:g} must be in [{MIN_FPS:g}, {MAX_FPS:g}] frames per second "
                         f"(the flicker search runs from {MIN_DOMINANT_HZ:g} Hz to the Nyquist rate)")
    return value


def default_nperseg(n):
    """Largest power of two in [64, 1024] that still gives >= 8 half-overlapping segments."""
    nperseg = 1024
    while nperseg > 64 and (n - nperseg) // (nperseg // 2) + 1 < 8:
        nperseg //= 2
    return min(nperseg, n)


def welch_psd(x, fs, nperseg=None):
    """(frequency_hz, psd) of the mean-removed series by Welch's method."""
    from scipy.signal import welch

    x = np.asarray(x, dtype=float)
    nperseg = default_nperseg(len(x)) if nperseg is None else min(int(nperseg), len(x))
    return welch(x - x.mean(), fs=fs, window="hann", nperseg=nperseg, noverlap=nperseg // 2,
                 detrend="constant", scaling="density")


def burg(x, order):
    """Burg AR coefficients a (x(n) = sum a_k x(n-k) + e) and innovation variances for
    orders 0..order: returns (list of coefficient arrays, array of variances)."""
    x = np.asarray(x, dtype=float) - np.mean(x)
    f, b = x[1:].copy(), x[:-1].copy()
    a = np.zeros(0)
    variance = float(np.dot(x, x) / len(x))
    coefficients, variances = [a], [variance]
    for _ in range(order):
        k = 2.0 * np.dot(f, b) / (np.dot(f, f) + np.dot(b, b))
        a = np.concatenate([a - k * a[::-1], [k]])
        variance *= 1.0 - k * k
        f, b = (f - k * b)[1:], (b - k * f)[:-1]
        coefficients.append(a)
        variances.append(variance)
    return coefficients, np.array(variances)


def ar_order(n):
    return int(np.clip(round(n / 75), 8, 40))


def fit_ar(x, order=None):
    """Burg AR model of the series: (a, s2); order default ar_order(len(x))."""
    x = np.asarray(x, dtype=float)
    n = len(x)
    if n < 32:
        raise InputError(f"series has {n} samples; need at least 32 for a spectrum")
    order = ar_order(n) if order is None else int(order)
    coefficients, variances = burg(x, order)
    if not np.all(variances[1:] > 0):
        raise InputError("series is constant; it has no spectrum")
    return coefficients[order], float(variances[order])


def ar_psd(a, s2, frequency_hz, fs):
    """One-sided PSD of the AR model at the given frequencies."""
    f = np.asarray(frequency_hz, dtype=float)
    k = np.arange(1, len(a) + 1)
    response = 1.0 - np.exp(-2j * np.pi * np.multiply.outer(f, k) / fs) @ np.asarray(a)
    return 2.0 / fs * s2 / np.abs(response) ** 2


def dominant_peak(a, s2, fs, min_hz=MIN_DOMINANT_HZ):
    """(frequency_hz, psd_height) of the highest local maximum of the AR spectrum above min_hz."""
    grid = np.arange(min_hz, fs / 2, 0.01)
    s = ar_psd(a, s2, grid, fs)
    interior = np.flatnonzero((s[1:-1] >= s[:-2]) & (s[1:-1] >= s[2:])) + 1
    i = int(interior[np.argmax(s[interior])]) if len(interior) else int(np.argmax(s))
    fine = np.arange(grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)], 0.001)
    fs_fine = ar_psd(a, s2, fine, fs)
    j = int(np.argmax(fs_fine))
    return float(fine[j]), float(fs_fine[j])
