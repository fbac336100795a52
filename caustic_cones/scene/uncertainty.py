"""How sure a lux figure is (bpy-free): the fitted profile's band, the render's noise and the flame's output.

Every lux figure of the hall (a bay's mean, the share of a bay at or above 5, 10 or 20 lx)
is a function of the lux map E(x). E is linear in every lamp's intensity, so with the lamps
in groups g that share one fitted profile (jar lamps; polycandelon cups),

    E(x) = f * sum_g k_g E_g(x) + N(x)                                     [lx]

where E_g is the group's rendered map at the set-up's nominal flame, and three factors are
uncertain:

* **Flame output** f = Phi / Phi_nominal: what an olive-oil wick flame gives is known only as
  a range, ``FLAME_LUMENS`` (5–13 lm around the nominal 10 lm; sources below), taken as a
  rectangular distribution (GUM type B) over that range, scaled to the set-up's own nominal
  lumens, and common to every flame (one kind of oil and wick). Lux scales with it exactly.
* **Fitted profile** k_g ~ N(1, s_g): the relative standard uncertainty of the group's
  profile, from its band ``intensity_low/high`` (a 2 sigma band, ``fit.pipeline``):
  s_g = sum_theta w (high - low) / (4 sum_theta w I), weights w = I(theta) sin(theta) over the
  lower hemisphere (the flux a floor receives). Summing the band linearly over angles treats
  the band's errors as one scale, the conservative reading of a band whose angles' errors
  are partly shared (the calibration). Groups with the same ``band_key`` (the same fitted
  profile) share k_g, also across the two set-ups of a comparison.
* **Monte Carlo noise** N(x): two renders with half the samples each and different seeds,
  E = (A + B) / 2; D = (A - B) / 2 has the noise's variance at each pixel and is independent
  of E. One pixel's D^2 is a one-sample estimate of a heavy-tailed noise (too few degrees of
  freedom: intervals of small regions covered 35-60 % against a render of 256 samples), so
  the local variance is pooled, V = blur(D^2) over a Gaussian of ``NOISE_POOL_PX`` pixels
  (about 50 pixels' worth), and noise fields are drawn as sqrt(V) times independent normal
  pixels (then smoothed like the map for the shares). Cycles' pixels are slightly
  anti-correlated (blue-noise sampling; neighbour correlation -0.1 to -0.2 measured), so
  region means vary less than independent pixels say: conservative for large regions.

Draws of all three give each figure's distribution, centred on the render's figure (the
plug-in bootstrap: the truth is to the render as the render is to a draw). A bay mean is linear
in E; a readable share is not (noise spreads E across the threshold), and a correction of its
noise bias estimated from the draws (second order in the noise) made the intervals cover
worse, not better, in the coverage tests (a noisy per-region estimate): it is not applied.
Reported: the render's figure, each term's standard uncertainty (the draws' standard
deviation, one term at a time), the combined one (root sum of squares, GUM) and the 95 %
interval (2.5th to 97.5th percentile of the joint draws). Coverage is tested in
``tests/scene/test_uncertainty.py`` (known truths) and ``tests/blender/hall/test_compare.py``
(a few lamps against a render of many samples).

Flame sources (the range is a choice, not a measurement made here):
  - A candle of about 1 cd gives 4 pi cd sr = 12.6 lm; "a typical candle flame has a luminous
    intensity of 1 candela ... about 12 lumens" (University of Waikato, "Physics Stop",
    2010-10-01). 
  - Replica clay oil lamps gave "the equivalent to or double the light of an eight inch modern
    wax candle", closed lamps twice open ones (Elrasheedy & Schindler 2015, "Illuminating the
    past: exploring the function of ancient lamps", Near Eastern Archaeology 78(1):36-42, as
    summarised by bibleexposition.net, 2015-04-16): 12-25 lm for a nozzle lamp's wick.
  - Goniophotometer measurements of replica Roman and Byzantine lamps: Moullou, Doulos &
    Topalis 2015, "Artificial light sources in Roman, Byzantine and post-Byzantine eras: an
    evaluation of their performance", Chronos 32:119-; the brightness and oil consumption of a
    replica Herodian olive-oil lamp against a paraffin candle: Hughes & Gale 2007, "A candle
    in the lab", Physics Education 42(3):271-274 (their figures were not read for this range).
  - The project's range for a small floating wick in a glass lamp, 5-13 lm (the project brief), below
    the nozzle lamps' 12-25 lm; ``flame_range`` widens it.
"""
import math

