"""Everything the add-on reads at run time, shipped inside the extension (it never reads outside its folder).

- ``apparatus.toml``: the apparatus description the lamp models and the profile prediction use; a copy of
  the project's ``captures/apparatus.toml`` (the rig's and the fit's copy; a test keeps the two identical).
- ``period_lamps.toml``: the period's jar lamp and polycandelon cup of the Córdoba hall, drawn (estimates,
  their basis in the file) for the any-vessel path; the rest of the file is ``apparatus.toml``'s.
- ``profiles/*.json``: the built-in profiles: the fitted cone of every fixture and captured fill
  (``python -m caustic_cones fit --export-builtins`` writes them from ``captures/fits``), which lamp
  placement predicts any fill and height from, and the analytic test profiles (``test_*.json``).
- ``ray_optics_fills.npz``: the ray optics of the shipped fixtures traced on a grid of fills, from which a
  prediction at an uncaptured fill is interpolated (``lamp_profiles.fill_grid``; written by ``make fill-grid``,
  which ``make fit`` runs).
- ``flicker/candle.json``: the default flicker model (``python -m caustic_cones.flicker.make_default_model``).
"""
import os

FOLDER = os.path.dirname(os.path.abspath(__file__))
APPARATUS = os.path.join(FOLDER, "apparatus.toml")
PERIOD_LAMPS = os.path.join(FOLDER, "period_lamps.toml")
PROFILES = os.path.join(FOLDER, "profiles")
FILL_GRID = os.path.join(FOLDER, "ray_optics_fills.npz")
FLICKER_MODEL = os.path.join(FOLDER, "flicker", "candle.json")
