"""The profile a light asks for (shipped, numpy only): built-ins, fixture/fill/height -> Caustic Cone."""
