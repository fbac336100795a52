"""The package's boundaries, read from the source: every import counts, those inside functions too.

- ``bpy`` (and Blender's other modules) is imported only under ``caustic_cones/blender/``;
- the modules import each other without a circle;
- no upward import: a layer imports only layers below it (or itself);
- the fit never imports the rig: nothing that turns photographs into a cone may know how the test lamps
  were made (their departures, their ranges, the rig's camera);
- the extension zip is closed: what it ships imports only what it ships, the standard library,
  and what Blender bundles (numpy, OpenImageIO); anything else only where an ImportError is caught.
"""
import ast
import sys
from pathlib import Path

import caustic_cones

PACKAGE = Path(caustic_cones.__file__).resolve().parent
ROOT = PACKAGE.parent
BLENDER_ONLY = {"bpy", "bmesh", "mathutils", "bpy_extras", "bl_math", "gpu", "gpu_extras", "blf", "aud", "idprop",
                "freestyle", "bl_ui", "bl_operators", "addon_utils"}
BLENDER_BUNDLES = BLENDER_ONLY | {"numpy", "OpenImageIO"}
# Shipped modules that need more than Blender bundles, only on a path the add-on guards: Build Flicker
# from a flame video (blender.flicker.build.load_flicker_model checks for OpenCV first and, without
# it, says in one line to analyse the video outside Blender; the analysis takes scipy's Welch PSD too).
# core.images (photographs and frames, refusing truncated JPEGs) is reached in the add-on only through
# flicker.video, behind the same guard.
GUARDED_ELSEWHERE = {"caustic_cones.flicker.video": {"cv2"}, "caustic_cones.flicker.analyze": {"cv2"},
                     "caustic_cones.flicker.spectrum": {"scipy"}, "caustic_cones.core.images": {"cv2"}}
# Layers, bottom up: a module imports only its own layer and those below.
LAYERS = {
    "core": 0, "data": 0,
    "lamp_profiles": 1, "scene": 1,
    "rig": 2, "fit": 2, "flicker": 2,
    "blender": 3, "caustic_cones": 3,      # the package's own __init__: the extension's register()
    "evaluate": 4, "cli": 4, "__main__": 4,
}


# Layers inside blender/, bottom up: a module imports only its own folder and the folders of lower layers
# (not a sibling of its own layer), so the folders import each other without a circle. The shared helpers
# (tags, materials, headless, registration, the Night View switch); the light; what is made of lights: the lamps, and the
# floor renders (measure, below the hall, whose lux map renders its plane through them); what is made of
# lamps: Build Flicker and the hall; what gathers or drives all of it: the add-on's one menu of every
# operator, the CLI verbs and the benchmarks.
BLENDER_LAYERS = {
    "tags": 0, "materials": 0, "headless": 0, "night_view": 0, "registration": 0,
    "light": 1,
    "lamps": 2, "measure": 2,
    "flicker": 3, "hall": 3,
    "menus": 4, "verbs": 4, "bench": 4,
}


def module_name(path):
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def modules():
    """{module name: (path, is package)} of every module of the package."""
    return {module_name(path): (path, path.name == "__init__.py") for path in sorted(PACKAGE.rglob("*.py"))}


def _guarded(node, parents):
    """True when the import sits in a ``try`` whose handlers catch ImportError."""
    child = node
    for parent in parents:
        if isinstance(parent, ast.Try) and child in parent.body:
            for handler in parent.handlers:
                names = handler.type.elts if isinstance(handler.type, ast.Tuple) else [handler.type]
                if any(isinstance(n, ast.Name) and n.id in ("ImportError", "ModuleNotFoundError") for n in names):
                    return True
        child = parent
    return False


