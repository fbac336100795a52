"""The lamps a camera sees: meshes and materials from ``core.lamp_model`` (the apparatus description).

Ray visibility (Cycles; EEVEE reads the camera and shadow flags and is kept out of
its light probes): a lamp model is seen by
camera, glossy and transmission rays (so water, oil, wick and flame show through
the glass and in reflections), never by diffuse rays or shadow rays and never sampled
as a light: the Caustic Cone at the flame is the light that leaves the lamp, and a
glass model that cast shadows or its own caustic would count that light twice
(tests/blender/lamps/test_models.py renders the floor with and without the models).

Flame. A vessel model's flame is its own object, a child of the vessel with its origin at the
flame's base (``core.lamp_model.flame_base_z``), so Build Flicker can key its height, width and
lean (``flicker.build``) while the vessel's shared mesh stays. The flame material is one per
Caustic Cone Light datablock (``light.flame``: driven by the light's power, in its colour).

Level of detail: every model object carries ``obj["cc_model"]``, the JSON recipe of its
mesh; ``model_mesh(recipe, detail)`` builds (once) the "near" or the "far" mesh of it
(``lamps.lod`` swaps distant lamps to "far": 8 segments, rods for chains, a 6 x 6 flame, glass
without its EEVEE reflection; the same in Cycles).
"""
import hashlib
import json

import bpy

from ...core import lamp_model
from ...core.apparatus import load_apparatus
from ...data import APPARATUS
from ..light.flame import flame_material
from ..materials import glass_material, shader_material
from ..tags import MODEL_ROLE, ROLE_KEY

MODEL_KEY = "cc_model"
MEDIUM_COLOUR = {"water": (0.96, 0.985, 1.0), "oil": (0.93, 0.80, 0.42), "glass": (0.97, 1.0, 0.98), "air": (1.0, 1.0, 1.0)}


def _glass(key, ior, detail="near"):
    """One interface's material: Cycles refracts, EEVEE blends (``materials.glass_material``); the far
    detail's has no EEVEE reflection (a far lamp's glass is a pixel or two; its mirror cost a light loop)."""
    name = f"Cordoba lamp {key}" if detail == "near" else f"Cordoba lamp {key} far"
    mat = bpy.data.materials.get(name)
    if mat is None:
        mat = glass_material(name, ior, MEDIUM_COLOUR.get(key.split("|")[0], (1.0, 1.0, 1.0)),
                             eevee_reflection=detail == "near")
    return mat


def _solid(name, colour, metallic, roughness):
    mat = bpy.data.materials.get(name)
    if mat is None:
        mat, _ = shader_material(name, "ShaderNodeBsdfPrincipled",
                                 {"Base Color": (*colour, 1.0), "Metallic": metallic, "Roughness": roughness})
        mat.diffuse_color = (*colour, 1.0)
    return mat


_APPARATUS = {}


def _config(recipe):
    """The fixture-local configuration of a recipe's vessel: its ``fixture`` at its ``fill``, of its ``apparatus``
    file (a drawn vessel) or of the shipped apparatus."""
    path = recipe.get("apparatus") or APPARATUS
    if path not in _APPARATUS:
        _APPARATUS[path] = load_apparatus(path)
    return _APPARATUS[path].configuration(recipe["fixture"], recipe["fill"], 0.0)


def vessel_radius(recipe):
    """The widest outer radius (m) of the vessel of a vessel ``recipe``."""
    return _config(recipe).fixture.max_radius


def _parts(recipe, detail):
    kind = recipe["kind"]
    if kind == "vessel":
        return lamp_model.lamp_parts(_config(recipe), detail)
    if kind == "flame":
        return [lamp_model.flame_part(_config(recipe), detail, from_base=True)]
    if kind == "jar_suspension":
        return lamp_model.jar_suspension(_config(recipe), recipe["drop"], detail)
    if kind == "tray_suspension":
        return lamp_model.tray_suspension(recipe["tray_radius"], recipe["drop"], detail=detail)
    raise ValueError(f"unknown lamp model kind {kind!r}")


def _material(key, recipe, iors, detail):
    if key == "flame":
        # one material per light for both details: its radiance is the near flame's (building the far mesh
        # must not re-drive it with the coarser mesh's area, which changed every near flame too)
        flame = lamp_model.flame_part(_config(recipe), "near", from_base=True)
        return flame_material(bpy.data.lights[recipe["light"]], lamp_model.surface_area(flame.vertices, flame.faces))
    if key == "holder":
        return _solid("Cordoba wick holder", (0.55, 0.42, 0.25), 1.0, 0.4)
    if key == "wick":
        return _solid("Cordoba wick", (0.03, 0.025, 0.02), 0.0, 0.9)
    if key == "chain":
        return _solid("Cordoba bronze", (0.45, 0.28, 0.12), 1.0, 0.45)
    if key == "handle":
        # the handles are the vessel's glass seen from the air: its outer wall's material
        outer = next(i for i in _config(recipe).interfaces if (i.inside, i.outside) == ("glass", "air"))
        return _glass(lamp_model.interface_material(outer), lamp_model.relative_ior(outer), detail)
    return _glass(key, iors[key], detail)


