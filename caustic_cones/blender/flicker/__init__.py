"""Build/Clear Flicker and the drawn flame."""
