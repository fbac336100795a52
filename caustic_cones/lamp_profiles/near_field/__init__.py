"""The crossing cone near a lamp: ``splat`` (its rays splatted on any plane, any point) and ``coaxial`` (the
coaxial point lights a Blender light stands in for it with). The planes are ``core.planes.Plane``."""
