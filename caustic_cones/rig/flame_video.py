"""Side-view video of a bare flickering flame whose flicker follows a known spectrum.

The flame's relative brightness b(t), geometric height h(t) (pixels, base to tip),
width w(t) and lean l(t) (horizontal offset of the tip from the base, pixels) are
driven by a seeded stationary Gaussian process sampled at the video rate fs:

    x(n) = sqrt(q) * y(n) / sd_y  +  sum_k sqrt((1 - q) / K) * z_k(n) / sd_z,k

    y(n)   = a1 y(n-1) + a2 y(n-2) + e(n),   a1 = 2 r cos(theta), a2 = -r^2
             (resonant AR(2): a noise-driven damped oscillator, the flame's "puffing")
    z_k(n) = rho_k z_k(n-1) + u_k(n),        rho_k = exp(-2 pi f_k / fs)
             (K = 3 red-noise AR(1) terms with corners f_k = 0.3, 1.5, 7.5 Hz and equal
             variance: a 1/f-like background between the corners)

with e, u_k unit white noise, so x has unit variance.  Two independent realisations
x1, x2 of this process give

    b = 1 + s_b x1,    h = h0 (1 + s_h (c x1 + sqrt(1 - c^2) x2)),
    w = w0 (1 - 0.4 (h / h0 - 1)),    l = s_l (x_lean)

so var(b) = s_b^2, var(h) = (h0 s_h)^2 and corr(b, h) = c exactly.  The lean x_lean
is a third independent, unit-variance mix (half resonant, half a 1 Hz AR(1)).

One-sided power spectral density of b (units 1/Hz, integral over [0, fs/2] = var):

    S_b(f) = s_b^2 * 2/fs * [ q / sd_y^2 / |1 - a1 E - a2 E^2|^2
                              + sum_k (1 - q)/K / sd_z,k^2 / |1 - rho_k E|^2 ],
    E = exp(-i 2 pi f / fs),   sd_y^2 = (1 - a2) / ((1 + a2) ((1 - a2)^2 - a1^2)),
    sd_z,k^2 = 1 / (1 - rho_k^2).

The seed draws the dominant frequency f_d uniformly in [5, 15] Hz, the quality
factor Q = f_d / B in [4, 6] (B = -3 dB full width, r = exp(-pi B / fs)); theta is
then solved so that the peak of S_b is exactly at f_d (the background tilts it).

Rendering: a soft teardrop, brightest in its lower middle, with a blue base and a
yellow-white core fading to orange (a ~1900 K candle flame as an 8-bit camera sees it),
emissive on a dark background with a faint gradient and Gaussian sensor noise.  Each
frame is scaled so that its noise-free Rec.601 luma sum is b(t) times a constant:
the video's integrated brightness is the truth b(t), not just its shape.

The returned truth dict has the analytic values (the process) and, under "sample",
the statistics of the realised 10-second series put into the video (Welch settings
recorded beside them), because a 10 s sample of this process scatters by ~20 % in
variance and PSD peak height around the analytic values.
"""
import math
import os

import numpy as np

from ..core.atomic import replacing_file, replacing_folder
from ..core.errors import InputError

BACKGROUND_CORNERS_HZ = (0.3, 1.5, 7.5)
LEAN_CORNER_HZ = 1.0
WIDTH_HEIGHT_COUPLING = 0.4
BURN_IN = 4000
# Welch settings used for the "sample" truth (scipy.signal.welch)
WELCH = {"window": "hann", "nperseg": 256, "noverlap": 128, "detrend": "constant", "scaling": "density"}
# Rec.601 luma weights in OpenCV's BGR channel order (cv2.COLOR_BGR2GRAY)
LUMA_BGR = np.array([0.114, 0.587, 0.299])


def draw_parameters(seed, fps):
    """The seeded process parameters (a dict of floats), before solving theta."""
    rng = np.random.default_rng([int(seed), 0xF1A3E])
    dominant = float(rng.uniform(5.0, 15.0))
    quality = float(rng.uniform(4.0, 6.0))
    return {
        "dominant_frequency_hz": dominant,
        "quality_factor": quality,
        "pole_radius": math.exp(-math.pi * dominant / quality / fps),
        "resonant_fraction": float(rng.uniform(0.7, 0.85)),
        "brightness_sd": float(rng.uniform(0.08, 0.15)),
        "height_sd_relative": float(rng.uniform(0.08, 0.15)),
        "brightness_height_correlation": float(rng.uniform(0.6, 0.9)),
        "height_mean_px": float(rng.uniform(80.0, 105.0)),
        "width_mean_px": float(rng.uniform(24.0, 32.0)),
        "lean_sd_px": float(rng.uniform(2.0, 4.0)),
    }


