"""The lux map and the comparison inside Blender: images, a switchable floor overlay, per-bay numbers, the operator.

* **Images.** The false-colour lux map (isolux bands, ``scene.lux``) and the difference map
  (diverging, ``scene.compare``) become images "Cordoba Lux A", "Cordoba Lux B" and
  "Cordoba Lux Difference", shown in every open Image editor.
* **Overlay.** A plane over the section, just above the reading plane, textured with the
  shown image (emission, so it reads the same in Solid/Texture and Material Preview). It is
  for the viewport only: ``hide_render`` and no ray visibility, so no final render sees it;
  *Show Lux Overlay* switches it off and on (``Scene.caustic_cones_lux.show_overlay``).
* **Numbers.** The per-bay figures (mean ± u and the share >= 10 lx, with B − A after a
  comparison) fill ``Scene.caustic_cones_lux.bays``, listed in the Córdoba panel's *Reading
  Light* box by a UIList.
* **Compare Set-ups** places set-up B, then set-up A, renders each lux map (one-spot EEVEE
  bundles, no glass models: only Cycles renders it), writes the comparison's files into the
  output folder at once (``scene.compare``), shows it, and places set-up A again with full
  EEVEE bundles and glass models: afterwards the scene holds set-up A, as the panel shows it.
"""
import os

import bpy
from bpy.app.translations import pgettext_iface as iface_
import numpy as np
from bpy.props import BoolProperty, CollectionProperty, EnumProperty, FloatProperty, IntProperty, PointerProperty, \
    StringProperty

from ...core.atomic import check_outputs, check_replaceable
from ...core.errors import InputError
from ..tags import PLAN_KEY, ROLE_KEY, hall_root

OVERLAY_ROLE = "lux_overlay"
OVERLAY_NAME = "Cordoba Lux Overlay"
IMAGE_NAMES = {"a": "Cordoba Lux A", "b": "Cordoba Lux B", "difference": "Cordoba Lux Difference"}
FIXTURE_ITEMS = [("round", "Round", "round globe"), ("cone", "Cone", "truncated cone"),
                 ("flat", "Flat", "flat-bottomed jar")]


def chosen_path(path, what):
    """``path`` (an operator's or a setting's; ``//`` = beside the saved .blend) as an absolute path, or
    InputError if it names no folder the user chose: empty, or relative (Blender resolves a relative path, and
    ``//`` in an unsaved file, against the process's working folder, which the user never picked)."""
    if not path.strip():
        raise InputError(f"{what}: no path given; choose where to write")
    if path.startswith("//") and not bpy.data.filepath:
        raise InputError(f"{what} {path!r} is beside the .blend file, which is not saved yet: "
                         "save the file first or choose an absolute path")
    resolved = bpy.path.abspath(path)
    if not os.path.isabs(resolved):
        raise InputError(f"{what} {path!r} is a relative path: choose an absolute path "
                         "(or // for beside the saved .blend file)")
    return resolved


def image_from_rgb(name, rgb):
    """A Blender image holding ``rgb`` (H, W, 3) uint8, row 0 at the top (replaced if it exists)."""
    height, width = rgb.shape[:2]
    image = bpy.data.images.get(name)
    if image is not None and tuple(image.size) != (width, height):
        bpy.data.images.remove(image)
        image = None
    if image is None:
        image = bpy.data.images.new(name, width, height, alpha=True)
    rgba = np.concatenate([rgb.astype(np.float32) / 255.0, np.ones((height, width, 1), np.float32)], axis=2)
    image.pixels.foreach_set(np.ascontiguousarray(rgba[::-1]).ravel())     # Blender's rows go bottom-up
    image.update()
    image.pack()                      # the .blend keeps it; no file to lose
    return image


def show_in_image_editors(context, image):
    screen = getattr(context, "screen", None)
    for area in (screen.areas if screen is not None else ()):
        if area.type == "IMAGE_EDITOR":
            area.spaces.active.image = image


