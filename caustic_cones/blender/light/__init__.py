"""The Caustic Cone light: properties, Python API, Cycles tree, EEVEE bundle, drivers, handlers, bake, operators, panels, the drawn flame's material."""