def imports(name, path, is_package, known):
    """[(line, imported module, third party?, guarded?)] of one module, function-level imports included.

    ``from X import a``: the module X.a when that is a module of the package, else X."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    parents = {}
    for node in ast.walk(tree):
        for child in ast.iter_child_nodes(node):
            parents[child] = node
    found = []
    for node in ast.walk(tree):
        chain, up = [], parents.get(node)
        while up is not None:
            chain.append(up)
            up = parents.get(up)
        if isinstance(node, ast.Import):
            for alias in node.names:
                found.append((node.lineno, alias.name, _guarded(node, chain)))
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".") if is_package else name.split(".")[:-1]
                base = base[:len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                found.append((node.lineno, sub if sub in known else target, _guarded(node, chain)))
    return found


def graph():
    known = modules()
    return known, {name: imports(name, path, is_package, known) for name, (path, is_package) in known.items()}


def layer(name):
    parts = name.split(".")
    return LAYERS[parts[1] if len(parts) > 1 else parts[0]]


def test_bpy_is_imported_only_under_blender():
    _, edges = graph()
    outside = [f"{name}:{line} imports {target}" for name, found in edges.items() for line, target, _ in found
               if target.split(".")[0] in BLENDER_ONLY and not name.startswith("caustic_cones.blender.")]
    assert outside == []
    inside = [name for name, found in edges.items() if any(t.split(".")[0] == "bpy" for _, t, _ in found)]
    # the scan sees the adapter's imports, those inside functions too (lights imports bpy only there)
    assert {"caustic_cones.blender.light.properties", "caustic_cones.blender.light.lights"} <= set(inside)


def test_the_modules_import_each_other_without_a_circle():
    known, edges = graph()
    internal = {name: sorted({t for _, t, _ in found if t in known and t != name}) for name, found in edges.items()}
    index, low, stack, on_stack, circles = {}, {}, [], set(), []

    def visit(node):                      # Tarjan's strongly connected components
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for target in internal[node]:
            if target not in index:
                visit(target)
                low[node] = min(low[node], low[target])
            elif target in on_stack:
                low[node] = min(low[node], index[target])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                circles.append(sorted(component))

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10000))
    for name in internal:
        if name not in index:
            visit(name)
    assert circles == []


def test_no_module_imports_a_layer_above_its_own():
    known, edges = graph()
    assert set(name.split(".")[1] for name in known if "." in name) <= set(LAYERS), "a new package needs a layer"
    upward = [f"{name}:{line} imports {target}" for name, found in edges.items() for line, target, _ in found
              if target in known and layer(target) > layer(name)]
    assert upward == []


def test_the_fit_never_imports_the_rig():
    _, edges = graph()
    found = [f"{name}:{line} imports {target}" for name, targets in edges.items() for line, target, _ in targets
             if name.startswith("caustic_cones.fit") and target.startswith("caustic_cones.rig")]
    assert found == []
    # the scan sees the fit's own imports: a module of the fit's and its import of the layer below
    assert any(t.startswith("caustic_cones.lamp_profiles") for _, t, _ in edges["caustic_cones.fit.transport"])


def _shipped(known):
    """The modules the extension zip holds, by the manifest's own exclusion patterns and Blender's matcher."""
    from tests.extension_tool import manifest_exclusions

    excluded = manifest_exclusions()
    shipped = {}
    for name, (path, is_package) in known.items():
        relative = path.relative_to(PACKAGE).as_posix()
        parents = [p.as_posix() + "/" for p in Path(relative).parents if p.as_posix() != "."]
        if not any(excluded.test_path(p) for p in parents + [relative]):
            shipped[name] = path
    return shipped


def test_the_extension_zip_imports_only_what_it_ships_and_what_blender_bundles():
    known, edges = graph()
    shipped = _shipped(known)
    assert "caustic_cones.lamp_profiles.predict" in shipped and "caustic_cones.blender.lamps.place" in shipped
    assert not any(name.startswith(("caustic_cones.rig", "caustic_cones.fit", "caustic_cones.evaluate",
                                    "caustic_cones.blender.bench", "caustic_cones.blender.verbs")) for name in shipped)
    stdlib = sys.stdlib_module_names
    missing = []
    for name in shipped:
        for line, target, guarded in edges[name]:
            top = target.split(".")[0]
            if target in known:
                if target not in shipped:
                    missing.append(f"{name}:{line} imports {target}, which the zip leaves out")
            elif top not in stdlib | BLENDER_BUNDLES | GUARDED_ELSEWHERE.get(name, set()) and not guarded:
                missing.append(f"{name}:{line} imports {target}, which Blender does not bundle")
    assert missing == []


def _blender_folder(name):
    """The folder (or top-level module) under caustic_cones/blender/ that module ``name`` is in, else None."""
    parts = name.split(".")
    return parts[2] if len(parts) > 2 and parts[1] == "blender" else None


def test_inside_blender_a_folder_imports_only_lower_layers():
    known, edges = graph()
    folders = {_blender_folder(name) for name in known} - {None}
    assert folders <= set(BLENDER_LAYERS), "a new part of blender/ needs a layer"
    against = [f"{name}:{line} imports {target}" for name, found in edges.items() for line, target, _ in found
               if target in known and None not in (_blender_folder(name), _blender_folder(target))
               and _blender_folder(target) != _blender_folder(name)
               and BLENDER_LAYERS[_blender_folder(target)] >= BLENDER_LAYERS[_blender_folder(name)]]
    assert against == []
