"""Light, hall, flicker and speed-against-error benchmarks (bpy); not shipped in the extension zip."""
