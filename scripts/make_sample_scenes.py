"""Build the sample .blend files and export their scene files (bpy, reproducible).

Usage (with the oldest supported Blender, so that every supported version opens the files)::

    python scripts/bpy_venvs.py 4.2.0          # once: a clean venv with bpy 4.2.0 (prints its python)
    ~/.cache/sampling-lab/bpy-venvs/bpy-4.2.0-py3.11/bin/python scripts/make_sample_scenes.py
    blender-4.2 -b --factory-startup --python scripts/make_sample_scenes.py

Files saved by Blender 5.0 use a new header and compression that Blender 4.2
cannot read ("not a blend file"), and 4.5 warns of data loss; files saved by
4.2.0 open in every later version.  Another version refuses unless
``--any-version`` is given (for experiments: such files are not for committing).

Writes ``sample_scenes/<name>.blend`` and ``sample_scenes/<name>.json/.npz``
(the exported scene the CLI reads: ``python -m tracer render sample_scenes/outdoor.json``)
for: ``cornell`` (the measured Cornell box, mesh light), ``outdoor`` (sun, point
and area lights, coloured world), ``glossy`` (glossy, metal and glass with depth
of field), ``extremes`` (very large and very small objects, grazing light),
``motion`` (the outdoor scene with moving objects and camera, motion blur on) and ``textured``
(checker and image textures on colour and roughness, packed images).
The builders are also used by tests/blender/test_cycles.py.
"""
from __future__ import annotations

import math
import pathlib
import sys

import bpy
import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
import scene_builders as sb  # noqa: E402


def reset():
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    for name in ("Cube", "Light", "Camera"):
        ob = bpy.data.objects.get(name)
        if ob is not None:
            bpy.data.objects.remove(ob)
    return scene


def _settings(scene, **kw):
    scene.render.engine = "SAMPLING_LAB"
    s = scene.sampling_lab
    for key, value in kw.items():
        setattr(s, key, value)


def build_cornell(resolution=256):
    """The measured Cornell box (tracer.scene.scenes.cornell_box geometry), metres, Z up, mesh light."""
    from sampling_lab.tracer.scene.scenes import cornell_box
    ref = cornell_box()
    scene = bpy.context.scene
    names = ["white", "red", "green", "light"]
    mats = []
    for m in ref.materials:
        if m.emission != (0.0, 0.0, 0.0):
            e = np.array(m.emission)
            mats.append(sb.new_material("Light", "emission", tuple(e / e.max()), Strength=float(e.max())))
        else:
            mats.append(sb.new_material(m.name.capitalize(), "diffuse", m.components[0].color))
    assert [m.name for m in ref.materials] == names
    for mesh in ref.meshes:
        v = np.asarray(mesh.vertices) * 1e-3
        blender_v = np.stack([v[:, 0], -v[:, 2], v[:, 1]], axis=1)   # y-up -> z-up
        tris = np.asarray(mesh.triangles)
        sb.add_mesh_object(mesh.name, blender_v, tris, mats[int(mesh.material_ids[0])])   # a rotation: winding kept
    eye = np.array([278.0, 273.0, -800.0]) * 1e-3
    sb.add_camera(location=(eye[0], -eye[2], eye[1]), rotation=(math.pi / 2, 0, math.pi), lens=35.0,
                  sensor_width=25.0, sensor_fit="HORIZONTAL")
    sb.set_resolution(resolution, resolution)
    sb.set_world((0, 0, 0), 0.0)
    _settings(scene, integrator="nee", spp=64)
    return scene


def build_outdoor(resolution=(320, 240), ground=30.0):
    """A ground plane, a few objects, sun + point + area lights and a blue world."""
    scene = bpy.context.scene
    red = sb.new_material("Red", "diffuse", (0.7, 0.12, 0.08))
    white = sb.new_material("White", "principled", (0.8, 0.8, 0.8), Roughness=1.0, **{"Specular IOR Level": 0.0})
    g = ground
    ground = sb.new_material("Ground", "diffuse", (0.45, 0.42, 0.35))
    sb.add_quad("Ground", [(-g, -g, 0), (g, -g, 0), (g, g, 0), (-g, g, 0)], ground)
    sb.add_box("Block", (-1.5, -0.5, 0), (-0.3, 0.7, 1.2), red)
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.7, location=(1.0, 0.2, 0.7), segments=32, ring_count=16)
    sphere = bpy.context.active_object
    sphere.data.materials.append(white)
    bpy.ops.object.shade_smooth()
    sb.add_box("Post", (2.2, 1.5, 0), (2.5, 1.8, 2.0), red)
    sb.add_light("Sun", "SUN", 2.5, (0, 0, 10), rotation=(math.radians(40), 0, math.radians(30)),
                 angle=math.radians(3.0), color=(1.0, 0.95, 0.85))
    sb.add_light("Lamp", "POINT", 150.0, (-2.5, -1.5, 2.5), shadow_soft_size=0.0, color=(1.0, 0.7, 0.4))
    sb.add_light("Panel", "AREA", 300.0, (1.0, -1.0, 4.5), rotation=(math.radians(20), 0, 0), shape="RECTANGLE",
                 size=1.5, size_y=0.75, color=(0.6, 0.8, 1.0))
    sb.add_camera(location=(0.3, -7.5, 2.2), rotation=(math.radians(78), 0, 0), lens=32.0)
    sb.set_resolution(*resolution)
    sb.set_world((0.35, 0.5, 0.8), 0.8)
    _settings(scene, integrator="nee", spp=64)
    return scene


