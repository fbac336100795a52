"""The Córdoba hall in numbers, bpy-free: hall plan, geometry, lamp layout, tray occlusion, lux tables."""
