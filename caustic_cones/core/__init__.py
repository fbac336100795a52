"""The bpy-free core: units, profiles, IES files, irradiance on planes, apparatus geometry.

Nothing under this package imports Blender; a test enforces it.
"""