def _mesh_recipe(recipe):
    """What a mesh depends on: a vessel's light only names its flame, which is its own object."""
    if recipe["kind"] == "vessel":
        return {key: value for key, value in recipe.items() if key != "light"}
    return recipe


def model_mesh(recipe, detail="near"):
    """The mesh of ``recipe`` at ``detail`` (built once, then reused by every lamp like it)."""
    recipe = _mesh_recipe(recipe)
    text = json.dumps(recipe, sort_keys=True)
    # Blender names hold 63 bytes: the recipe goes in a property, its hash in the name
    name = f"Cordoba {recipe['kind']} {detail} {hashlib.sha1(text.encode()).hexdigest()[:10]}"
    mesh = bpy.data.meshes.get(name)
    if mesh is not None and mesh.get(MODEL_KEY) == text:
        return mesh
    parts = _parts(recipe, detail)
    iors = {}
    if recipe["kind"] == "vessel":
        iors = {lamp_model.interface_material(i): lamp_model.relative_ior(i)
                for i in _config(recipe).interfaces}
    keys = list(dict.fromkeys(p.material for p in parts))
    verts, faces, slots = [], [], []
    for part in parts:
        base = len(verts)
        verts.extend(map(tuple, part.vertices.tolist()))
        faces.extend(tuple(base + i for i in face) for face in part.faces.tolist())
        slots.extend([keys.index(part.material)] * len(part.faces))
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(verts, [], faces)
    mesh.polygons.foreach_set("material_index", slots)
    mesh.polygons.foreach_set("use_smooth", [True] * len(faces))
    for key in keys:
        mesh.materials.append(_material(key, recipe, iors, detail))
    mesh.update()
    mesh[ROLE_KEY] = MODEL_ROLE
    mesh[MODEL_KEY] = text
    return mesh


def seen_not_lighting(obj):
    """Camera, glossy and transmission rays see ``obj``; diffuse and shadow rays pass through it."""
    obj.visible_camera = True
    obj.visible_glossy = True
    obj.visible_transmission = True
    obj.visible_diffuse = False
    obj.visible_volume_scatter = False
    obj.visible_shadow = False
    # EEVEE: shadow flag as above; its light probes (the diffuse-light volume, reflection spheres and
    # planes) must not capture the lamp either, or a baked probe would relight the hall with the flame
    obj.hide_probe_volume = obj.hide_probe_sphere = obj.hide_probe_plane = True


def _model_object(coll, parent, role, name, recipe, location, detail):
    obj = bpy.data.objects.new(name, model_mesh(recipe, detail))
    obj[ROLE_KEY] = role
    obj[MODEL_KEY] = json.dumps(recipe, sort_keys=True)
    obj.parent = parent
    obj.location = location
    seen_not_lighting(obj)
    coll.objects.link(obj)
    return obj


def add_model(coll, root, role, name, recipe, location, detail="near"):
    """A model object of ``recipe`` at ``location`` (hall frame), tagged with ``role`` and its recipe.

    A vessel whose recipe names its Caustic Cone ``light`` gets its flame as a child object
    (``name`` + " flame", same role) with its origin at the flame's base."""
    obj = _model_object(coll, root, role, name, recipe, location, detail)
    if recipe["kind"] == "vessel" and recipe.get("light"):
        flame = {key: value for key, value in recipe.items() if key != "kind"}
        flame["kind"] = "flame"
        base = lamp_model.flame_base_z(_config(recipe))
        _model_object(coll, obj, role, f"{name} flame", flame, (0.0, 0.0, base), detail)
    return obj


def recipe_of(obj):
    text = obj.get(MODEL_KEY)
    return json.loads(text) if text else None


def model_flames(scene):
    """{Caustic Cone Light datablock name: [its lamp models' flame objects in ``scene``]}."""
    found = {}
    for obj in scene.objects:
        recipe = recipe_of(obj)
        if recipe is not None and recipe.get("kind") == "flame":
            found.setdefault(recipe["light"], []).append(obj)
    return found


def lights_with_model_flame(scene):
    """Names of the Caustic Cone Light datablocks whose flame a vessel model in ``scene`` already draws
    (its flame material is driven by that light's power: Build Flicker draws no second flame for them)."""
    found = set()
    for obj in scene.objects:
        recipe = recipe_of(obj)
        if recipe is not None and recipe.get("kind") == "vessel" and recipe.get("light"):
            found.add(recipe["light"])
    return found
