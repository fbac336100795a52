"""The cones from the photographed floors themselves (fit.transport), on lamps whose departure is known.

The photographs are made by the independent floor model of ``cone_model.design_matrix`` (flux binning of the
crossing cone), not by the fit's own ``TrackModel``; the out-of-family lamp is traced from its own drawing
(rig.drawn_departures) by the ray optics, the fit given the nominal description's trace."""
import math

import numpy as np
import pytest

from caustic_cones.core.apparatus import DEFAULT_PATH, load_apparatus, parse_apparatus
from caustic_cones.fit import cone, photo_fit, pipeline, transport
from caustic_cones.lamp_profiles import cone_model, raytrace

HEIGHTS = (("ground", 0.12), ("six_inch", 0.27), ("fifteen_inch", 0.5))


def _prior():
    """A ring at 30 degrees over a floor, four equal-flux bundles per direction 5-35 mm before the axis."""
    theta = np.arange(0.0, math.pi + raytrace.PRIOR_STEP / 2, raytrace.PRIOR_STEP)
    intensity = 0.02 + 0.25 * np.exp(-0.5 * ((np.degrees(theta) - 30.0) / 4.0) ** 2)
    knots = np.radians(np.arange(0.0, 90.5, 1.0))
    offsets = -np.tile([0.005, 0.015, 0.025, 0.035], (knots.size, 1)) * np.sin(knots)[:, None]
    return raytrace.Prior(theta, intensity, knots, offsets, np.zeros((knots.size, 1)), 1000, 0.0)


def _photographs(prior, offsets, skew, source=0.003, heights=HEIGHTS):
    depth = raytrace.offset_depth_function(prior.depth_theta, offsets, skew)
    out = []
    for name, flame_z in heights:
        radius = (np.arange(260) + 0.5) * 0.0023
        obs = cone_model.Observation(name, flame_z, radius, np.zeros(radius.size), np.full(radius.size, 1e-6),
                                     np.ones(radius.size, dtype=bool))
        nodes = prior.theta[prior.theta <= np.radians(80.0)]
        obs.mean = cone_model.design_matrix(obs, nodes, 0.0, source, depth, samples=20000) @ prior.intensity[:nodes.size]
        out.append(obs)
    return out


def _held_out(fit, obs):
    model = cone_model.predict_radial(fit, obs.radius, obs.flame_z, fit.depth())
    w = cone._weights(obs)
    return math.sqrt(float(np.sum((w * (model - obs.mean)) ** 2)))


def test_a_departure_that_changes_with_direction_is_followed_where_one_warp_cannot():
    prior = _prior()
    # the lines of directions below 20 degrees as described, those past 40 degrees from 20 mm higher: no one
    # shift of every line does that
    rise = np.interp(np.degrees(prior.depth_theta), [0.0, 20.0, 40.0, 90.0], [0.0, 0.0, 0.02, 0.02])
    offsets = prior.offsets + rise[:, None] * np.tan(prior.depth_theta)[:, None]
    observations = _photographs(prior, offsets, prior.skew)
    free = transport.fit_transport(observations, prior, select=False)
    led = photo_fit.fit_photo(observations, prior, select=False)
    assert max(free.residuals.values()) < 0.7 * max(led.residuals.values()), (free.residuals, led.residuals)
    assert max(free.residuals.values()) < 0.02, free.residuals
    knots = np.array(free.transport["apex_theta_deg"])
    rises = np.array(free.transport["apex_rise_m"])
    assert np.median(rises[(knots >= 40) & (knots <= 55)]) > 0.012, rises
    assert np.median(rises[knots <= 15]) < 0.006, rises
    # the fit to the two lower heights predicts the third
    lower = transport.fit_transport(observations[:2], prior, select=False)
    assert _held_out(lower, observations[2]) < 0.10


