"""Run in a fresh process by test_install.py: install the built zip into a temporary
user folder, enable it, render one small scene with the engine, disable/enable again.

Usage: python install_check.py ZIP OUT_DIR   (BLENDER_USER_RESOURCES must point at a temp dir)
Prints one line ``RESULT {json}`` at the end.
"""
import json
import os
import sys

import bpy  # noqa: E402  (BLENDER_USER_RESOURCES is read when bpy is imported)


def main(zip_path, out_dir):
    import addon_utils
    info = {}
    res = bpy.ops.extensions.package_install_files(filepath=zip_path, repo="user_default", enable_on_install=True)
    info["install"] = sorted(res)
    module = "bl_ext.user_default.sampling_lab"
    info["enabled"] = module in bpy.context.preferences.addons
    info["addon_warnings"] = {k: list(v) for k, v in addon_utils._extensions_warnings_get().items()} \
        if hasattr(addon_utils, "_extensions_warnings_get") else {}
    info["numba_cache_dir"] = os.environ.get("NUMBA_CACHE_DIR", "")
    info["numba_imported_at_enable"] = "numba" in sys.modules
    prefs = bpy.context.preferences.addons[module].preferences if info["enabled"] else None
    info["prefs"] = [prefs.background_compile, prefs.default_threads, prefs.cache_dir] if prefs else None
    site = os.path.join(os.environ["BLENDER_USER_RESOURCES"], "extensions", ".local")
    info["site_packages"] = sorted(d for _, dirs, _ in os.walk(site) for d in dirs
                                   if d in ("numba", "llvmlite", "OpenEXR"))

    bpy.ops.wm.read_homefile(use_empty=True)      # keeps the preferences (the enabled extension)
    scene = bpy.context.scene
    scene.render.engine = "SAMPLING_LAB"
    # A large white-ish diffuse plane under a constant sky, seen from above:
    # every pixel's expected radiance is albedo x sky (the plane sees the full sky hemisphere).
    me = bpy.data.meshes.new("Plane")
    s = 1000.0
    me.from_pydata([(-s, -s, 0), (s, -s, 0), (s, s, 0), (-s, s, 0)], [], [(0, 1, 2, 3)])
    ob = bpy.data.objects.new("Plane", me)
    scene.collection.objects.link(ob)
    mat = bpy.data.materials.new("Grey")
    if mat.node_tree is None:
        mat.use_nodes = True
    nt = mat.node_tree
    nt.nodes.clear()
    d = nt.nodes.new("ShaderNodeBsdfDiffuse")
    d.inputs["Color"].default_value = (0.5, 0.25, 0.75, 1)
    nt.links.new(d.outputs[0], nt.nodes.new("ShaderNodeOutputMaterial").inputs["Surface"])
    me.materials.append(mat)
    world = bpy.data.worlds.new("World")
    scene.world = world
    if world.node_tree is None:
        world.use_nodes = True
    bg = next(n for n in world.node_tree.nodes if n.type == "BACKGROUND")
    bg.inputs["Color"].default_value = (1.0, 1.0, 1.0, 1)
    bg.inputs["Strength"].default_value = 2.0
    cam = bpy.data.cameras.new("Camera")
    cob = bpy.data.objects.new("Camera", cam)
    cob.location = (0, 0, 2)
    scene.collection.objects.link(cob)
    scene.camera = cob
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 24, 16, 100
    settings = scene.sampling_lab
    settings.sampler, settings.randomize, settings.spp, settings.integrator = "random", "none", 16, "path"
    settings.exr_path = os.path.join(out_dir, "engine.exr")
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    scene.render.filepath = os.path.join(out_dir, "blender.exr")
    bpy.ops.render.render(write_still=True)
    info["expected"] = [0.5 * 2.0, 0.25 * 2.0, 0.75 * 2.0]

    # register / unregister / register again through Blender's add-on machinery
    def engine_selectable():
        scene.render.engine = "BLENDER_EEVEE"
        try:
            scene.render.engine = "SAMPLING_LAB"
            return True
        except TypeError:
            return False
    addon_utils.disable(module, default_set=True)
    info["engine_after_disable"] = engine_selectable()
    info["settings_after_disable"] = hasattr(bpy.types.Scene, "sampling_lab")
    addon_utils.enable(module, default_set=True)
    info["engine_after_enable"] = engine_selectable()
    info["settings_after_enable"] = hasattr(bpy.types.Scene, "sampling_lab")
    cache = info["numba_cache_dir"]
    info["cache_files"] = sum(len(f) for _, _, f in os.walk(cache)) if cache and os.path.isdir(cache) else 0
    print("RESULT " + json.dumps(info), flush=True)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