def _ar2_variance(a1, a2):
    return (1.0 - a2) / ((1.0 + a2) * ((1.0 - a2) ** 2 - a1 ** 2))


def unit_psd(frequency_hz, fps, pole_radius, pole_angle, resonant_fraction):
    """One-sided PSD (1/Hz) of the unit-variance driver x at the given frequencies."""
    f = np.asarray(frequency_hz, dtype=float)
    e = np.exp(-2j * np.pi * f / fps)
    a1, a2 = 2.0 * pole_radius * math.cos(pole_angle), -pole_radius ** 2
    s = resonant_fraction / _ar2_variance(a1, a2) / np.abs(1.0 - a1 * e - a2 * e * e) ** 2
    for corner in BACKGROUND_CORNERS_HZ:
        rho = math.exp(-2.0 * math.pi * corner / fps)
        s = s + (1.0 - resonant_fraction) / len(BACKGROUND_CORNERS_HZ) * (1.0 - rho * rho) / np.abs(1.0 - rho * e) ** 2
    return 2.0 / fps * s


def brightness_psd(frequency_hz, truth):
    """Analytic one-sided PSD (1/Hz) of the relative brightness described by a truth dict."""
    p = truth["psd"]
    return p["brightness_sd"] ** 2 * unit_psd(frequency_hz, truth["fps"], p["pole_radius"], p["pole_angle_rad"],
                                              p["resonant_fraction"])


def _peak_of(fps, radius, angle, fraction, lo, hi):
    from scipy.optimize import minimize_scalar

    result = minimize_scalar(lambda f: -unit_psd(f, fps, radius, angle, fraction), bounds=(lo, hi),
                             method="bounded", options={"xatol": 1e-9})
    return float(result.x)


def solve_pole_angle(dominant_hz, fps, radius, fraction):
    """theta such that the peak of the driver's PSD is at ``dominant_hz`` (bisection on theta)."""
    from scipy.optimize import brentq

    def peak_error(theta):
        return _peak_of(fps, radius, theta, fraction, 0.5 * dominant_hz, min(2.0 * dominant_hz, 0.499 * fps)) - dominant_hz

    centre = 2.0 * math.pi * dominant_hz / fps
    return float(brentq(peak_error, 0.6 * centre, 1.6 * centre, xtol=1e-12))


def _unit_process(rng, n, fps, radius, angle, fraction):
    from scipy.signal import lfilter

    a1, a2 = 2.0 * radius * math.cos(angle), -radius ** 2
    total = n + BURN_IN
    y = lfilter([1.0], [1.0, -a1, -a2], rng.standard_normal(total))[BURN_IN:]
    x = math.sqrt(fraction / _ar2_variance(a1, a2)) * y
    for corner in BACKGROUND_CORNERS_HZ:
        rho = math.exp(-2.0 * math.pi * corner / fps)
        z = lfilter([1.0], [1.0, -rho], rng.standard_normal(total))[BURN_IN:]
        x += math.sqrt((1.0 - fraction) / len(BACKGROUND_CORNERS_HZ) * (1.0 - rho * rho)) * z
    return x


def flame_series(seed, fps, frames):
    """(params, series): the seeded process parameters and the true per-frame series
    {"brightness", "height_px", "width_px", "lean_px"} (float64 arrays of ``frames``)."""
    params = draw_parameters(seed, fps)
    params["pole_angle_rad"] = solve_pole_angle(params["dominant_frequency_hz"], fps, params["pole_radius"],
                                                params["resonant_fraction"])
    rng = np.random.default_rng([int(seed), 0x5E41E5])
    shape = (fps, params["pole_radius"], params["pole_angle_rad"], params["resonant_fraction"])
    x1 = _unit_process(rng, frames, *shape)
    x2 = _unit_process(rng, frames, *shape)
    x3 = _unit_process(rng, frames, fps, params["pole_radius"], params["pole_angle_rad"], 1.0)
    from scipy.signal import lfilter

    rho = math.exp(-2.0 * math.pi * LEAN_CORNER_HZ / fps)
    z = lfilter([1.0], [1.0, -rho], rng.standard_normal(frames + BURN_IN))[BURN_IN:] * math.sqrt(1.0 - rho * rho)
    c = params["brightness_height_correlation"]
    height_rel = params["height_sd_relative"] * (c * x1 + math.sqrt(1.0 - c * c) * x2)
    series = {
        "brightness": 1.0 + params["brightness_sd"] * x1,
        "height_px": params["height_mean_px"] * (1.0 + height_rel),
        "width_px": params["width_mean_px"] * (1.0 - WIDTH_HEIGHT_COUPLING * height_rel),
        "lean_px": params["lean_sd_px"] * math.sqrt(0.5) * (x3 + z),
    }
    return params, series


