"""Seeded generative flicker model: a vector autoregressive process fitted to the analysis.

Channels: relative brightness b, relative height h (height / mean height), relative
width w, and lean l (px).  The centred 4-vector x(n) is modelled as VAR(p):

    x(n) = sum_{k=1..p} A_k x(n-k) + e(n),   e ~ N(0, Sigma),

fitted by least squares, order p by the multivariate Akaike criterion
N ln det Sigma_p + 2 p k^2 (p <= 30).  Its one-sided cross-spectral density matrix
(per Hz, C_ij = E[X_i conj(X_j)], integral over [0, fs/2] = covariance) is

    C(f) = 2/fs * H(f) Sigma H(f)^H,   H(f) = (I - sum_k A_k exp(-i 2 pi f k / fs))^-1,

a smooth spectrum whose coherences and phases carry the cross-correlation between
channels (brightness-height above all) at every lag.  Each channel's auto-spectrum is
then set to that channel's univariate Burg AR spectrum S_i(f) from the analysis (the
spectrum the analysis reports, e.g. its dominant frequency and peak height): with
g_i(f) = sqrt(S_i(f) / C_ii(f)) the model's spectrum is G C G, G = diag(g) — the
auto-spectra are the analysis's, the coherences the VAR's.

Synthesis (spectral shaping) of M samples: for each rfft bin f_k = k fs / M,

    X_k = sqrt(M) * G(f_k) H(f_k) Sigma^(1/2) w_k      (E[X_k X_k^H] = M fs (G C G)(f_k) / 2),

w_k complex unit Gaussian (real at the Nyquist bin, zero at DC), x = irfft(X) + mean,
so E[x x^T] integrates G C G: the series has the model's spectrum, variance and
cross-correlation.  M = max(frames, 4096) so short series still get the slow part of
the spectrum (the first ``frames`` samples are kept; a long series wraps around
smoothly).  Each series has its own seed (numpy default_rng), so a lamp's flicker does
not depend on which other lamps are synthesized with it, and one seed reproduces
bit-for-bit.

Frame rate: a series for a slower target rate is the model-rate series averaged over
each target frame's interval (a camera shutter open for the whole frame); a target
rate above the model's is refused (the video says nothing above its Nyquist rate).
Brightness is clipped at 0 (a flame cannot emit negative power).
"""
import math

import numpy as np

from ..core.errors import InputError
from . import spectrum
from .analyze import FlickerAnalysis

MODEL_CHANNELS = ("brightness", "height", "width", "lean_px")
MAX_ORDER = 30
MIN_LENGTH = 4096
SYNTHESIS_CHUNK = 64        # series per FFT batch (bounds memory for thousands of lamps)
MAX_SYNTHESIS_SAMPLES = 1 << 25   # series x frames at once: 32 Mi frames of 4 channels are 1 GB of float64


