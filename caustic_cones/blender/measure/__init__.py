"""Floor renders: the floor-map engines, the lux map and the benches render a floor through these."""
