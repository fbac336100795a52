"""Flame flicker: video -> per-frame flame series -> spectra -> seeded generative model.

bpy-free.  ``analyze.analyze_video`` measures a flame video, ``model.FlickerModel``
synthesizes statistically faithful series for any number of lamps, ``cli`` is the
`python -m caustic_cones flicker` verb.
"""
