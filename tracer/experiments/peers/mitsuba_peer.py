"""Mitsuba 3 as an optional peer renderer of ``python -m tracer bench time-to-error``.

The scene is the tracer's export of the .blend (``scene.json``): its triangle
meshes go to binary PLY files, one per (mesh, material), and a Mitsuba scene
dict gets the same camera, materials and emitter:

* camera: ``perspective`` with ``fov_axis="x"``, fov = 2 atan(x_max) of the
  film rectangle at z = -1; ``to_world`` is the tracer's (Blender's) camera
  matrix times diag(-1, 1, -1, 1) (Mitsuba cameras look down +Z with +X to the
  image's left; mitsuba-blender applies the same half turn about Y);
* diffuse components: ``twosided`` ``diffuse`` (Cycles' diffuse BSDF shades
  both sides; Mitsuba's ``diffuse`` alone is black from behind);
* emission: an ``area`` emitter of the same radiance.  Mitsuba's area lights
  emit on their front side only, Cycles' mesh lights on both: emissive
  triangles are wound to face the centre of the scene's bounds, which for a
  ceiling lamp is the side that lights the room;
* ``path`` integrator with ``max_depth`` = Cycles bounces + 2 (Mitsuba counts
  the camera and the emitter vertices: 1 = emitters seen directly, 2 = direct
  lighting), NEE with MIS as Mitsuba's path tracer always does; box pixel
  filter of radius 0.5 (one pixel wide, as Cycles' box filter of 1 px).

Only scenes of diffuse and emissive triangles without light objects and with a
symmetric pinhole film are converted (the Cornell box); others raise
ValueError naming what is missing.  The renderer runs in a subprocess
(``python -m tracer.experiments.peers.mitsuba_peer SCENE.json --serve ...``), so Dr.Jit's
LLVM never shares a process with Numba's, and answers renders as in
``addon/experiments/cycles_reference.py --serve``.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

import numpy as np

PROTOCOL_PREFIX = "@@sampling-lab "
VARIANTS = ("llvm_ad_rgb", "scalar_rgb")


def write_ply(path, vertices, triangles):
    """A binary little-endian PLY of float32 vertices and int32 triangles."""
    v = np.ascontiguousarray(vertices, "<f4")
    t = np.ascontiguousarray(triangles, "<i4")
    head = ("ply\nformat binary_little_endian 1.0\n"
            f"element vertex {len(v)}\nproperty float x\nproperty float y\nproperty float z\n"
            f"element face {len(t)}\nproperty list uchar int vertex_indices\nend_header\n").encode("ascii")
    faces = np.empty(len(t), dtype=[("n", "u1"), ("i", "<i4", (3,))])
    faces["n"] = 3
    faces["i"] = t
    with open(path, "wb") as fh:
        fh.write(head)
        fh.write(v.tobytes())
        fh.write(faces.tobytes())


def _check_convertible(scene):
    if scene.lights:
        raise ValueError(f"{scene.source}: light objects ({scene.lights[0].type}) are not converted for Mitsuba")
    if any(scene.background):
        raise ValueError(f"{scene.source}: a non-black background is not converted for Mitsuba")
    cam = scene.camera
    if cam.aperture_radius > 0 or cam.shutter is not None:
        raise ValueError(f"{scene.source}: depth of field / motion blur are not converted for Mitsuba")
    x0, x1, y0, y1 = cam.film_rect
    if abs(x0 + x1) > 1e-9 * abs(x1) or abs(y0 + y1) > 1e-9 * abs(y1) \
            or abs((y1 - y0) / (x1 - x0) - cam.height / cam.width) > 1e-6:
        raise ValueError(f"{scene.source}: a shifted or non-square-pixel camera is not converted for Mitsuba")
    for m in scene.materials:
        if any(c.type != "diffuse" for c in m.components):
            kinds = sorted({c.type for c in m.components} - {"diffuse"})
            raise ValueError(f"{scene.source}: material {m.name!r} has {', '.join(kinds)} components, "
                             "which the Mitsuba export does not convert")


def _bsdf(material):
    color = np.zeros(3)
    for c in material.components:
        color += c.weight * np.asarray(c.color, float)
    return {"type": "twosided", "material": {"type": "diffuse",
                                             "reflectance": {"type": "rgb", "value": color.tolist()}}}


def _camera_matrix(scene):
    return (np.asarray(scene.camera.to_world, float) @ np.diag([-1.0, 1.0, -1.0, 1.0])).tolist()


def scene_dict(scene, folder, *, bounces, sampler="independent", spp=16):
    """The Mitsuba scene dict of ``scene`` (PLY files written into ``folder``); see the module doc."""
    _check_convertible(scene)
    os.makedirs(folder, exist_ok=True)
    lo = np.min([m.vertices.min(axis=0) for m in scene.meshes], axis=0)
    hi = np.max([m.vertices.max(axis=0) for m in scene.meshes], axis=0)
    centre = 0.5 * (lo + hi)
    cam = scene.camera
    out = {"type": "scene",
           "integrator": {"type": "path", "max_depth": int(bounces) + 2},
           "sensor": {"type": "perspective", "fov_axis": "x",
                      "fov": math.degrees(2.0 * math.atan(cam.film_rect[1])),
                      "near_clip": 1e-4, "far_clip": 1e4,
                      "to_world": _to_world(_camera_matrix(scene)),
                      "film": {"type": "hdrfilm", "width": int(cam.width), "height": int(cam.height),
                               "rfilter": {"type": "box"}, "pixel_format": "rgb"},
                      "sampler": {"type": sampler, "sample_count": int(spp)}}}
    for k, mesh in enumerate(scene.meshes):
        for mid in np.unique(mesh.material_ids):
            mat = scene.materials[int(mid)]
            tris = np.asarray(mesh.triangles[mesh.material_ids == mid])
            used, inverse = np.unique(tris.ravel(), return_inverse=True)
            verts = np.asarray(mesh.vertices, float)[used]
            tris = inverse.reshape(-1, 3)
            shape = {"type": "ply", "filename": os.path.join(folder, f"mesh{k}_mat{int(mid)}.ply"),
                     "bsdf": _bsdf(mat), "face_normals": True}
            if any(c > 0 for c in mat.emission):
                tris = _face_towards(verts, tris, centre)
                shape["emitter"] = {"type": "area", "radiance": {"type": "rgb", "value": list(map(float, mat.emission))}}
            write_ply(shape["filename"], verts, tris)
            out[f"mesh{k}_mat{int(mid)}"] = shape
    return out


def _face_towards(verts, tris, point):
    """Triangles rewound so that their normals point towards ``point``."""
    a, b, c = verts[tris[:, 0]], verts[tris[:, 1]], verts[tris[:, 2]]
    n = np.cross(b - a, c - a)
    away = np.einsum("ij,ij->i", n, point - (a + b + c) / 3.0) < 0
    out = tris.copy()
    out[away] = tris[away][:, [0, 2, 1]]
    return out


def _to_world(matrix):
    import mitsuba as mi
    return mi.ScalarTransform4f(matrix)


def _reply(obj):
    sys.stdout.write(PROTOCOL_PREFIX + json.dumps(obj) + "\n")
    sys.stdout.flush()


def serve(args):
    import drjit as dr
    import mitsuba as mi
    import dataclasses
    from ... import load_scene, write_exr
    mi.set_variant(args.variant)
    mi.set_log_level(mi.LogLevel.Error)      # e.g. the orthogonal sampler's rounding note on every render
    if args.threads:
        dr.set_thread_count(int(args.threads))
    scene = load_scene(args.scene)
    if args.width:                            # as study.small_scene (not imported: it pulls in Numba)
        h = args.height or max(1, round(args.width * scene.camera.height / scene.camera.width))
        scene = dataclasses.replace(scene, camera=dataclasses.replace(scene.camera, width=args.width, height=h))
    folder = os.path.join(os.path.dirname(os.path.abspath(args.scene)), "mitsuba")
    desc = scene_dict(scene, folder, bounces=args.bounces, sampler=args.sampler)
    sc = mi.load_dict(desc)

    def render(spp, seed):                   # Mitsuba splits large wavefronts into passes itself
        t0 = time.perf_counter()
        img = np.array(mi.render(sc, spp=int(spp), seed=int(seed)), dtype=np.float32)
        seconds = time.perf_counter() - t0
        actual = int(sc.sensors()[0].sampler().sample_count())
        return img[..., :3], seconds, actual

    warm = render(min(args.warm_spp), 10 ** 6)[1]
    for spp in args.warm_spp[1:]:
        render(spp, 10 ** 6 + spp)
    _reply({"ready": True, "mitsuba": mi.__version__, "variant": args.variant, "sampler": args.sampler,
            "threads": int(dr.thread_count()), "warmup_seconds": warm})
    for line in sys.stdin:
        line = line.strip()
        if not line:
            break
        job = json.loads(line)
        img, seconds, actual = render(int(job["spp"]), int(job["seed"]))
        write_exr(job["exr"], img, {"renderer": "mitsuba", "variant": args.variant, "spp": int(job["spp"]),
                                    "actual_spp": actual, "seed": int(job["seed"]), "seconds": seconds})
        _reply({"seconds": seconds, "spp": int(job["spp"]), "actual_spp": actual, "seed": int(job["seed"]),
                "threads": int(dr.thread_count())})
    return 0


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m tracer.experiments.peers.mitsuba_peer")
    ap.add_argument("scene")
    ap.add_argument("--serve", action="store_true", required=True)
    ap.add_argument("--variant", default=VARIANTS[0], choices=VARIANTS)
    ap.add_argument("--sampler", default="independent")
    ap.add_argument("--bounces", type=int, default=16)
    ap.add_argument("--width", type=int, default=None)
    ap.add_argument("--height", type=int, default=None)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--warm-spp", type=lambda t: [int(x) for x in t.split(",")], default=[1])
    args = ap.parse_args(argv)
    try:
        return serve(args)
    except (ValueError, OSError, RuntimeError) as exc:
        print(f"error: {str(exc).strip().splitlines()[-1] if str(exc).strip() else type(exc).__name__}",
              file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