import numpy as np

FLAME_LUMENS = (5.0, 13.0)          # lm, range of one olive-oil wick flame (module docstring)
FLAME_NOMINAL_LUMENS = 10.0         # lm, the placement default the range is given around
THRESHOLDS_LX = (5.0, 10.0, 20.0)   # readable share at these levels; 10 lx is "readable"
TERMS = ("flame", "profile", "noise")
# Draws of the figures: each is a pass over every pixel of the map per term (seven kinds of draw), and the
# figures keep (draws, regions, thresholds) floats of each: 20 000 draws of a few hundred bays are ~1 GB and
# minutes; 1e8 of them crashed.
MAX_DRAWS = 20000
NOISE_POOL_PX = 2.0                 # Gaussian (pixels) pooling the half-sample variance estimate D^2


def profile_sigma(profile):
    """Relative standard uncertainty s of a profile's downward flux from its band; None without a band."""
    if profile.intensity_low is None or profile.intensity_high is None:
        return None
    sigmas = float((profile.provenance or {}).get("band_sigmas", 2.0))     # fit.pipeline: a 2 sigma band
    down = profile.theta < math.pi / 2
    weight = np.sin(profile.theta[down])
    flux = float(np.sum(weight * profile.intensity[down]))
    if flux <= 0:
        return None
    width = float(np.sum(weight * (profile.intensity_high[down] - profile.intensity_low[down])))
    return width / (2.0 * sigmas * flux)


def blur_stack(images, sigma_px):
    """Gaussian blur of the last two axes with edge renormalisation (``scene.lux.gaussian_blur``'s kernel)."""
    images = np.asarray(images, dtype=np.float64)
    if sigma_px <= 0:
        return images.copy()
    radius = max(1, int(3 * sigma_px))
    offsets = np.arange(-radius, radius + 1)
    kernel = np.exp(-0.5 * (offsets / sigma_px) ** 2)
    kernel /= kernel.sum()

    def along(data, axis):
        out = np.zeros_like(data)
        size = data.shape[axis]
        for offset, weight in zip(offsets, kernel):
            lo, hi = max(0, -offset), min(size, size - offset)
            if lo >= hi:
                continue
            target = [slice(None)] * data.ndim
            source = [slice(None)] * data.ndim
            target[axis], source[axis] = slice(lo, hi), slice(lo + offset, hi + offset)
            out[tuple(target)] += weight * data[tuple(source)]
        return out

    ones = along(along(np.ones(images.shape[-2:]), -2), -1)
    return along(along(images, -2), -1) / ones


def draw_factors(rng, count, sigmas, flame_range=(FLAME_LUMENS[0] / FLAME_NOMINAL_LUMENS,
                                                  FLAME_LUMENS[1] / FLAME_NOMINAL_LUMENS)):
    """Draws of the flame factor f (count,) and of k for every band key {key: (count,)} (s None or 0: k = 1)."""
    low, high = flame_range
    flame = rng.uniform(low, high, count)
    profile = {key: (np.maximum(rng.normal(1.0, s, count), 0.0) if s else np.ones(count))
               for key, s in sorted(sigmas.items())}
    return {"flame": flame, "profile": profile}


