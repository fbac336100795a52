"""Caustic Cone lights for placed lamps: one Light datablock (and one set of bundle lights) per profile.

Lamps with the same profile share one Light datablock (one Cycles node tree, one EEVEE
bundle fit) and one set of bundle light datablocks; only the objects differ, so a
thousand lamps cost a thousand small objects, not a thousand fits. The EEVEE influence
distance of each shared light comes from ``eevee_threshold_lux`` (``lamps.place``).
"""
import bpy

from ...core.spot_bundle import influence_distance
from ...core.units import LUMENS_PER_WATT
from ..light import eevee, lights
from ..tags import ROLE_KEY

DEFAULT_EEVEE_THRESHOLD_LUX = 0.01    # irradiance the EEVEE cutoff may drop per lamp (lx); see reports/mosque


class ConeFactory:
    """Makes Caustic Cone objects, reusing one Light (and its bundle lights) per profile key."""

    def __init__(self, scene, coll, root, role, share=True, eevee_tolerance=0.02, eevee_max_spots=12,
                 eevee_threshold_lux=DEFAULT_EEVEE_THRESHOLD_LUX, eevee_shadows=True):
        self.scene, self.coll, self.root, self.role, self.share = scene, coll, root, role, share
        self.eevee_tolerance, self.eevee_max_spots = eevee_tolerance, eevee_max_spots
        self.eevee_threshold = None if eevee_threshold_lux is None else eevee_threshold_lux / LUMENS_PER_WATT
        self.eevee_shadows = bool(eevee_shadows)
        self.templates = {}

    def make(self, key, profile, power, location, name):
        template = self.templates.get(key) if self.share else None
        if template is None:
            obj = lights.add_caustic_cone(self.scene, profile, power=power, location=location, name=name,
                                          height=profile.height if profile.height and profile.height > 0 else None,
                                          fill=profile.fill, fixture=profile.fixture or None, collection=self.coll,
                                          eevee_tolerance=self.eevee_tolerance, eevee_max_spots=self.eevee_max_spots)
            if self.eevee_threshold is not None:
                # obj is the light's only user: sync rebuilds just it (the bundle fit is cached)
                bundle = lights.sync(obj)
                obj.data.caustic_cone.eevee_cutoff_distance = max(
                    influence_distance(bundle, power, self.eevee_threshold), 0.01)   # the update rebuilds the bundle
            if not self.eevee_shadows:
                obj.data.caustic_cone.eevee_shadows = False
            self.templates[key] = obj
        else:
            obj = bpy.data.objects.new(name, template.data)
            self.coll.objects.link(obj)
            obj.location = location
            for child in eevee.bundle_children(template):
                twin = bpy.data.objects.new(child.name, child.data)
                twin[eevee.BUNDLE_KEY] = child[eevee.BUNDLE_KEY]
                self.coll.objects.link(twin)
                twin.parent = obj
                twin.matrix_parent_inverse.identity()
                twin.rotation_euler = child.rotation_euler
                twin.hide_select = True
        obj[ROLE_KEY] = self.role
        obj.parent = self.root
        obj.matrix_parent_inverse.identity()
        obj.location = location
        return obj
