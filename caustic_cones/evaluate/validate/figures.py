"""The PNG figures of the validation report (matplotlib, Agg): I(theta) with bands, photo | prediction | difference, the fill leave-one-out."""
import math
import os

import numpy as np

from .compute import EXTENT


def _save(fig, out, name):
    path = os.path.join(out, name)
    fig.savefig(path, dpi=80, bbox_inches="tight")
    import matplotlib.pyplot as plt

    plt.close(fig)
    return name


def make_figures(out, profiles, truth, measured, predictions, loo_fill_profiles, results, apparatus):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .. import metrics

    os.makedirs(out, exist_ok=True)
    figures = {}
    fixtures = sorted({p.fixture for p in profiles.values()})
    # I(theta) with bands
    fig, axes = plt.subplots(1, len(fixtures), figsize=(5 * len(fixtures), 4), squeeze=False)
    for ax, fixture in zip(axes[0], fixtures):
        for fill in ("none", "medium", "high"):
            p = profiles.get(f"{fixture}-{fill}")
            if p is None:
                continue
            deg = np.degrees(p.theta)
            line, = ax.semilogy(deg, np.maximum(p.intensity, 1e-5), label=f"fill {fill}")
            if p.intensity_low is not None:
                ax.fill_between(deg, np.maximum(p.intensity_low, 1e-5), np.maximum(p.intensity_high, 1e-5),
                                color=line.get_color(), alpha=0.25)
            ax.axvline(p.provenance.get("measured_theta_max_deg", 90), color=line.get_color(), ls=":", lw=0.8)
        ax.axhline(1 / (4 * math.pi), color="k", lw=0.6, ls="--", label="bare flame 1/(4π)")
        ax.set(title=f"{fixture}: fitted I(θ) (band: 2σ)", xlabel="θ from straight down (deg)",
               ylabel="W/sr per W", xlim=(0, 180), ylim=(1e-4, None))
        ax.legend(fontsize=7)
    figures["intensity"] = _save(fig, out, "intensity_curves.png")

    # photo | prediction | difference, per fixture: one row per capture of that fixture
    for fixture in fixtures:
        names = [n for n in sorted(truth) if n.startswith(fixture + "-")]
        if not names:
            continue
        fig, axes = plt.subplots(len(names), 4, figsize=(13, 3.1 * len(names)), squeeze=False)
        for row, name in zip(axes, names):
            t = truth[name]
            vmax = float(np.percentile(t, 99.5)) or 1.0
            panels = ((measured[name], "photo (measured)"), (predictions[name], "prediction"), (t, "ground truth"))
            for ax, (image, title) in zip(row[:3], panels):
                ax.imshow(np.nan_to_num(image), vmin=0, vmax=vmax, cmap="inferno",
                          extent=(-EXTENT / 2, EXTENT / 2, -EXTENT / 2, EXTENT / 2))
                ax.set_title(f"{name}\n{title}" if title == "photo (measured)" else title, fontsize=8)
                ax.set_xticks([])
                ax.set_yticks([])
            diff = predictions[name] - t
            im = row[3].imshow(diff, cmap="RdBu_r", vmin=-vmax / 2, vmax=vmax / 2,
                               extent=(-EXTENT / 2, EXTENT / 2, -EXTENT / 2, EXTENT / 2))
            row[3].set_title(f"prediction - truth (rel L2 {100 * results['captured'][name]['rel_l2']:.1f} %)",
                             fontsize=8)
            row[3].set_xticks([])
            row[3].set_yticks([])
            fig.colorbar(im, ax=row[3], fraction=0.046)
        figures[f"side_by_side_{fixture}"] = _save(fig, out, f"side_by_side_{fixture}.png")

    # fill leave-one-out radial profiles
    loo_names = sorted(results["loo_fill"])
    if loo_names:
        fig, axes = plt.subplots(1, len(loo_names), figsize=(4 * len(loo_names), 3.5), squeeze=False)
        for ax, name in zip(axes[0], loo_names):
            r, t = metrics.radial_mean(truth[name], EXTENT)
            ax.plot(r, 2 * math.pi * r * t, "k", lw=2, label="truth")
            for method, style in (("physical", "-"), ("guided", ":"), ("displacement", "-."), ("linear", "--")):
                if (name, method) in predictions:
                    rr, p = metrics.radial_mean(predictions[(name, method)], EXTENT)
                    l2 = results["loo_fill"][name][method]["rel_l2"]
                    ax.plot(rr, 2 * math.pi * rr * p, style, label=f"{method} ({100 * l2:.0f} %)")
            ax.set(title=f"{name}\nfrom none + high", xlabel="r (m)", ylabel="2πr E(r) (W/m per W)")
            ax.legend(fontsize=7)
        figures["loo_fill"] = _save(fig, out, "loo_fill_profiles.png")

    # ideal vs near field: rel L2 by height
    if results["ideal_vs_near"]:
        fig, ax = plt.subplots(figsize=(6, 4))
        for source, row in sorted(results["ideal_vs_near"].items()):
            if not source.endswith("fifteen_inch"):
                continue
            heights = [h for h in ("ground", "six_inch", "fifteen_inch") if h in row]
            xs = [apparatus.height(h) for h in heights]
            line, = ax.plot(xs, [row[h]["ideal"] for h in heights], "o--", label=f"ideal ({source[:-13]})")
            ax.plot(xs, [row[h]["near_field"] for h in heights], "s-", color=line.get_color())
        ax.set(xlabel="mounting height (m)", ylabel="relative L2", yscale="log",
               title="ideal cone fitted at 15 in (dashed) vs near-field (solid)")
        ax.legend(fontsize=6)
        figures["ideal_vs_near"] = _save(fig, out, "ideal_vs_near_field.png")
    return figures