class LuxEnsemble:
    """The lux map of one set-up as group maps from two half-sample renders, and its figures' draws.

    ``halves``: (G, 2, H, W) lux, each group's two half-sample maps at the set-up's nominal
    flame; ``groups``: G dicts with 'band_key' and 'sigma' (relative 1 sigma of the profile or
    None); ``cells``: {name: boolean (H, W) mask} of the regions reported (bays, the whole floor);
    ``smooth_px``: the Gaussian that thresholds are read on (``scene.lux``).
    """

    def __init__(self, halves, groups, cells, smooth_px, thresholds=THRESHOLDS_LX):
        self.halves = np.asarray(halves, dtype=np.float64)
        if self.halves.ndim != 4 or self.halves.shape[1] != 2 or self.halves.shape[0] != len(groups):
            raise ValueError(f"lux ensemble: halves must be (groups, 2, H, W), got {self.halves.shape} for "
                             f"{len(groups)} groups")
        if not np.isfinite(self.halves).all():
            raise ValueError("lux ensemble: a half-sample map holds NaN or infinite values")
        self.groups = list(groups)
        self.names = list(cells)
        self.masks = np.array([np.asarray(cells[name], dtype=bool) for name in self.names])
        self.counts = self.masks.reshape(len(self.names), -1).sum(axis=1)
        if (self.counts == 0).any():
            raise ValueError(f"lux ensemble: region {self.names[int(np.argmin(self.counts))]!r} holds no pixel")
        # pixels fall into "atoms" (the same regions; bays are disjoint, the floor holds them all): one
        # bincount per draw sums the atoms, O(pixels), and a small matrix sums atoms into regions
        patterns, self._atom = np.unique(self.masks.reshape(len(self.names), -1).T, axis=0, return_inverse=True)
        self._atom = self._atom.reshape(-1)
        self._atoms_in_region = patterns.T.astype(np.float64)               # (regions, atoms)
        self.smooth_px = float(smooth_px)
        self.thresholds = tuple(thresholds)
        self.group_maps = self.halves.mean(axis=1)                       # (G, H, W)
        self.group_smoothed = blur_stack(self.group_maps, self.smooth_px)
        difference = 0.5 * (self.halves[:, 0] - self.halves[:, 1]).sum(axis=0)
        self.noise_sd = np.sqrt(blur_stack(difference ** 2, NOISE_POOL_PX))
        self.lux = self.group_maps.sum(axis=0)
        self.smoothed = self.group_smoothed.sum(axis=0)

    def sigmas(self):
        """{band key: relative profile sigma} of this set-up's groups."""
        return {group["band_key"]: group.get("sigma") for group in self.groups}

    def _statistics(self, raw, smooth):
        """(n, regions) means of ``raw`` and (n, regions, thresholds) shares of ``smooth`` at or above each level."""
        atoms = self._atoms_in_region.shape[1]

        def per_region(values):          # (n, H, W) -> (n, regions) means
            n = values.shape[0]
            index = (self._atom[None, :] + atoms * np.arange(n)[:, None]).ravel()
            sums = np.bincount(index, weights=values.reshape(n, -1).ravel(), minlength=n * atoms).reshape(n, atoms)
            return sums @ self._atoms_in_region.T / self.counts

        shares = np.stack([per_region((smooth >= level).astype(np.float64)) for level in self.thresholds], axis=-1)
        return per_region(raw), shares

    def nominal(self):
        means, shares = self._statistics(self.lux[None], self.smoothed[None])
        return means[0], shares[0]

    def draws(self, factors, rng, terms=TERMS, chunk=32):
        """Figures of every draw: ((n, regions) means, (n, regions, thresholds) shares), with the factors of
        ``factors`` (``draw_factors``) for the terms named in ``terms`` and 1 (or no noise) for the others."""
        count = len(factors["flame"])
        keys = [group["band_key"] for group in self.groups]
        means, shares = [], []
        for start in range(0, count, chunk):
            stop = min(count, start + chunk)
            n = stop - start
            flame = factors["flame"][start:stop] if "flame" in terms else np.ones(n)
            scale = np.ones((n, len(keys)))          # (n, G); a hall without lamps has G = 0 and a dark map
            if "profile" in terms:
                for column, key in enumerate(keys):
                    scale[:, column] = factors["profile"][key][start:stop]
            scale *= flame[:, None]
            raw = np.einsum("ng,ghw->nhw", scale, self.group_maps)
            smooth = np.einsum("ng,ghw->nhw", scale, self.group_smoothed)
            if "noise" in terms:
                field = self.noise_sd[None] * rng.standard_normal((n,) + self.noise_sd.shape)
                raw += field
                smooth += blur_stack(field, self.smooth_px)
            m, s = self._statistics(raw, smooth)
            means.append(m)
            shares.append(s)
        return np.concatenate(means), np.concatenate(shares)