def build_glossy(resolution=(320, 240), glass=True, dof=True, floor=20.0):
    """Glossy (GGX), metallic Principled and glass objects on a diffuse floor, depth of field."""
    scene = bpy.context.scene
    gloss = sb.new_material("Glossy", "glossy", (0.9, 0.9, 0.9), Roughness=0.3)
    gold = sb.new_material("Gold", "principled", (1.0, 0.76, 0.33), Metallic=1.0, Roughness=0.25)
    gold.node_tree.nodes["Principled BSDF"].distribution = "GGX"
    copper = sb.new_material("Copper", "principled", (0.95, 0.64, 0.54), Metallic=1.0, Roughness=0.5)
    copper.node_tree.nodes["Principled BSDF"].distribution = "GGX"
    f, floor = floor, sb.new_material("Floor", "diffuse", (0.6, 0.6, 0.6))
    sb.add_quad("Floor", [(-f, -f, 0), (f, -f, 0), (f, 4, 0), (-f, 4, 0)], floor)
    sb.add_quad("Wall", [(-f, 4, 0), (f, 4, 0), (f, 4, f / 2), (-f, 4, f / 2)], floor)
    for name, mat, x in (("GlossySphere", gloss, -1.6), ("GoldSphere", gold, 0.0), ("CopperSphere", copper, 1.6)):
        bpy.ops.mesh.primitive_uv_sphere_add(radius=0.7, location=(x, 0.5, 0.7), segments=32, ring_count=16)
        ob = bpy.context.active_object
        ob.name = name
        ob.data.materials.append(mat)
        bpy.ops.object.shade_smooth()
    if glass:
        g = sb.new_material("Glass", "glass", (1, 1, 1), IOR=1.5)
        bpy.ops.mesh.primitive_uv_sphere_add(radius=0.45, location=(0.8, -1.2, 0.45), segments=32, ring_count=16)
        ob = bpy.context.active_object
        ob.name = "GlassSphere"
        ob.data.materials.append(g)
        bpy.ops.object.shade_smooth()
    sb.add_light("Key", "AREA", 400.0, (-2.0, -2.0, 4.0), rotation=(math.radians(35), math.radians(-25), 0),
                 shape="SQUARE", size=2.0)
    cam = sb.add_camera(location=(0.0, -6.0, 1.6), rotation=(math.radians(82), 0, 0), lens=45.0)
    if dof:
        cam.data.dof.use_dof = True
        cam.data.dof.aperture_fstop = 2.8
        cam.data.dof.focus_distance = 6.0
    sb.set_resolution(*resolution)
    sb.set_world((0.8, 0.85, 1.0), 0.3)
    _settings(scene, integrator="nee", spp=64)
    return scene


def build_rough_glass(resolution=(320, 240), roughness=0.3, floor=3.0):
    """Rough glass (GGX microfacet, as Cycles' Glass BSDF and Principled transmission) on a
    coloured floor before a wall: a Glass BSDF sphere of roughness ``roughness`` and a
    Principled transmission cube twice as rough, lit by an area light and a dim world."""
    scene = bpy.context.scene
    f = floor
    ground = sb.new_material("Floor", "diffuse", (0.7, 0.5, 0.3))
    wall = sb.new_material("Wall", "diffuse", (0.3, 0.5, 0.7))
    sb.add_quad("Floor", [(-f, -f, 0), (f, -f, 0), (f, 2, 0), (-f, 2, 0)], ground)
    sb.add_quad("Wall", [(-f, 2, 0), (f, 2, 0), (f, 2, f), (-f, 2, f)], wall)
    frosted = sb.new_material("Frosted", "glass", (1, 1, 1), IOR=1.5, Roughness=roughness)
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.6, location=(-0.8, 0.3, 0.6), segments=32, ring_count=16)
    ob = bpy.context.active_object
    ob.name = "FrostedSphere"
    ob.data.materials.append(frosted)
    bpy.ops.object.shade_smooth()
    satin = sb.new_material("Satin", "principled", (0.9, 1.0, 0.9), IOR=1.45, Roughness=min(1.0, 2 * roughness),
                            **{"Transmission Weight": 1.0, "distribution": "GGX"})
    # 2 cm above the floor: a bottom face in the floor's plane makes which surface a ray
    # meets there a tie that each renderer breaks its own way.
    sb.add_box("SatinCube", (0.4, -0.2, 0.02), (1.3, 0.7, 0.92), satin)
    sb.add_light("Key", "AREA", 300.0, (-1.0, -2.5, 3.0), rotation=(math.radians(40), math.radians(-15), 0),
                 shape="SQUARE", size=1.5)
    sb.add_camera(location=(0.0, -5.0, 1.5), rotation=(math.radians(80), 0, 0), lens=40.0)
    sb.set_resolution(*resolution)
    sb.set_world((0.8, 0.85, 1.0), 0.2)
    _settings(scene, integrator="nee", spp=64)
    return scene