def _base_row(rows):
    return int(round(0.82 * rows))


def video_series(seed, fps, frames, size):
    """flame_series scaled to fit a frame of ``size`` = (rows, cols): exactly the series
    that write_flame_video puts into the video with these arguments."""
    params, series = flame_series(seed, fps, frames)
    base_row = _base_row(int(size[0]))
    if params["height_mean_px"] * 1.6 > base_row:      # a small frame gets a smaller flame
        factor = base_row / (params["height_mean_px"] * 1.6)
        for key in ("height_mean_px", "width_mean_px", "lean_sd_px"):
            params[key] *= factor
        for key in ("height_px", "width_px", "lean_px"):
            series[key] = series[key] * factor
    return params, series


def _smoothstep(edge0, edge1, x):
    t = np.clip((x - edge0) / (edge1 - edge0), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def render_flame(height, width, lean, size, base_row):
    """Noise-free linear BGR float image (H, W, 3) of the flame, unnormalised."""
    rows, cols = size
    # only the flame's bounding box is evaluated; the rest of the frame is exactly zero
    top = max(0, int(base_row - 1.05 * height) - 2)
    bottom = min(rows, int(base_row + 0.1 * height) + 3)
    reach = 0.6 * width + abs(lean) + 4
    left, right = max(0, int(0.5 * cols - reach)), min(cols, int(0.5 * cols + reach) + 2)
    yy, xx = np.mgrid[top:bottom, left:right].astype(float)
    s = (base_row - yy) / height                        # 0 at the base, 1 at the tip
    sc = np.clip(s, 0.0, 1.0)
    centre = 0.5 * cols + lean * sc * sc                # the tip bends most
    # teardrop half-width: widest at s ~ 0.3, round base, pointed tip
    half = 0.5 * width * 2.3 * np.sqrt(sc + 0.02) * (1.0 - sc) ** 1.1 + 1e-3
    d = np.abs(xx - centre) / half
    across = 1.0 - _smoothstep(0.75, 1.15, d)
    along = _smoothstep(-0.04, 0.06, s) * (1.0 - _smoothstep(0.80, 1.02, s))
    core = along * across * (0.35 + 0.65 * np.exp(-((s - 0.35) / 0.3) ** 2))
    hot = np.exp(-d * d / 0.18) * np.exp(-((s - 0.4) / 0.28) ** 2)      # yellow-white core
    blue = np.exp(-((s - 0.02) / 0.06) ** 2) * np.exp(-(d / 1.1) ** 2) * 0.35
    orange = np.array([0.10, 0.55, 1.0])               # BGR
    pale = np.array([0.70, 0.93, 1.0])
    blue_bgr = np.array([1.0, 0.45, 0.25])
    mix = np.clip(hot, 0.0, 1.0)[..., None]
    image = np.zeros((rows, cols, 3))
    image[top:bottom, left:right] = core[..., None] * ((1.0 - mix) * orange + mix * pale) + blue[..., None] * blue_bgr
    return image


def _render_frames(series, size, rng, base_row):
    """Yield uint8 BGR frames; their noise-free luma sums are brightness * a constant."""
    rows, cols = size
    reference = render_flame(np.mean(series["height_px"]), np.mean(series["width_px"]), 0.0, size, base_row)
    reference_luma_sum = float((reference @ LUMA_BGR).sum())
    peak_scale = 160.0 / float(reference.max())        # mean flame peaks at ~160 of 255
    gradient = 5.0 + 4.0 * np.linspace(1.0, 0.0, rows)[:, None] * np.ones((1, cols))
    for i in range(len(series["brightness"])):
        flame = render_flame(series["height_px"][i], series["width_px"][i], series["lean_px"][i], size, base_row)
        scale = peak_scale * series["brightness"][i] * reference_luma_sum / float((flame @ LUMA_BGR).sum())
        frame = flame * scale + (gradient + rng.normal(0.0, 2.0, (rows, cols)))[..., None]
        yield np.clip(np.rint(frame), 0, 255).astype(np.uint8), float((flame * scale).max())


def _welch_settings(n):
    nperseg = min(WELCH["nperseg"], n)
    return dict(WELCH, nperseg=nperseg, noverlap=nperseg // 2)


def _welch_peak(series, fps):
    from scipy.signal import welch

    f, p = welch(series - series.mean(), fs=fps, **_welch_settings(len(series)))
    band = f >= 2.0                                     # above the 1/f background
    i = int(np.argmax(np.where(band, p, -1.0)))
    return float(f[i]), float(p[i])


def write_flame_video(path, *, fps, seconds, size, seed):
    """Render the seeded flame video to ``path`` (.mp4 / .avi through OpenCV, or a folder of
    PNG frames when ``path`` has no video suffix) atomically; return the truth dict
    (TOML-serialisable: floats, ints, strings, nested tables)."""
    import cv2

    fps, seed = int(fps), int(seed)
    rows, cols = (int(size[0]), int(size[1])) if not np.isscalar(size) else (int(size), int(size))
    if fps < 20 or seconds <= 0 or rows < 64 or cols < 64:
        raise InputError(f"flame_video: need fps >= 20, seconds > 0, size >= 64 px (got {fps}, {seconds}, {size})")
    frames = int(round(fps * seconds))
    params, series = video_series(seed, fps, frames, (rows, cols))
    base_row = _base_row(rows)

    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    suffix = os.path.splitext(path)[1].lower()
    rng = np.random.default_rng([seed, 0xBAC6])
    peak = 0.0
    if suffix in (".mp4", ".avi"):
        with replacing_file(path) as temporary:
            fourcc = cv2.VideoWriter_fourcc(*("mp4v" if suffix == ".mp4" else "MJPG"))
            writer = cv2.VideoWriter(temporary, fourcc, float(fps), (cols, rows))
            if not writer.isOpened():
                raise InputError(f"flame_video: OpenCV cannot write {suffix} here; give a folder path for PNG frames")
            for frame, frame_peak in _render_frames(series, (rows, cols), rng, base_row):
                writer.write(frame)
                peak = max(peak, frame_peak)
            writer.release()
    elif suffix == "":
        with replacing_folder(path) as temporary:
            for i, (frame, frame_peak) in enumerate(_render_frames(series, (rows, cols), rng, base_row)):
                if not cv2.imwrite(os.path.join(temporary, f"{i:05d}.png"), frame):
                    raise InputError(f"flame_video: cannot write PNG frames under {folder}")
                peak = max(peak, frame_peak)
    else:
        raise InputError(f"flame_video: path must end in .mp4 or .avi, or be a folder (got {path!r})")

    truth = {
        "seed": seed,
        "fps": fps,
        "frames": frames,
        "size": [rows, cols],
        "dominant_frequency_hz": params["dominant_frequency_hz"],
        "psd": {
            "model": "resonant AR(2) + 3 AR(1) (see caustic_cones.rig.flame_video); one-sided, 1/Hz",
            "pole_radius": params["pole_radius"],
            "pole_angle_rad": params["pole_angle_rad"],
            "quality_factor": params["quality_factor"],
            "resonant_fraction": params["resonant_fraction"],
            "background_corners_hz": list(BACKGROUND_CORNERS_HZ),
            "brightness_sd": params["brightness_sd"],
        },
        "brightness_mean": 1.0,
        "brightness_variance": params["brightness_sd"] ** 2,
        "height_mean_px": params["height_mean_px"],
        "height_variance_px2": (params["height_mean_px"] * params["height_sd_relative"]) ** 2,
        "width_mean_px": params["width_mean_px"],
        "lean_variance_px2": params["lean_sd_px"] ** 2,
        "brightness_height_correlation": params["brightness_height_correlation"],
        "max_pixel_before_noise": peak,
    }
    truth["psd_peak_height"] = float(brightness_psd(params["dominant_frequency_hz"], truth))
    relative = series["brightness"] / series["brightness"].mean()
    sample_f, sample_p = _welch_peak(relative, fps)
    truth["sample"] = {
        "note": "statistics of the realised series in this video (relative brightness = b / mean b)",
        "welch": _welch_settings(frames),
        "brightness_mean": float(series["brightness"].mean()),
        "brightness_variance": float(relative.var()),
        "height_mean_px": float(series["height_px"].mean()),
        "height_variance_px2": float(series["height_px"].var()),
        "width_mean_px": float(series["width_px"].mean()),
        "lean_variance_px2": float(series["lean_px"].var()),
        "brightness_height_correlation": float(np.corrcoef(series["brightness"], series["height_px"])[0, 1]),
        "welch_peak_frequency_hz": sample_f,
        "welch_peak_height": sample_p,
    }
    return truth