def summarise(nominal, term_draws, joint, given_flame=None):
    """Figures with uncertainty from draws: dict of arrays 'value', 'u_<term>', 'u', 'low', 'high', and 'dominant'.

    ``nominal``: the figures of the render; ``term_draws``: {term: draws with only that term};
    ``joint``: draws with every term (module docstring).
    """
    out = {"value": nominal}
    for term, draws in term_draws.items():
        out[f"u_{term}"] = draws.std(axis=0)
    out["u"] = np.sqrt(sum(out[f"u_{term}"] ** 2 for term in term_draws))
    out["low"], out["high"] = np.percentile(joint, 2.5, axis=0), np.percentile(joint, 97.5, axis=0)
    if given_flame is not None:         # the interval if the flame gave exactly the nominal lumens
        out["low_at_flame"] = np.percentile(given_flame, 2.5, axis=0)
        out["high_at_flame"] = np.percentile(given_flame, 97.5, axis=0)
    out["dominant"] = max(term_draws, key=lambda term: float(np.median(out[f"u_{term}"])))
    return out


def figures(ensembles, rng, count=400, flame_range=None):
    """Uncertain figures of one set-up (a list of one ensemble) or of a comparison (two: then also B - A).

    Returns {'a': {...}, 'b': {...}, 'difference': {...}}, each {'mean': summary, 'share': summary}
    (``summarise``), and 'dominant': the term with the largest standard uncertainty on each kind.
    The flame and the profiles' factors are shared by the set-ups (same flames; same fitted
    profile wherever the band key is the same); the renders' noise is not.
    """
    sigmas = {}
    for ensemble in ensembles:
        sigmas.update(ensemble.sigmas())
    kwargs = {} if flame_range is None else {"flame_range": flame_range}
    factors = draw_factors(rng, count, sigmas, **kwargs)
    per = []
    for ensemble in ensembles:
        nominal = ensemble.nominal()
        terms = {term: ensemble.draws(factors, rng, terms=(term,)) for term in TERMS}
        joint = ensemble.draws(factors, rng)
        fixed = ensemble.draws(factors, rng, terms=("profile", "noise"))
        per.append((nominal, terms, joint, fixed))
    labels = ["a", "b"][:len(ensembles)]
    result = {}
    for label, (nominal, terms, joint, fixed) in zip(labels, per):
        result[label] = _kinds(nominal, terms, joint, fixed)
    if len(per) == 2:
        (na, ta, ja, fa), (nb, tb, jb, fb) = per

        def minus(first, second):
            return tuple(b - a for a, b in zip(first, second))
        result["difference"] = _kinds(minus(na, nb), {term: minus(ta[term], tb[term]) for term in TERMS},
                                      minus(ja, jb), minus(fa, fb))
    return result


def _kinds(nominal, terms, joint, fixed):
    return {kind: summarise(nominal[index], {term: draws[index] for term, draws in terms.items()}, joint[index],
                            fixed[index])
            for index, kind in enumerate(("mean", "share"))}
