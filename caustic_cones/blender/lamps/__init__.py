"""Jar lamps and polycandela: placement, visible models, shared cone lights, level of detail."""
