"""bpy helpers that build small scenes in code (used by tests and scripts/make_sample_scenes.py)."""
from __future__ import annotations

import math

import bpy


def enable_nodes(idblock):
    """Node trees are always on from Blender 5.0 (``use_nodes`` is deprecated there)."""
    if idblock.node_tree is None:
        idblock.use_nodes = True


def new_material(name, kind="diffuse", color=(0.8, 0.8, 0.8), **params):
    """A node material: kind in diffuse, glossy, glass, emission, principled."""
    mat = bpy.data.materials.new(name)
    enable_nodes(mat)
    nt = mat.node_tree
    nt.nodes.clear()
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    node_type = {"diffuse": "ShaderNodeBsdfDiffuse", "glossy": "ShaderNodeBsdfGlossy",
                 "glass": "ShaderNodeBsdfGlass", "emission": "ShaderNodeEmission",
                 "principled": "ShaderNodeBsdfPrincipled"}[kind]
    node = nt.nodes.new(node_type)
    sock = "Base Color" if kind == "principled" else "Color"
    node.inputs[sock].default_value = (*color, 1.0)
    if kind in ("glossy", "glass"):
        node.distribution = "GGX"
    for key, value in params.items():
        if key == "distribution":
            node.distribution = value
        else:
            node.inputs[key].default_value = value
    nt.links.new(node.outputs[0], out.inputs["Surface"])
    return mat


def add_mesh_object(name, verts, faces, material=None, location=(0, 0, 0), smooth=False):
    me = bpy.data.meshes.new(name)
    me.from_pydata([tuple(v) for v in verts], [], [tuple(f) for f in faces])
    me.update()
    if smooth:
        me.shade_smooth()
    ob = bpy.data.objects.new(name, me)
    ob.location = location
    bpy.context.scene.collection.objects.link(ob)
    if material is not None:
        me.materials.append(material)
    return ob


def add_quad(name, corners, material=None):
    return add_mesh_object(name, corners, [(0, 1, 2, 3)], material)


def add_box(name, lo, hi, material=None, inward=False):
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    v = [(x0, y0, z0), (x1, y0, z0), (x1, y1, z0), (x0, y1, z0), (x0, y0, z1), (x1, y0, z1), (x1, y1, z1),
         (x0, y1, z1)]
    f = [(0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)]
    if inward:
        f = [tuple(reversed(q)) for q in f]
    return add_mesh_object(name, v, f, material)


def add_camera(name="Camera", location=(0, -5, 1), rotation=(math.pi / 2, 0, 0), lens=50.0, **kw):
    cam = bpy.data.cameras.new(name)
    cam.lens = lens
    for key, value in kw.items():
        setattr(cam, key, value)
    ob = bpy.data.objects.new(name, cam)
    ob.location = location
    ob.rotation_euler = rotation
    bpy.context.scene.collection.objects.link(ob)
    bpy.context.scene.camera = ob
    return ob


def animate_linear(ob, path, keys):
    """Keyframe ``ob.<path>`` at {frame: value} with linear interpolation (motion at
    constant velocity between the keys, constant outside them)."""
    for frame, value in sorted(keys.items()):
        setattr(ob, path, value)
        ob.keyframe_insert(path, frame=frame)
    for fc in _fcurves(ob.animation_data.action):
        if fc.data_path == path:
            for kp in fc.keyframe_points:
                kp.interpolation = "LINEAR"
            fc.update()
    return ob


def _fcurves(action):
    """The F-curves of ``action``: Blender 4.4+ keeps them in the channel bags of its layered
    action's strips (5.0 has no ``Action.fcurves``), older versions in ``action.fcurves``."""
    legacy = getattr(action, "fcurves", None)
    if legacy is not None and len(legacy):
        return list(legacy)
    return [fc for layer in getattr(action, "layers", ()) for strip in layer.strips
            for bag in getattr(strip, "channelbags", ()) for fc in bag.fcurves]


def add_light(name, kind, energy, location, rotation=(0, 0, 0), **kw):
    ld = bpy.data.lights.new(name, kind)
    ld.energy = energy
    for key, value in kw.items():
        setattr(ld, key, value)
    ob = bpy.data.objects.new(name, ld)
    ob.location = location
    ob.rotation_euler = rotation
    bpy.context.scene.collection.objects.link(ob)
    return ob


def set_world(color, strength=1.0):
    scene = bpy.context.scene
    world = scene.world or bpy.data.worlds.new("World")
    scene.world = world
    enable_nodes(world)
    nt = world.node_tree
    bg = next((n for n in nt.nodes if n.type == "BACKGROUND"), None)
    if bg is None:
        nt.nodes.clear()
        bg = nt.nodes.new("ShaderNodeBackground")
        out = nt.nodes.new("ShaderNodeOutputWorld")
        nt.links.new(bg.outputs[0], out.inputs["Surface"])
    bg.inputs["Color"].default_value = (*color, 1.0)
    bg.inputs["Strength"].default_value = strength
    return world


def set_resolution(width, height, percentage=100):
    r = bpy.context.scene.render
    r.resolution_x, r.resolution_y, r.resolution_percentage = width, height, percentage


def set_uvs(ob, uvs):
    """Give ``ob``'s mesh a UV map "UVMap" with ``uvs`` (one (u, v) per face corner, in
    loop order; the active and render-active map)."""
    me = ob.data
    layer = me.uv_layers.new(name="UVMap")
    flat = [c for uv in uvs for c in uv]
    layer.data.foreach_set("uv", flat)
    me.uv_layers.active = layer
    layer.active_render = True
    return layer


def new_image(name, pixels, colorspace="sRGB", float_buffer=False, pack=True):
    """A generated image of ``pixels`` (H, W, 4) floats, row 0 at the bottom (Blender's
    order), in ``colorspace``; ``pack``: packed into the .blend (as PNG, or EXR for float)."""
    import numpy as np
    px = np.asarray(pixels, dtype=np.float32)
    h, w = px.shape[:2]
    img = bpy.data.images.new(name, w, h, alpha=True, float_buffer=float_buffer)
    img.colorspace_settings.name = colorspace
    img.pixels.foreach_set(px.reshape(-1))
    if pack:
        img.pack()
    return img


def texture_material(name, kind, texture, socket=None, interpolation="Linear", extension="REPEAT", uv_link=True,
                     **params):
    """A material of ``kind`` (new_material) whose input ``socket`` (default: its colour)
    is driven by ``texture``: a bpy image (an Image Texture node) or a dict
    {"color1", "color2", "scale"} (a Checker Texture node); ``uv_link``: its Vector from a
    Texture Coordinate node's UV output (else unlinked)."""
    mat = new_material(name, kind, **params)
    nt = mat.node_tree
    bsdf = next(n for n in nt.nodes if n.type != "OUTPUT_MATERIAL")
    socket = socket or ("Base Color" if kind == "principled" else "Color")
    if isinstance(texture, dict):
        node = nt.nodes.new("ShaderNodeTexChecker")
        node.inputs["Color1"].default_value = (*texture["color1"], 1.0)
        node.inputs["Color2"].default_value = (*texture["color2"], 1.0)
        node.inputs["Scale"].default_value = texture["scale"]
    else:
        node = nt.nodes.new("ShaderNodeTexImage")
        node.image = texture
        node.interpolation = interpolation
        node.extension = extension
    if uv_link:
        coords = nt.nodes.new("ShaderNodeTexCoord")
        nt.links.new(coords.outputs["UV"], node.inputs["Vector"])
    nt.links.new(node.outputs["Color"], bsdf.inputs[socket])
    return mat
