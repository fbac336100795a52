"""Photographs -> Caustic Cone profiles (bpy-free; not shipped in the extension).

Steps, one module each: ``photos`` (read a capture folder), ``hdr`` (merge the
brackets), ``markers`` (ArUco -> homography -> floor grid), ``calibrate`` (pixel
values -> W/m^2 per W), ``radial`` (axis and azimuthal profile), ``cone`` (the
near-field cone fit over heights) and
``pipeline`` (the `fit` verb); the fitted cones' floor maps are :mod:`caustic_cones.evaluate.model_maps`. Predicting a profile at any fill and height, and the
cone's forward model and the ray optics the fit uses, are :mod:`caustic_cones.lamp_profiles`
(the add-on ships them).
"""