def _overlay_material(image):
    name = "Cordoba Lux Overlay"
    material = bpy.data.materials.get(name) or bpy.data.materials.new(name)
    if not material.node_tree:            # Blender < 5 makes the tree on request; 5.0 always has one
        material.use_nodes = True
    tree = material.node_tree
    tree.nodes.clear()
    texture = tree.nodes.new("ShaderNodeTexImage")
    texture.image = image
    texture.interpolation = "Closest"
    emission = tree.nodes.new("ShaderNodeEmission")
    output = tree.nodes.new("ShaderNodeOutputMaterial")
    tree.links.new(texture.outputs["Color"], emission.inputs["Color"])
    tree.links.new(emission.outputs["Emission"], output.inputs["Surface"])
    tree.nodes.active = texture                # Solid view's Texture colour shows the active image node
    return material


def overlay_object(scene):
    return next((obj for obj in scene.objects if obj.get(ROLE_KEY) == OVERLAY_ROLE), None)


def set_overlay(scene, image, extent, plane_height):
    """The viewport-only plane over ``extent`` (hall-local x0, x1, y0, y1) showing ``image``; returns it."""
    old = overlay_object(scene)
    if old is not None:
        mesh = old.data
        bpy.data.objects.remove(old, do_unlink=True)
        if mesh.users == 0:
            bpy.data.meshes.remove(mesh)
    x0, x1, y0, y1 = extent
    z = plane_height + 0.02
    mesh = bpy.data.meshes.new(OVERLAY_NAME)
    mesh.from_pydata([(x0, y0, z), (x1, y0, z), (x1, y1, z), (x0, y1, z)], [], [(0, 1, 2, 3)])
    uv = mesh.uv_layers.new(name="UVMap")
    for loop, coords in zip(uv.data, ((0, 0), (1, 0), (1, 1), (0, 1))):
        loop.uv = coords
    mesh.materials.append(_overlay_material(image))
    obj = bpy.data.objects.new(OVERLAY_NAME, mesh)
    obj[ROLE_KEY] = OVERLAY_ROLE
    obj.hide_render = True                      # never in a final render
    for flag in ("visible_camera", "visible_diffuse", "visible_glossy", "visible_transmission",
                 "visible_volume_scatter", "visible_shadow"):
        setattr(obj, flag, False)
    obj.hide_select = True
    root = hall_root(scene)
    if root is not None:
        obj.parent = root
    scene.collection.objects.link(obj)
    obj.hide_viewport = not scene.caustic_cones_lux.show_overlay
    return obj


def _overlay_switched(self, context):
    scene = self.id_data
    obj = overlay_object(scene)
    if obj is not None:
        obj.hide_viewport = not self.show_overlay


def fill_bays(settings, table, compared):
    """The per-bay rows of the panel from ``scene.compare.rows`` (or a single map's rows)."""
    settings.bays.clear()
    for row in table:
        item = settings.bays.add()
        item.name = "floor" if row["region"] == "floor" else f"{row['region']}"
        item.a_mean, item.a_u = row["a_mean_value"], row["a_mean_u"]
        item.a_readable = 100.0 * row["a_share10_value"]
        if compared:
            item.b_mean, item.b_u = row["b_mean_value"], row["b_mean_u"]
            item.b_readable = 100.0 * row["b_share10_value"]
            item.difference = row["difference_mean_value"]
            item.difference_low, item.difference_high = row["difference_mean_low"], row["difference_mean_high"]
    settings.compared = compared


def show_lux(context, results, table, compared, difference=None):
    """Images, overlay and panel rows for a lux map (results = [A]) or a comparison ([A, B] and the difference)."""
    from ...scene.compare import difference_colour
    from ...scene.lux import false_colour

    scene = context.scene
    settings = scene.caustic_cones_lux
    pictures = {"a": false_colour(results[0]["smoothed"])}
    if compared:
        pictures["b"] = false_colour(results[1]["smoothed"])
        pictures["difference"] = difference_colour(difference, scale=1)
    images = {key: image_from_rgb(IMAGE_NAMES[key], rgb) for key, rgb in pictures.items()}
    shown = "difference" if compared else "a"
    show_in_image_editors(context, images[shown])
    # the overlay shows the map without its legend strip
    width = results[0]["lux"].shape[1]
    overlay_image = image_from_rgb(IMAGE_NAMES[shown] + " (overlay)", pictures[shown][:, :width])
    set_overlay(scene, overlay_image, results[0]["extent"], results[0]["plane_height"])
    fill_bays(settings, table, compared)
    return images