def build_motion(resolution=(320, 240), shutter=0.5, position="CENTER"):
    """Motion blur (Render > Motion Blur): the outdoor scene at frame 5 with the sphere
    moving along +x and the block rising, both at constant velocity over frames 0 to 10,
    and the camera panning along +x; the shutter lasts ``shutter`` frames."""
    scene = build_outdoor(resolution=resolution, ground=4.0)
    sb.animate_linear(bpy.data.objects["Sphere"], "location", {0: (-1.0, 0.2, 0.7), 10: (3.0, 0.2, 0.7)})
    sb.animate_linear(bpy.data.objects["Block"], "location", {0: (0.0, 0.0, -1.0), 10: (0.0, 0.0, 1.0)})
    cam = scene.camera
    sb.animate_linear(cam, "location", {0: (0.0, -7.5, 2.2), 10: (0.6, -7.5, 2.2)})
    scene.frame_start, scene.frame_end = 0, 10
    scene.frame_set(5)
    r = scene.render
    r.use_motion_blur = True
    r.motion_blur_shutter = shutter
    if hasattr(r, "motion_blur_position"):
        r.motion_blur_position = position
    else:                                       # Blender 4.0 and before: with Cycles' settings
        scene.cycles.motion_blur_position = position
    return scene


def build_extremes(resolution=(320, 240)):
    """A 100 km ground, a 10 km sphere 40 km away, millimetre objects near the lens, grazing sun."""
    scene = bpy.context.scene
    ground = sb.new_material("Ground", "diffuse", (0.5, 0.5, 0.5))
    tiny = sb.new_material("Tiny", "diffuse", (0.8, 0.2, 0.2))
    sb.add_quad("HugeGround", [(-5e4, -5e4, 0), (5e4, -5e4, 0), (5e4, 5e4, 0), (-5e4, 5e4, 0)], ground)
    bpy.ops.mesh.primitive_uv_sphere_add(radius=1e4, location=(0, 4e4, 0), segments=48, ring_count=24)
    bpy.context.active_object.name = "HugeSphere"
    bpy.context.active_object.data.materials.append(ground)
    # millimetre-sized objects on the ground right in front of the camera
    for k in range(5):
        sb.add_box(f"Tiny{k}", (-0.004 + 0.002 * k, 0.05, 0.0), (-0.0035 + 0.002 * k, 0.0505, 0.0005), tiny)
    sb.add_light("GrazingSun", "SUN", 5.0, (0, 0, 1), rotation=(math.radians(89.0), 0, math.radians(10)),
                 angle=math.radians(0.5))
    sb.add_camera(location=(0, 0.0, 0.003), rotation=(math.radians(80), 0, 0), lens=24.0, clip_start=1e-4,
                  clip_end=1e6)
    sb.set_resolution(*resolution)
    sb.set_world((0.5, 0.6, 0.75), 0.5)
    _settings(scene, integrator="nee", spp=64)
    return scene


def _pattern(h, w, seed, lo=0.05, hi=0.95):
    """(h, w, 4) RGBA pixels, opaque, of uniform random colours (reproducible)."""
    px = np.random.default_rng(seed).uniform(lo, hi, (h, w, 4))
    px[:, :, 3] = 1.0
    return px


