"""The profile a light asks for (shipped in the extension, numpy only).

``builtins`` (the profiles in ``data/profiles``), ``lamp`` (fixture, fill, height -> the
light's profile), ``predict`` (the fitted cones at any fill: ray optics times the
photographs' correction, or quantile displacement), ``cone_model`` (a cone's floor
profile E(r), the forward model the fit inverts), ``raytrace``/``rayoptics`` (the 3-D and
meridional ray optics of the apparatus description) and ``analytic`` (the TEST profiles).
"""