# ---- settings --------------------------------------------------------------------------------------------------

class CordobaBayFigures(bpy.types.PropertyGroup):
    """One bay's (or the whole floor's) figures of the last lux map or comparison."""

    a_mean: FloatProperty(name="A Mean (lx)", description="Set-up A's mean illuminance over this bay's plane, in lux")
    a_u: FloatProperty(name="A u (lx)", description="Standard uncertainty of A's mean (flame flux, fitted light "
                                                    "pattern, render noise), in lux")
    a_readable: FloatProperty(name="A >= 10 lx (%)", description="Share of this bay's plane at 10 lx or more under "
                                                                "set-up A (the project's reading threshold)")
    b_mean: FloatProperty(name="B Mean (lx)", description="Set-up B's mean illuminance over this bay's plane, in lux")
    b_u: FloatProperty(name="B u (lx)", description="Standard uncertainty of B's mean (flame flux, fitted light "
                                                    "pattern, render noise), in lux")
    b_readable: FloatProperty(name="B >= 10 lx (%)", description="Share of this bay's plane at 10 lx or more under "
                                                                "set-up B (the project's reading threshold)")
    difference: FloatProperty(name="B - A (lx)", description="B's mean illuminance minus A's over this bay, in lux")
    difference_low: FloatProperty(name="B - A low (lx)", description="Lower end of the 95 % interval of B - A, in lux")
    difference_high: FloatProperty(name="B - A high (lx)", description="Upper end of the 95 % interval of B - A, in lux")


def _lamp_group_properties(prefix, group, side, label, fixture, fill, lamps):
    """The fields one kind of lamp (``group``: jar or poly) has in set-up ``side``."""
    return {
        f"{prefix}_{group}_fixture": EnumProperty(name=f"{label} Fixture", items=FIXTURE_ITEMS, default=fixture,
                                                  description=f"The study's vessel whose light pattern set-up "
                                                              f"{side}'s {lamps} use"),
        f"{prefix}_{group}_fill": FloatProperty(name=f"{label} Fill", default=fill, min=0.0, max=1.0,
                                                subtype="FACTOR",
                                                description=f"Water fill of the {lamps}: 0 empty, 0.5 half, 0.9 "
                                                            "full (the photographed levels); others are "
                                                            "interpolated"),
        f"{prefix}_{group}_lumens": FloatProperty(name=f"{label} Flame (lm)", default=10.0, min=0.1, max=1000.0,
                                                  description=f"Luminous flux of each flame of the {lamps}, 0.1 "
                                                              "to 1000 lm (a small oil flame: about 5 to 13 lm)"),
    }


def _setup_properties(prefix, fill):
    # spacing and heights have soft limits only: the set-up refuses a value past them with an error (a hard limit
    # would clamp it without a word)
    side = prefix.upper()
    return {
        f"{prefix}_jar": BoolProperty(name="Jar Lamps", default=True,
                                      description=f"Set-up {side} hangs jar lamps in the lateral bays"),
        **_lamp_group_properties(prefix, "jar", side, "Jar", "round", fill, "jar lamps"),
        f"{prefix}_jar_spacing": FloatProperty(name="Jar Spacing", default=3.1, soft_min=0.5, soft_max=50.0,
                                               unit="LENGTH",
                                               description="Distance between neighbouring jar lamps of the grid "
                                                           "(0.5 to 50 m)"),
        f"{prefix}_jar_height": FloatProperty(name="Jar Height", default=3.0, soft_min=2.0, soft_max=4.0, unit="LENGTH",
                                              description="Height of the jar lamps above the floor (2 to 4 m)"),
        f"{prefix}_poly": BoolProperty(name="Polycandela", default=True,
                                       description=f"Set-up {side} hangs polycandela along the axial nave"),
        **_lamp_group_properties(prefix, "poly", side, "Cup", "cone", fill, "polycandelon cups"),
        f"{prefix}_poly_height": FloatProperty(name="Tray Height", default=3.5, soft_min=2.0, soft_max=6.0, unit="LENGTH",
                                               description="Height of the polycandela trays above the floor "
                                                           "(2 to 6 m)"),
    }


