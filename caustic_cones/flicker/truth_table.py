"""Print the flicker analysis of every captures/*/flame.mp4 against its truth.toml.

    python -m caustic_cones.flicker.truth_table [CAPTURES_DIR]

Columns: dominant frequency (analytic truth / estimated on the true series / measured
from the video, Hz), AR PSD peak height of the relative brightness (analytic / true
series / video, 1/Hz), brightness variance (analytic / true series / video).  The true
series is regenerated from the truth's seed (caustic_cones.rig.flame_video.video_series).
"""
import sys
import tomllib
from pathlib import Path

from . import spectrum
from .analyze import analyze_video


def rows(captures):
    from ..rig import flame_video

    for folder in sorted(Path(captures).glob("*/")):
        truth_file, video = folder / "truth.toml", folder / "flame.mp4"
        if not (truth_file.is_file() and video.is_file()):
            continue
        truth = tomllib.loads(truth_file.read_text()).get("flame_video")
        if not truth or "dominant_frequency_hz" not in truth:
            continue
        _, series = flame_video.video_series(truth["seed"], truth["fps"], truth["frames"], truth["size"])
        relative = series["brightness"] / series["brightness"].mean()
        a, s2 = spectrum.fit_ar(relative)
        true_f, true_peak = spectrum.dominant_peak(a, s2, truth["fps"])
        analysis = analyze_video(video)
        yield (folder.name, truth["dominant_frequency_hz"], true_f, analysis.dominant_frequency_hz,
               truth["psd_peak_height"], true_peak, analysis.psd_peak_height,
               truth["brightness_variance"], relative.var(), analysis.brightness.var())


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    captures = argv[0] if argv else Path(__file__).resolve().parents[2] / "captures"
    header = ("capture", "f_true", "f_series", "f_video", "peak_true", "peak_series", "peak_video",
              "var_true", "var_series", "var_video")
    print("%-28s %7s %8s %7s %10s %11s %10s %9s %10s %9s" % header)
    worst = [0.0, 0.0, 0.0, 0.0]
    for r in rows(captures):
        print("%-28s %7.3f %8.3f %7.3f %10.5f %11.5f %10.5f %9.5f %10.5f %9.5f" % r)
        worst = [max(worst[0], abs(r[3] - r[1])), max(worst[1], abs(r[3] - r[2])),
                 max(worst[2], abs(r[6] / r[5] - 1)), max(worst[3], abs(r[9] / r[8] - 1))]
    print(f"max |f_video - f_true| = {worst[0]:.3f} Hz, max |f_video - f_series| = {worst[1]:.3f} Hz, "
          f"max peak error vs series = {worst[2]:.1%}, max variance error vs series = {worst[3]:.1%}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
