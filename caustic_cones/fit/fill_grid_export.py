"""`python -m caustic_cones.fit.fill_grid_export`: the shipped fixtures' ray optics on a grid of fills -> data/.

Traces :func:`caustic_cones.lamp_profiles.raytrace.prior` (``predict.PREDICT_RAYS`` rays, the seed and
quantiles a prediction at an uncaptured fill traces with) of every fixture of the shipped apparatus
(``caustic_cones/data/apparatus.toml``) at the fills 0, ``FILL_STEP``, 2 ``FILL_STEP``, .. 1 (:func:`grid_fills`) and
writes
them as one :class:`caustic_cones.lamp_profiles.fill_grid.FillGrid` (``caustic_cones/data/ray_optics_fills.npz``,
atomically). ``make fill-grid`` runs it and ``make fit`` calls that; the grid depends on the description and
the tracer only, not on the photographs, so it can be regenerated without refitting. ``--prior-cache DIR``
keeps the traced priors (``raytrace.prior``'s cache) for the next run and for
``caustic_cones.evaluate.validate.fill_grid_check``, which measures the step (reports/validation/fill_grid.md).
"""
import argparse
import sys
import time

import numpy as np

from ..core.apparatus import load_apparatus
from ..core.errors import InputError
from ..data import APPARATUS, FILL_GRID
from ..lamp_profiles import raytrace
from ..lamp_profiles.fill_grid import FillGrid, description_key
from ..lamp_profiles.predict import PREDICT_RAYS

# reports/validation/fill_grid.md: the interpolation error at mid-grid fills against the traces' noise and the
# model's error. At step 0.025 a lamp on the ground was 9.5-9.9 % from the direct trace (flat jar, fills 0.26-0.41)
# and 4-6 % below fill 0.1; at step 0.0125 1-2 % there.
FILL_STEP = 0.0125


def grid_fills(step=FILL_STEP):
    """0, step, .., 1 (``step`` must divide 1)."""
    count = round(1.0 / step)
    if count < 1 or abs(count * step - 1.0) > 1e-9:
        raise InputError(f"--step {step} must divide 1 (e.g. 0.025, 0.0125)")
    return np.round(np.arange(count + 1) * (1.0 / count), 12)


def settings():
    """What the traced priors depend on besides the description (stored in the grid, checked by a test)."""
    return {"rays": PREDICT_RAYS, "seed": raytrace.SEED, "quantiles": raytrace.DEPTH_QUANTILES,
            "skew_quantiles": raytrace.SKEW_QUANTILES, "prior_step_rad": raytrace.PRIOR_STEP,
            "depth_step_rad": raytrace.DEPTH_STEP, "max_bounces": raytrace.MAX_BOUNCES}


def build(apparatus, fixtures=None, step=FILL_STEP, prior_cache=None, progress=print):
    """The :class:`FillGrid` of ``fixtures`` (default every fixture of ``apparatus``) on :func:`grid_fills`."""
    fills = grid_fills(step)
    fixtures = list(fixtures or apparatus.fixtures)
    tables, theta, depth_theta = {}, None, None
    for fixture in fixtures:
        apparatus.fixture(fixture)
        priors = []
        start = time.process_time()
        for fill in fills:
            priors.append(raytrace.prior(apparatus.configuration(fixture, float(fill), 0.0), PREDICT_RAYS,
                                         cache=prior_cache))
        theta, depth_theta = priors[0].theta, priors[0].depth_theta
        tables[fixture] = {"key": description_key(apparatus, fixture),
                           "intensity": np.stack([p.intensity for p in priors]),
                           "offsets": np.stack([p.offsets for p in priors]),
                           "skew": np.stack([p.skew for p in priors]),
                           "lost": np.array([p.lost for p in priors])}
        progress(f"{fixture}: {fills.size} fills traced ({time.process_time() - start:.0f} CPU s)")
    return FillGrid(fills, theta, depth_theta, tables, settings())


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m caustic_cones.fit.fill_grid_export", description=__doc__.split("\n")[0])
    parser.add_argument("--step", type=float, default=FILL_STEP, help=f"fill step of the grid (default {FILL_STEP})")
    parser.add_argument("--prior-cache", default=None, help="folder of traced priors to reuse and extend")
    parser.add_argument("--out", default=FILL_GRID, help="output .npz (default the add-on's data/ray_optics_fills.npz)")
    args = parser.parse_args(argv)
    try:
        grid = build(load_apparatus(APPARATUS), step=args.step, prior_cache=args.prior_cache,
                     progress=lambda line: print(line, file=sys.stderr))
        grid.save(args.out)
    except InputError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
