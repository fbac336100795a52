"""Photographs -> Caustic Cone profiles -> predictions (bpy-free).

Steps, one module each: ``photos`` (read a capture folder), ``hdr`` (merge the
brackets), ``markers`` (ArUco -> homography -> floor grid), ``calibrate`` (pixel
values -> W/m^2 per W), ``radial`` (axis and azimuthal profile), ``cone`` (the
near-field cone fit over heights), ``predict`` (any fill, height, tilt),
``floor_map`` (the `floor-map` verb) and ``pipeline`` (the `fit` verb).
"""
