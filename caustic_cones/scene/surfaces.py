"""The hall's surfaces: base colour (linear RGB), roughness and metallic of each material (bpy-free).

Plain colours we can license, chosen to read as the materials of the 10th-century prayer hall
(estimates, not measurements). The floor's reflectance, the luminance of its colour (Rec. 709 Y),
is what turns its illuminance into the luminance an eye sees (``evaluate.caustic_visibility``).
"""
from ..core.colour import luminance

# name -> (base colour (linear RGB), roughness, metallic)
MATERIALS = {
    "brick": ((0.42, 0.10, 0.05), 0.85, 0.0),      # red brick voussoirs
    "stone": ((0.78, 0.72, 0.60), 0.8, 0.0),        # white calcarenite voussoirs and walls
    "plaster": ((0.70, 0.66, 0.58), 0.9, 0.0),      # wall above the arches
    "marble_grey": ((0.40, 0.42, 0.45), 0.35, 0.0),  # al-Hakam II alternated blue-grey ...
    "marble_pink": ((0.62, 0.42, 0.38), 0.35, 0.0),  # ... and pink marble shafts
    "capital": ((0.75, 0.73, 0.68), 0.5, 0.0),
    "wood": ((0.22, 0.12, 0.06), 0.7, 0.0),         # flat timber ceiling
    "floor": ((0.45, 0.40, 0.34), 0.8, 0.0),
    "gold": ((0.80, 0.60, 0.25), 0.35, 1.0),        # mihrab mosaics (gold tesserae)
}

FLOOR_REFLECTANCE = float(luminance(MATERIALS["floor"][0]))