def build_textured(resolution=(320, 240), floor=3.0):
    """Textures (issue 29, item 1): a checker floor (Checker Texture on a Diffuse BSDF's
    Color, UV coordinates), a wall with a Non-Color image (linear interpolation) on its
    Diffuse Color, a cube with a packed sRGB image (closest) on a Principled Base Color,
    and a glossy sphere whose Roughness is a Non-Color image (cubic); an area light and a
    dim world."""
    scene = bpy.context.scene
    f = floor
    checker = sb.texture_material("Checker", "diffuse", {"color1": (0.8, 0.8, 0.8), "color2": (0.15, 0.2, 0.3),
                                                          "scale": 6.0})
    ob = sb.add_quad("Floor", [(-f, -f, 0), (f, -f, 0), (f, 2, 0), (-f, 2, 0)], checker)
    sb.set_uvs(ob, [(0, 0), (1, 0), (1, 1), (0, 1)])
    wall_img = sb.new_image("WallPattern", _pattern(8, 12, 1), colorspace="Non-Color")
    wall = sb.texture_material("Wall", "diffuse", wall_img, interpolation="Linear")
    ob = sb.add_quad("Wall", [(-f, 2, 0), (f, 2, 0), (f, 2, f), (-f, 2, f)], wall)
    sb.set_uvs(ob, [(0, 0), (1, 0), (1, 1), (0, 1)])
    cube_img = sb.new_image("CubeColours", _pattern(4, 4, 2), colorspace="sRGB")
    # Specular IOR Level 0: the Principled base is its diffuse lobe alone (the tracer's energy-matched
    # specular weight differs from Cycles' layering by a few % on a cube's faces, textures or not).
    cube = sb.texture_material("Painted", "principled", cube_img, interpolation="Closest", Roughness=0.5,
                               **{"Specular IOR Level": 0.0})
    bpy.ops.mesh.primitive_cube_add(size=0.9, location=(0.8, 0.2, 0.45), rotation=(0, 0, math.radians(25)))
    bpy.context.active_object.name = "PaintedCube"
    bpy.context.active_object.data.materials.append(cube)
    rough_img = sb.new_image("RoughnessMap", _pattern(6, 6, 3, 0.1, 0.8), colorspace="Non-Color")
    metal = sb.texture_material("Brushed", "glossy", rough_img, socket="Roughness", interpolation="Cubic",
                                color=(0.9, 0.7, 0.5))
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.5, location=(-0.8, 0.4, 0.5), segments=32, ring_count=16)
    ob = bpy.context.active_object
    ob.name = "BrushedSphere"
    ob.data.materials.append(metal)
    bpy.ops.object.shade_smooth()
    sb.add_light("Key", "AREA", 300.0, (-1.0, -2.5, 3.0), rotation=(math.radians(40), math.radians(-15), 0),
                 shape="SQUARE", size=1.5)
    sb.add_camera(location=(0.0, -5.0, 1.5), rotation=(math.radians(80), 0, 0), lens=40.0)
    sb.set_resolution(*resolution)
    sb.set_world((0.8, 0.85, 1.0), 0.3)
    _settings(scene, integrator="nee", spp=64)
    return scene


OLDEST_BLENDER = (4, 2, 0)        # blender_manifest.toml's blender_version_min

SCENES = {"cornell": build_cornell, "outdoor": build_outdoor, "glossy": build_glossy, "extremes": build_extremes,
          "motion": build_motion,
          "textured": build_textured}


def main(argv=None):
    import argparse
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("names", nargs="*",
                    help=f"scenes to build (default: all of {', '.join(SCENES)})")
    ap.add_argument("--out", type=pathlib.Path, default=ROOT / "sample_scenes")
    ap.add_argument("--any-version", action="store_true",
                    help=f"allow a Blender other than {OLDEST_BLENDER} (the files will not open in older ones)")
    args = ap.parse_args(argv)
    if tuple(bpy.app.version) != OLDEST_BLENDER and not args.any_version:
        print(f"error: Blender {bpy.app.version_string} would save sample scenes that Blender "
              f"{'.'.join(map(str, OLDEST_BLENDER))} cannot open; run this script with bpy "
              f"{'.'.join(map(str, OLDEST_BLENDER))} (python scripts/bpy_venvs.py "
              f"{'.'.join(map(str, OLDEST_BLENDER))}) or pass --any-version", file=sys.stderr)
        return 2
    unknown = [n for n in args.names if n not in SCENES]
    if unknown:
        print(f"error: unknown scene {unknown[0]!r}; choose from {', '.join(SCENES)}", file=sys.stderr)
        return 2
    load_run().ensure_addon()
    args.out.mkdir(parents=True, exist_ok=True)
    for name in args.names or list(SCENES):
        reset()
        SCENES[name]()
        blend = args.out / f"{name}.blend"
        bpy.ops.wm.save_as_mainfile(filepath=str(blend), compress=True)
        bpy.ops.sampling_lab.export_scene(filepath=str(args.out / f"{name}.json"))
        print(f"[sample_scenes] {blend} and {name}.json/.npz written", flush=True)
    return 0


def load_run():
    """addon/run.py as a module (its ensure_addon() and leave())."""
    import importlib.util
    spec = importlib.util.spec_from_file_location("sampling_lab_run", ROOT / "addon" / "run.py")
    run = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(run)
    return run


if __name__ == "__main__":
    # leave(): flush and exit before bpy 4.2.x crashes at interpreter shutdown (see addon/run.py)
    load_run().leave(main(sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else None))
