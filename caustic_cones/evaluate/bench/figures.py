"""The bench's plots (matplotlib, Agg): error against time, cost against lamps and resolution."""
import math

from ...core.atomic import replacing_file


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def plot_error_vs_time(path, rows, fits, headline):
    plt = _plt()
    fig, ax = plt.subplots(figsize=(11, 6))
    colours = plt.get_cmap("tab20").colors
    groups = {}
    for r in rows:
        if r.get("repeats") and math.isfinite(r.get("rel_l2", math.nan)) and r.get("seconds_median", 0) > 0:
            groups.setdefault((r["method"], r.get("variant", "")), []).append(r)
    fit_of = {(f["method"], f["variant"]): f for f in fits}
    t_max = max((r["seconds_median"] for g in groups.values() for r in g), default=1.0)
    for index, ((method, variant), members) in enumerate(sorted(groups.items())):
        members = sorted(members, key=lambda r: r["seconds_median"])
        t = [r["seconds_median"] for r in members]
        e = [r["rel_l2"] for r in members]
        cone = method.startswith("Caustic Cone")
        line, = ax.plot(t, e, "os^vDP*Xhd"[index % 10] + "-", color=colours[(2 * index) % 20 + index // 10],
                        label=f"{method} [{variant}]", ms=6 if cone else 4, lw=2.2 if cone else 1.2)
        fit = fit_of.get((method, variant))
        if fit and method.startswith(("Cycles path", "Mitsuba")):
            import numpy as np
            end = fit["seconds_to_target"] if math.isfinite(fit.get("seconds_to_target", math.nan)) else 100 * t_max
            grid = np.geomspace(t[-1], max(end, t[-1] * 1.01), 50)
            ax.plot(grid, np.sqrt(fit["a"] / grid + fit["b"]), "--", color=line.get_color(), lw=1)
    if headline.get("cone_error") is not None:
        ax.axhline(headline["cone_error"], color="k", lw=0.8, ls=":", label="the Caustic Cone's error (Cycles)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("wall time (s, median)")
    ax.set_ylabel("relative L2 error to ground truth")
    ax.set_title("Speed against error (dashed: fit err² = a/t + b, extrapolated)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    _save(fig, path)
    plt.close(fig)


def plot_scaling(path, scaling_rows):
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for axis, ax, label in (("lamps", axes[0], "lamps"), ("res", axes[1], "map resolution (pixels per side)")):
        groups = {}
        for r in scaling_rows:
            if r["axis"] == axis and r.get("repeats") and math.isfinite(r.get("seconds_median", math.nan)):
                groups.setdefault(r["method"], []).append(r)
        for method, members in sorted(groups.items()):
            members = sorted(members, key=lambda r: r[axis])
            ax.plot([r[axis] for r in members], [r["seconds_median"] for r in members], "o-", label=method, ms=4)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(label)
        ax.set_ylabel("wall time (s, median)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    _save(fig, path)
    plt.close(fig)


def _save(fig, path):
    with replacing_file(path) as temporary:
        fig.savefig(temporary, dpi=120)