def test_matched_flux_quantiles_recover_a_point_source():
    # every direction from the flame itself, no spread: each flux level's line passes through the flame
    prior = _prior()
    point = np.zeros_like(prior.offsets)
    observations = _photographs(prior, point, prior.skew, source=0.0)
    theta, x0, flux = transport.quantile_lines(observations)
    assert np.max(np.abs(x0)) < 0.004, np.max(np.abs(x0))
    # the flux inside each level's direction is the prior's own: Phi(theta) = int 2 pi I sin
    cells = prior.theta[prior.theta <= np.radians(80.0)]
    inside = np.concatenate([[0.0], np.cumsum(2 * math.pi * prior.intensity[:cells.size - 1]
                                                * (np.cos(cells[:-1]) - np.cos(cells[1:])))])
    expected = np.interp(flux, inside, cells)
    band = (np.degrees(theta) > 5.0) & (np.degrees(theta) < 40.0)
    assert np.max(np.abs(np.degrees(theta[band] - expected[band]))) < 1.0
    fit = transport.fit_quantile(observations, prior)
    assert max(fit.residuals.values()) < 0.10, fit.residuals


def test_bad_input_is_one_clear_error():
    prior = _prior()
    with pytest.raises(cone.ConvergenceError, match="no observations"):
        transport.fit_transport([], prior)
    with pytest.raises(cone.ConvergenceError, match="at least two heights"):
        transport.quantile_lines(_photographs(prior, prior.offsets, prior.skew, heights=HEIGHTS[:1]))


def test_the_free_cones_run_only_where_the_description_is_clearly_wrong():
    prior = _prior()
    as_described = _photographs(prior, prior.offsets, prior.skew)
    moved = _photographs(prior, prior.offsets + 0.03 * np.tan(prior.depth_theta)[:, None], prior.skew)

    class Profile:
        def __init__(self, obs):
            self.radius, self.mean, self.sem = obs.radius, obs.mean, np.full(obs.radius.size, 1e-9)

        def valid(self):
            return np.ones(self.radius.size, dtype=bool)

    messages = []
    for photographs, free in ((as_described, False), (moved, True)):
        group = [{"name": o.name, "flame_z": o.flame_z, "profile": Profile(o), "files": [], "fixture": "round",
                  "fill_name": "none"} for o in photographs]
        models = pipeline.candidate_models(group, pipeline.description_disagreement(group, prior), messages.append)
        assert all((m in models) == free for m in pipeline.FREE_MODELS), models
    assert len(messages) == 1 and "the floors themselves" in messages[0]


def test_a_drawn_departed_lamp_outside_the_family_is_fitted_from_its_floors():
    """The flattened globe with a graded wall (o1 of rig.drawn_departures: no setting of the description's
    numbers draws it), traced from its drawing; the fit is given the nominal globe's trace."""
    import tomllib

    from caustic_cones.rig import drawn_departures

    name, fixture, fill_name, nominal_path, _what, build = drawn_departures.LAMPS[0]
    with open(nominal_path, "rb") as handle:
        nominal = tomllib.load(handle)
    described = load_apparatus(DEFAULT_PATH)
    lamp = parse_apparatus(drawn_departures.lamp_description(nominal, fixture, build), name)
    fill = described.liquid.fill(fill_name)
    truth = raytrace.prior(lamp.configuration(fixture, fill, 0.0), rays=40000)
    prior = raytrace.prior(described.configuration(fixture, fill, 0.0), rays=40000)
    observations = []
    for height in ("ground", "six_inch", "fifteen_inch"):
        true_z = lamp.configuration(fixture, fill, described.height(height)).flame_center[2]
        described_z = described.configuration(fixture, fill, described.height(height)).flame_center[2]
        radius = (np.arange(260) + 0.5) * 0.0023
        obs = cone_model.Observation(height, true_z, radius, np.zeros(radius.size), np.full(radius.size, 1e-6),
                                     np.ones(radius.size, dtype=bool))
        nodes = truth.theta[truth.theta <= math.radians(85.0)]
        obs.mean = cone_model.design_matrix(obs, nodes, 0.0, 0.004, truth.depth(), samples=8000) @ \
            truth.intensity[:nodes.size]
        obs.flame_z = described_z           # the photographer's notes: the described flame height
        observations.append(obs)
    far = max(photo_fit.description_residuals(observations, prior).values())
    fit = transport.fit_transport(observations, prior, select=False)
    assert far > 0.15, far                   # the description is clearly wrong for this lamp
    assert max(fit.residuals.values()) < 0.4 * far, (fit.residuals, far)
