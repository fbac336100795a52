"""The Córdoba hall: build it, its operators and panel, the lux-map render."""