def fit_var(x, max_order=MAX_ORDER):
    """Least-squares VAR fit of the (k, N) centred series: (A (p, k, k), Sigma (k, k))."""
    k, n = x.shape
    max_order = max(1, min(max_order, (n // 4) // (k + 1)))
    best = None
    for p in range(1, max_order + 1):
        target = x[:, max_order:].T                                          # (N', k), same rows for every p
        lagged = np.concatenate([x[:, max_order - j:n - j].T for j in range(1, p + 1)], axis=1)
        coefficients, *_ = np.linalg.lstsq(lagged, target, rcond=None)
        residual = target - lagged @ coefficients
        sigma = residual.T @ residual / len(target)
        sign, logdet = np.linalg.slogdet(sigma)
        if sign <= 0:
            raise InputError("flicker model: the analysis channels are linearly dependent; nothing to model")
        aic = len(target) * logdet + 2 * p * k * k
        if best is None or aic < best[0]:
            best = (aic, coefficients.T.reshape(k, p, k).transpose(1, 0, 2), sigma)
    return best[1], best[2]


class FlickerModel:
    """Cross-spectral model of a flame's flicker (see the module docstring)."""

    def __init__(self, fps, coefficients, innovation_covariance, means, height_mean_px, width_mean_px,
                 marginals, provenance=None):
        """marginals: per channel {"coefficients": [...], "innovation_variance": s2} (Burg AR)."""
        k = len(MODEL_CHANNELS)
        if len(marginals) != k:
            raise InputError(f"flicker model: key 'marginals' must have {k} AR models")
        try:
            self.marginals = [(np.asarray(m["coefficients"], dtype=float), float(m["innovation_variance"]))
                              for m in marginals]
        except (KeyError, TypeError, ValueError):
            raise InputError("flicker model: each of 'marginals' needs 'coefficients' and 'innovation_variance'") from None
        if not all(s2 > 0 and a.ndim == 1 and np.all(np.isfinite(a)) for a, s2 in self.marginals):
            raise InputError("flicker model: 'marginals' must have finite coefficients and innovation_variance > 0")
        self.fps = float(fps)
        self.coefficients = np.asarray(coefficients, dtype=float)
        self.innovation_covariance = np.asarray(innovation_covariance, dtype=float)
        self.means = np.asarray(means, dtype=float)
        self.height_mean_px = float(height_mean_px)
        self.width_mean_px = float(width_mean_px)
        self.provenance = dict(provenance or {})
        self.fps = spectrum.check_fps(self.fps, "flicker model: key 'fps'")
        if self.coefficients.ndim != 3 or self.coefficients.shape[1:] != (k, k) or len(self.coefficients) < 1:
            raise InputError(f"flicker model: key 'coefficients' must have shape (p, {k}, {k}), p >= 1")
        if self.innovation_covariance.shape != (k, k):
            raise InputError(f"flicker model: key 'innovation_covariance' must be {k} x {k}")
        if self.means.shape != (k,):
            raise InputError(f"flicker model: key 'means' must have {k} values")
        finite = [np.all(np.isfinite(a)) for a in (self.coefficients, self.innovation_covariance, self.means)]
        if not all(finite):
            raise InputError("flicker model: keys 'coefficients', 'innovation_covariance', 'means' must be finite")
        try:
            self._sigma_root = np.linalg.cholesky(self.innovation_covariance)
        except np.linalg.LinAlgError:
            raise InputError("flicker model: key 'innovation_covariance' must be positive definite") from None
        if not (self.height_mean_px > 0 and self.width_mean_px > 0):
            raise InputError("flicker model: keys 'height_mean_px' and 'width_mean_px' must be > 0")

    @classmethod
    def from_analysis(cls, analysis):
        """VAR model of a FlickerAnalysis (its brightness, height, width and lean series)."""
        if not isinstance(analysis, FlickerAnalysis):
            analysis = FlickerAnalysis.from_dict(analysis)
        channels = np.stack([analysis.brightness, analysis.height_px / analysis.height_px.mean(),
                             analysis.width_px / analysis.width_px.mean(), analysis.lean_px])
        means = channels.mean(axis=1)
        if np.any(channels.std(axis=1) == 0):
            raise InputError("flicker model: a channel of the analysis is constant; nothing to model")
        coefficients, sigma = fit_var(channels - means[:, None])
        marginals = [analysis.spectra[f"ar_{name}"] for name in ("brightness", "height", "width", "lean_px")]
        provenance = {"source": analysis.source, "frames": len(analysis), "order": len(coefficients),
                      "analysis_dominant_frequency_hz": analysis.dominant_frequency_hz,
                      "analysis_psd_peak_height": analysis.psd_peak_height}
        return cls(analysis.fps, coefficients, sigma, means, analysis.height_px.mean(),
                   analysis.width_px.mean(), marginals, provenance)

    def transfer(self, frequency_hz):
        """H(f) for the given frequencies: (len(f), k, k) complex."""
        f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
        k = len(MODEL_CHANNELS)
        lags = np.arange(1, len(self.coefficients) + 1)
        phases = np.exp(-2j * np.pi * np.multiply.outer(f, lags) / self.fps)          # (F, p)
        denominator = np.eye(k)[None] - np.einsum("fp,pij->fij", phases, self.coefficients)
        return np.linalg.inv(denominator)

    def shaping(self, frequency_hz):
        """G(f) H(f) Sigma^(1/2): (len(f), k, k); the model's spectrum is 2/fs * shaping shaping^H."""
        f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
        h = self.transfer(f) @ self._sigma_root
        var_auto = np.einsum("fij,fij->fi", h, np.conj(h)).real                     # fs/2 * C_ii
        wanted = np.stack([spectrum.ar_psd(a, s2, f, self.fps) for a, s2 in self.marginals], axis=1)
        gain = np.sqrt(wanted * self.fps / 2.0 / var_auto)
        return gain[:, :, None] * h

    def csd(self, frequency_hz):
        """One-sided cross-spectral density matrices (len(f), k, k), C_ij = E[X_i conj X_j] per Hz."""
        h = self.shaping(frequency_hz)
        return 2.0 / self.fps * h @ np.conj(np.swapaxes(h, 1, 2))

    # -- statistics the model promises ------------------------------------------------
    def _grid(self):
        return np.linspace(0.0, self.fps / 2, 8193)

    def covariance(self):
        grid = self._grid()
        return np.real(np.trapz(self.csd(grid), grid, axis=0))

    def variances(self):
        return np.diag(self.covariance())

    def brightness_psd(self, frequency_hz):
        return np.real(self.csd(frequency_hz)[:, 0, 0])

    def dominant_peak(self, min_hz=spectrum.MIN_DOMINANT_HZ):
        """(frequency_hz, psd) of the highest local maximum of the brightness PSD above min_hz."""
        grid = np.arange(min_hz, self.fps / 2, 0.01)
        s = self.brightness_psd(grid)
        interior = np.flatnonzero((s[1:-1] >= s[:-2]) & (s[1:-1] >= s[2:])) + 1
        i = int(interior[np.argmax(s[interior])]) if len(interior) else int(np.argmax(s))
        fine = np.linspace(grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)], 201)
        values = self.brightness_psd(fine)
        j = int(np.argmax(values))
        return float(fine[j]), float(values[j])

    def synthesize(self, frames, seeds, fps=None):
        """Series for each seed: dict of arrays (len(seeds), frames) with keys
        brightness (relative), height_px, width_px, lean_px, at ``fps`` (default: the model's)."""
        frames = int(frames)
        seeds = [int(s) for s in np.atleast_1d(seeds)]
        target = self.fps if fps is None else float(fps)
        if frames < 1:
            raise InputError(f"flicker synthesis: frames must be >= 1 (got {frames})")
        if not seeds:
            raise InputError("flicker synthesis: need at least one seed")
        target = spectrum.check_fps(target, "flicker synthesis: fps")
        if target > self.fps * (1 + 1e-9):
            raise InputError(f"flicker synthesis: target {target:g} fps is faster than the flame video's "
                             f"{self.fps:g} fps (nothing is known above its Nyquist rate)")
        needed = frames if target == self.fps else int(math.ceil(frames * self.fps / target)) + 1
        length = max(needed, MIN_LENGTH)
        length += length % 2
        if len(seeds) * length > MAX_SYNTHESIS_SAMPLES:
            raise InputError(f"flicker synthesis: {len(seeds)} series of {length} model frames is more than "
                             f"{MAX_SYNTHESIS_SAMPLES} at once (fewer --frames or --count)")
        k = len(MODEL_CHANNELS)
        bins = length // 2 + 1
        # E[X X^H] = M * (two-sided spectrum per radian-sample) = M * shaping shaping^H
        shaping = math.sqrt(length) * self.shaping(np.arange(bins) * self.fps / length)
        out = np.empty((len(seeds), frames, k))
        for first in range(0, len(seeds), SYNTHESIS_CHUNK):
            chunk = seeds[first:first + SYNTHESIS_CHUNK]
            noise = np.empty((len(chunk), bins, k), dtype=complex)
            for n, seed in enumerate(chunk):
                g = np.random.default_rng([seed, 0xF11C]).standard_normal((2, bins, k))
                noise[n] = (g[0] + 1j * g[1]) / math.sqrt(2.0)
            noise[:, 0] = 0.0
            noise[:, -1] = noise[:, -1].real * math.sqrt(2.0)
            shaped = np.einsum("bij,sbj->sbi", shaping, noise)
            series = np.fft.irfft(shaped, n=length, axis=1)[:, :needed] + self.means[None, None, :]
            if target != self.fps:
                series = _shutter_average(series, self.fps, target, frames)
            out[first:first + len(chunk)] = series
        series = out
        return {
            "brightness": np.maximum(series[..., 0], 0.0),
            "height_px": self.height_mean_px * series[..., 1],
            "width_px": self.width_mean_px * series[..., 2],
            "lean_px": series[..., 3],
        }

    # -- serialisation ----------------------------------------------------------------
    def to_dict(self):
        return {"kind": "caustic_cones.flicker.model", "version": 1, "fps": self.fps,
                "channels": list(MODEL_CHANNELS), "coefficients": self.coefficients.tolist(),
                "innovation_covariance": self.innovation_covariance.tolist(),
                "means": self.means.tolist(), "height_mean_px": self.height_mean_px,
                "width_mean_px": self.width_mean_px,
                "marginals": [{"coefficients": a.tolist(), "innovation_variance": s2} for a, s2 in self.marginals],
                "provenance": self.provenance}

    @classmethod
    def from_dict(cls, data):
        if data.get("kind") != "caustic_cones.flicker.model":
            raise InputError("flicker model: key 'kind' must be 'caustic_cones.flicker.model'")
        for key in ("fps", "coefficients", "innovation_covariance", "means", "height_mean_px", "width_mean_px",
                    "marginals"):
            if key not in data:
                raise InputError(f"flicker model: missing key {key!r}")
        if list(data.get("channels", MODEL_CHANNELS)) != list(MODEL_CHANNELS):
            raise InputError(f"flicker model: key 'channels' must be {list(MODEL_CHANNELS)}")
        try:
            return cls(data["fps"], np.asarray(data["coefficients"], dtype=float),
                       np.asarray(data["innovation_covariance"], dtype=float), np.asarray(data["means"], dtype=float),
                       data["height_mean_px"], data["width_mean_px"], data["marginals"], data.get("provenance"))
        except (TypeError, ValueError) as error:
            if isinstance(error, InputError):
                raise
            raise InputError(f"flicker model: keys must be numeric arrays of the documented shapes ({error})") from None


def _shutter_average(series, source_fps, target_fps, frames):
    """Average model-rate samples (each held for 1/source_fps) over target frame intervals:
    (S, N, k) -> (S, frames, k), via the running integral at the frame edges."""
    cumulative = np.concatenate([np.zeros_like(series[:, :1]), np.cumsum(series, axis=1)], axis=1)
    position = np.arange(frames + 1) * (source_fps / target_fps)        # edges in source samples
    index = np.minimum(position.astype(int), series.shape[1] - 1)
    fraction = (position - index)[None, :, None]
    integral = cumulative[:, index] + fraction * series[:, index]
    return np.diff(integral, axis=1) * (target_fps / source_fps)
