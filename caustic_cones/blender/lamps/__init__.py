"""Jar lamps and polycandela: placement, visible models, shared cone lights, level of detail; a lamp from a drawn vessel (from_profile)."""