SETUP_KEYS = ("jar", "jar_fixture", "jar_fill", "jar_lumens", "jar_spacing", "jar_height",
              "poly", "poly_fixture", "poly_fill", "poly_lumens", "poly_height")


class CordobaLuxSettings(bpy.types.PropertyGroup):
    """``Scene.caustic_cones_lux``: the two set-ups to compare, the lux-map settings, the last figures."""

    __annotations__ = {
        **_setup_properties("a", 0.5), **_setup_properties("b", 0.0),
        "label_a": StringProperty(name="Label A", default="water (fill 0.5)",
                                  description="Set-up A's name in the figures and tables"),
        "label_b": StringProperty(name="Label B", default="no water",
                                  description="Set-up B's name in the figures and tables"),
        "plane_height": FloatProperty(name="Plane Height", default=0.8, min=0.01, max=4.0, unit="LENGTH",
                                      description="0.45 m seated reading, 0.8 m standing"),
        "samples": IntProperty(name="Samples", default=16, min=2, max=100000,
                               description="Cycles samples per pixel, split over two renders (their difference "
                                           "estimates the noise)"),
        "pixel_size": FloatProperty(name="Pixel Size", default=0.25, min=0.01, max=5.0, unit="LENGTH",
                                    description="Side of one lux-map pixel on the plane (0.01 to 5 m; smaller is finer and slower)"),
        "out": StringProperty(name="Output Folder", default="//compare", subtype="DIR_PATH",
                              options={"PATH_SUPPORTS_BLEND_RELATIVE"},
                              description="the comparison's EXR, PNG, CSV and Markdown files (replaced at once)"),
        "show_overlay": BoolProperty(name="Show Lux Overlay", default=True, update=_overlay_switched,
                                     description="the false-colour map on the floor in the viewport (never "
                                                 "rendered)"),
        "compared": BoolProperty(name="Compared", default=False, options={"HIDDEN"},
                                 description="The figures below come from a comparison of two set-ups"),
        "bays": CollectionProperty(type=CordobaBayFigures, description="Per-bay figures of the last lux map or "
                                                                        "comparison"),
        "bay_index": IntProperty(name="Bay", default=0, description="The bay selected in the list"),
    }

    def setup(self, prefix):
        """The ``scene.setup.LampSetup`` of side ``prefix`` ('a' or 'b')."""
        from ...scene.setup import LampSetup

        return LampSetup(**{key: getattr(self, f"{prefix}_{key}") for key in SETUP_KEYS})


# ---- operator, list, panel ------------------------------------------------------------------------------------

class CAUSTIC_CONES_OT_compare_setups(bpy.types.Operator):
    """Compare two lamp set-ups of this hall: both lux maps, their difference and per-bay figures with
    uncertainties, written to the output folder; the scene keeps set-up A"""

    bl_idname = "caustic_cones.compare_setups"
    bl_label = "Compare Set-ups"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        if context.scene is None or not context.scene.get(PLAN_KEY):
            cls.poll_message_set("Build the Córdoba prayer hall first")
            return False
        return True

    def execute(self, context):
        from ...scene.compare import write_comparison
        from .compare import compare_scene, place_setup

        scene = context.scene
        settings = scene.caustic_cones_lux
        try:
            setups = (settings.setup("a"), settings.setup("b"))
        except ValueError as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        try:
            folder = chosen_path(settings.out, "output folder")
        except InputError as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        if os.path.isfile(folder.rstrip(os.sep)):
            self.report({"ERROR"}, f"output folder {settings.out!r} is not a folder")
            return {"CANCELLED"}
        try:    # refused now, not after the renders: the open .blend inside it, files the tool did not write
            check_outputs({"output folder": folder.rstrip(os.sep)}, {"the open file": bpy.data.filepath or None})
            check_replaceable(folder.rstrip(os.sep))
        except InputError as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        wm = context.window_manager
        wm.progress_begin(0, 1)
        try:
            result_a, result_b, comparison, placed = compare_scene(
                scene, setups, plane_height=settings.plane_height, samples=settings.samples,
                pixel_size=settings.pixel_size, bounces=4)
            run = {"plane_height": settings.plane_height, "pixel_size": settings.pixel_size,
                   "samples": result_a["samples"], "bounces": 4, "smooth_m": result_a["smooth_m"], "placed": placed}
            _, table = write_comparison(folder.rstrip(os.sep), result_a, result_b, comparison, setups,
                                        (settings.label_a, settings.label_b), run)
            place_setup(scene, setups[0], lean=False)       # the scene keeps set-up A, in full detail
        except (InputError, ValueError, OSError) as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        finally:
            wm.progress_end()
        show_lux(context, [result_a, result_b], table, True, comparison["difference_smoothed"])
        floor = table[-1]
        self.report({"INFO"}, f"floor mean {floor['a_mean_value']:.2f} -> {floor['b_mean_value']:.2f} lx, "
                              f">= 10 lx {100 * floor['a_share10_value']:.1f} -> {100 * floor['b_share10_value']:.1f} %"
                              f" ({folder})")
        return {"FINISHED"}


