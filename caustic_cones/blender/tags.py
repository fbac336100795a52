"""Role tags: which part of the add-on made an object, collection or mesh (``obj["cc_role"]``).

Every object the hall builder and the lamp placement make carries its role, so each
operator removes exactly its own role's objects; the hall's root empty and the plan
stored on the scene are found through the same tags. A small module of its own, so
nothing imports the hall builder to tag or find a lamp.
"""
import json

import bpy

from ..core.errors import InputError
from ..scene.plan import HallPlan

ROLE_KEY = "cc_role"
HALL_ROLE = "mosque"
PLAN_KEY = "cc_mosque_plan"
ROOT_NAME = "Cordoba"
JAR_ROLE, POLY_ROLE = "jar_lamp", "polycandelon"
LUX_ROLE = "lux_map"
MODEL_ROLE = "lamp_model"             # the lamp models' shared meshes and flame materials


def role_collection(scene, name, role):
    """The collection ``name`` (tagged with ``role``), made if missing, linked under the scene."""
    coll = bpy.data.collections.get(name)
    if coll is None:
        coll = bpy.data.collections.new(name)
        coll[ROLE_KEY] = role
    if coll.name not in scene.collection.children:
        scene.collection.children.link(coll)
    return coll


def hall_root(scene=None):
    """The root empty whose local frame is the hall frame (None if the hall is not built)."""
    root = bpy.data.objects.get(ROOT_NAME)
    return root if root is not None and root.get(ROLE_KEY) == HALL_ROLE else None


def stored_plan(scene):
    """The HallPlan the scene was built with; InputError if the scene has none."""
    text = scene.get(PLAN_KEY)
    if not text:
        raise InputError(f"scene {scene.name!r} has no Córdoba hall (build it with `mosque` first)")
    where = f"scene {scene.name!r}: {PLAN_KEY}"
    if not isinstance(text, str):
        raise InputError(f"{where} must be the hall plan as JSON text, got {type(text).__name__}; rebuild the hall")
    try:
        return HallPlan.from_dict(json.loads(text))
    except json.JSONDecodeError as error:
        raise InputError(f"{where} is not valid JSON ({error.msg} at character {error.pos}); rebuild the hall") from None
    except (InputError, TypeError) as error:
        raise InputError(f"{where}: {error}; rebuild the hall") from None
