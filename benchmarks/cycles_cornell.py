"""Render a Sampling Lab scene file with Blender Cycles (CPU) through the bpy
module and print one JSON line: seconds, path samples/s, mean radiance.

Usage: python benchmarks/cycles_cornell.py SCENE.json SPP MAX_DEPTH

Only triangles with diffuse lobes and emission are converted (enough for the
Cornell box benchmark).  Settings follow the Cycles-comparison convention of
the project: box filter 1 px, no clamping, no denoising, no adaptive sampling,
Standard view transform, the same bounce limit.
"""
import json
import sys
import time

import numpy as np


def main(scene_path, spp, depth):
    import bpy
    sys.path.insert(0, ".")
    import tracer
    scene = tracer.load_scene(scene_path)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bl = bpy.context.scene
    mats = []
    for m in scene.materials:
        mat = bpy.data.materials.new(m.name)
        mat.use_nodes = True
        nodes = mat.node_tree.nodes
        nodes.clear()
        out = nodes.new("ShaderNodeOutputMaterial")
        if any(c > 0 for c in m.emission):
            em = nodes.new("ShaderNodeEmission")
            strength = max(m.emission)
            em.inputs["Color"].default_value = [c / strength for c in m.emission] + [1.0]
            em.inputs["Strength"].default_value = strength
            mat.node_tree.links.new(em.outputs[0], out.inputs["Surface"])
        else:
            df = nodes.new("ShaderNodeBsdfDiffuse")
            color = m.components[0].color if m.components else (0, 0, 0)
            df.inputs["Color"].default_value = list(color) + [1.0]
            df.inputs["Roughness"].default_value = 0.0
            mat.node_tree.links.new(df.outputs[0], out.inputs["Surface"])
        mats.append(mat)
    for mesh in scene.meshes:
        me = bpy.data.meshes.new(mesh.name)
        me.from_pydata(mesh.vertices.tolist(), [], mesh.triangles.tolist())
        for mat in mats:
            me.materials.append(mat)
        me.polygons.foreach_set("material_index", mesh.material_ids.astype(np.int32))
        me.update()
        ob = bpy.data.objects.new(mesh.name, me)
        bl.collection.objects.link(ob)
    cam_data = bpy.data.cameras.new("cam")
    x0, x1, y0, y1 = scene.camera.film_rect
    cam_data.sensor_fit = "HORIZONTAL"
    cam_data.sensor_width = 36.0
    cam_data.lens = 36.0 / (x1 - x0)
    extent = float(np.abs(np.concatenate([m.vertices for m in scene.meshes])).max())
    cam_data.clip_start = extent * 1e-5
    cam_data.clip_end = extent * 1e3
    cam = bpy.data.objects.new("cam", cam_data)
    import mathutils
    cam.matrix_world = mathutils.Matrix(scene.camera.to_world.tolist())
    bl.collection.objects.link(cam)
    bl.camera = cam
    world = bpy.data.worlds.new("w")
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.0
    bl.world = world
    bl.render.engine = "CYCLES"
    bl.cycles.device = "CPU"
    bl.cycles.samples = spp
    bl.cycles.use_adaptive_sampling = False
    bl.cycles.use_denoising = False
    bl.cycles.max_bounces = depth
    bl.cycles.diffuse_bounces = depth
    bl.cycles.glossy_bounces = depth
    bl.cycles.transmission_bounces = depth
    bl.cycles.sample_clamp_direct = 0.0
    bl.cycles.sample_clamp_indirect = 0.0
    bl.cycles.filter_width = 1.0
    bl.cycles.pixel_filter_type = "BOX"
    bl.view_settings.view_transform = "Standard"
    bl.render.resolution_x = scene.camera.width
    bl.render.resolution_y = scene.camera.height
    bl.render.resolution_percentage = 100
    bl.render.filepath = "/tmp/_cycles_bench.exr"
    bl.render.image_settings.file_format = "OPEN_EXR"
    # Warm-up render (kernel loading, BVH) so that the timed one measures sampling.
    bl.cycles.samples = 1
    bpy.ops.render.render(write_still=False)
    bl.cycles.samples = spp
    t0 = time.perf_counter()
    bpy.ops.render.render(write_still=True)
    seconds = time.perf_counter() - t0
    img, _ = tracer.read_exr("/tmp/_cycles_bench.exr")
    threads = bl.render.threads
    print(json.dumps({"seconds": seconds, "samples_per_second": scene.camera.width * scene.camera.height * spp
                      / seconds, "threads": threads, "mean": img.mean(axis=(0, 1)).round(4).tolist()}))


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]), int(sys.argv[3]))