class CAUSTIC_CONES_UL_cordoba_bays(bpy.types.UIList):
    """Per-bay figures: mean ± u (lx) and the share >= 10 lx; after a comparison B and B − A too."""

    def draw_item(self, context, layout, data, item, icon, active_data, active_propname, index=0):
        row = layout.row(align=True)
        row.label(text=item.name)
        row.label(text=iface_("{:.2f}±{:.2f}").format(item.a_mean, item.a_u), translate=False)
        if data.compared:
            row.label(text=iface_("{:.2f}±{:.2f}").format(item.b_mean, item.b_u), translate=False)
            row.label(text=iface_("{:+.2f} ({:+.2f}..{:+.2f})").format(item.difference, item.difference_low,
                                                                     item.difference_high), translate=False)
            row.label(text=iface_("{:.0f}→{:.0f} %").format(item.a_readable, item.b_readable), translate=False)
        else:
            row.label(text=iface_("{:.0f} % ≥10 lx").format(item.a_readable), translate=False)


class VIEW3D_PT_caustic_cones_cordoba_lux(bpy.types.Panel):
    bl_label = "Reading Light"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Caustic Cones"
    bl_parent_id = "VIEW3D_PT_caustic_cones_cordoba"

    @classmethod
    def poll(cls, context):
        return context.scene is not None and bool(context.scene.get(PLAN_KEY))

    def draw(self, context):
        layout = self.layout
        settings = context.scene.caustic_cones_lux
        grid = layout.grid_flow(columns=2, even_columns=True, align=True)
        for prefix in ("a", "b"):
            column = grid.column(align=True)
            column.prop(settings, f"label_{prefix}", text="")
            for key in SETUP_KEYS:
                column.prop(settings, f"{prefix}_{key}")
        column = layout.column(align=True)
        column.prop(settings, "plane_height")
        column.prop(settings, "samples")
        column.prop(settings, "pixel_size")
        column.prop(settings, "out")
        layout.operator("caustic_cones.compare_setups", icon="SPLIT_HORIZONTAL")
        layout.prop(settings, "show_overlay")
        if len(settings.bays):
            box = layout.box()
            box.label(text="bay, A mean ± u lx" + (", B, B − A (95 %), ≥ 10 lx" if settings.compared
                                                   else ", ≥ 10 lx"))
            box.template_list("CAUSTIC_CONES_UL_cordoba_bays", "", settings, "bays", settings, "bay_index", rows=6)


classes = (CordobaBayFigures, CordobaLuxSettings, CAUSTIC_CONES_OT_compare_setups, CAUSTIC_CONES_UL_cordoba_bays,
           VIEW3D_PT_caustic_cones_cordoba_lux)

_register_classes, _unregister_classes = bpy.utils.register_classes_factory(classes)


def register():
    _register_classes()
    bpy.types.Scene.caustic_cones_lux = PointerProperty(
        type=CordobaLuxSettings, description="Caustic Cones: the lux map and the comparison of two lamp set-ups")


def unregister():
    del bpy.types.Scene.caustic_cones_lux
    _unregister_classes()
