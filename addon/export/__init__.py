"""Scene export: the evaluated Blender scene (depsgraph) -> a tracer :class:`Scene`.

Runs on the main thread (bpy is not thread-safe) and produces plain numpy data
the worker thread renders.  Entry points:

* :func:`export_depsgraph` -- full export (meshes, materials, lights, world, camera);
* :func:`scan_depsgraph` -- the same checks without geometry, for the panel's
  warnings before rendering (cheap: no mesh is evaluated to arrays).

Modifiers, instancing (particles, geometry nodes, collection instances) come
from ``depsgraph.object_instances``.  Objects hidden for rendering are skipped.
"""
from __future__ import annotations

import os
import time
from dataclasses import dataclass, field

import numpy as np

from .report import ExportError, ExportReport, describe_light, describe_material

GEOMETRY_TYPES = {"MESH", "CURVE", "SURFACE", "META", "FONT", "CURVES", "POINTCLOUD"}
IGNORED_TYPES = {"CAMERA", "EMPTY", "ARMATURE", "LATTICE", "SPEAKER", "LIGHT_PROBE", "GPENCIL", "GREASEPENCIL"}

__all__ = ["ExportError", "ExportReport", "ExportResult", "export_depsgraph", "scan_depsgraph",
           "scan_depsgraph_report"]


@dataclass
class ExportResult:
    scene: object                    # tracer.scene.model.Scene
    warnings: list
    seconds: float
    triangles: int
    stats: dict = field(default_factory=dict)
    report: list = field(default_factory=list)   # what each part became (ExportReport.lines)


def _instances(depsgraph):
    """(evaluated object, world matrix as numpy, is_instance) for everything the render shows."""
    for inst in depsgraph.object_instances:
        ob = inst.object
        if not inst.show_self:
            continue
        if ob.hide_render:
            continue
        yield ob, np.array(inst.matrix_world, dtype=np.float64), inst.is_instance


class _MaterialTable:
    """Blender material -> index in the scene's material list (converted once)."""

    def __init__(self, report):
        from .materials import TextureTable
        self.report = report
        self.materials = []
        self.index = {}
        self.textures = TextureTable()

    def get(self, mat) -> int:
        from .materials import export_material
        key = None if mat is None else mat.name_full
        if key not in self.index:
            self.index[key] = len(self.materials)
            converted = export_material(mat, self.report, self.textures)
            self.materials.append(converted)
            owner = "objects without a material" if mat is None else f"material '{mat.name}'"
            self.report.became(owner, describe_material(converted, self.textures.described))
        return self.index[key]

    def textured(self, index) -> bool:
        """Whether material ``index`` reads a texture (its meshes then need UVs)."""
        return any(c.color_texture is not None or c.roughness_texture is not None
                   for c in self.materials[index].components)

    def emitter(self, name, radiance, camera_visible) -> int:
        """A light object's material: one-sided emission, transparent to every ray."""
        from ...tracer.scene.model import Material
        self.materials.append(Material(name=f"light '{name}'", components=[],
                                       emission=tuple(float(x) for x in radiance), emission_two_sided=False,
                                       light_object=True, camera_visible=bool(camera_visible)))
        return len(self.materials) - 1


def _slot_materials(ob, table) -> np.ndarray:
    slots = [s.material for s in ob.material_slots] or [None]
    return np.array([table.get(m) for m in slots], dtype=np.int64)


def _check_object(ob, report):
    owner = f"object '{ob.name}'"
    for attr, what in (("visible_camera", "camera"), ("visible_diffuse", "diffuse"),
                       ("visible_glossy", "glossy"), ("visible_transmission", "transmission"),
                       ("visible_shadow", "shadow")):
        if not getattr(ob, attr, True):
            report.add(owner, f"ray visibility ({what} off) ignored: the object is visible to all rays")
    if getattr(ob, "is_holdout", False) or getattr(ob, "is_shadow_catcher", False):
        report.add(owner, "holdout / shadow catcher ignored: rendered as a normal object")
    for mod in getattr(ob, "modifiers", ()):
        if mod.type == "PARTICLE_SYSTEM":
            psys = mod.particle_system
            if psys.settings.type == "HAIR" and psys.settings.render_type == "PATH":
                report.add(owner, "hair particles are not modelled and are not rendered")


def export_depsgraph(depsgraph, *, scene=None, geometry=True, settings=None, camera=None,
                     frame_set=None) -> ExportResult:
    """Export the evaluated scene of ``depsgraph``.

    Parameters
    ----------
    depsgraph : bpy.types.Depsgraph
        The render depsgraph (``RenderEngine.render``) or
        ``context.evaluated_depsgraph_get()``.
    scene : bpy.types.Scene, optional
        Defaults to ``depsgraph.scene``.
    geometry : bool
        False: check materials/lights/camera only (no mesh arrays) -- used by
        the panel to list warnings before rendering.
    settings : dict, optional
        Stored as ``Scene.render`` (sampler, spp, ...) so the CLI renders the
        file with the same settings.
    camera : tracer Camera, optional
        Used instead of the scene's camera (the Rendered viewport's view; no
        motion blur then).
    frame_set : callable, optional
        ``frame_set(frame, subframe=...)`` to evaluate the scene at the shutter's
        open and close when Render > Motion Blur is on (:mod:`.motion`);
        defaults to ``scene.frame_set`` (a RenderEngine passes its own).

    Raises
    ------
    ExportError
        No camera, degenerate camera or nothing to render.
    """
    from ...tracer.scene.model import Mesh, Scene
    from .camera import export_camera
    from .lights import export_light
    from .materials import export_world
    from .mesh import read_mesh, to_world

    t0 = time.perf_counter()
    scene = scene or depsgraph.scene
    report = ExportReport()
    motion = None
    if camera is None:
        camera = export_camera(scene, scene.camera, report, depsgraph)
        motion = _shutter(scene, depsgraph, camera, report, frame_set) if geometry else None
    elif scene.render.use_motion_blur:
        report.add(f"scene '{scene.name}'", "motion blur ignored in the viewport: objects at the current frame")
    table = _MaterialTable(report)
    meshes, lights = [], []
    local_cache = {}
    n_tris = 0
    n_objects = 0
    checked = set()
    shapes = {}                      # object owner -> [instances, triangles, material names]
    for ob, matrix, is_instance in _instances(depsgraph):
        if ob.type == "LIGHT":
            ls, emitters = export_light(ob, matrix, report)
            if motion is not None and not is_instance and _moves(motion, ob):
                report.add(f"light '{ob.name}'", "moves during the shutter: rendered at the current frame "
                                                 "(lights do not move)")
            lights += ls
            _note_light(report, ob, ls, emitters)
            for name, v, t, radiance, camera_visible in emitters:
                mid = table.emitter(name, radiance, camera_visible)
                if geometry:
                    meshes.append(Mesh(name=f"light '{name}'", vertices=v, triangles=t,
                                       material_ids=np.full(len(t), mid, dtype=np.int64)))
                n_tris += len(t)
            continue
        if ob.type in IGNORED_TYPES:
            continue
        if ob.type not in GEOMETRY_TYPES:
            report.add(f"object '{ob.name}'", f"type {ob.type} is not supported: skipped")
            continue
        if ob.name_full not in checked:
            checked.add(ob.name_full)
            _check_object(ob, report)
        slot_mat = _slot_materials(ob, table)
        n_objects += 1
        shapes.setdefault(f"object '{ob.name}'", [0, 0, [table.materials[i].name for i in slot_mat], False])[0] += 1
        if not geometry:
            continue
        key = ob.name_full if not is_instance else ("instance", ob.name_full)
        local = local_cache.get(key)
        if local is None:
            try:
                me = ob.to_mesh()
            except RuntimeError:
                me = None
            if me is None:
                continue
            try:
                local = read_mesh(me)
            finally:
                ob.to_mesh_clear()
            local_cache[key] = local
        if len(local.triangles) == 0:
            continue
        mids = slot_mat[np.clip(local.slot_ids, 0, len(slot_mat) - 1)]
        close = None
        if motion is not None and not is_instance and _moves(motion, ob):
            if any(any(e > 0.0 for e in table.materials[m].emission) for m in np.unique(mids)):
                report.add(f"object '{ob.name}'", "moves during the shutter but emits light: rendered at the "
                                                  "current frame (lights do not move)")
            else:
                matrix, close = motion[1][ob.name], motion[2][ob.name]
                shapes[f"object '{ob.name}'"][3] = True
        v, t, normals, smooth, uvs = to_world(local, matrix)
        v1 = n1 = None
        if close is not None:
            v1, _t, n1, _smooth, _uvs = to_world(local, close)
            if normals is None or n1 is None:
                n1 = None
        if not any(table.textured(int(i)) for i in np.unique(mids)):
            uvs = None                  # only textured materials read UVs: files of other scenes unchanged
        elif uvs is None:
            report.add(f"object '{ob.name}'", "has no UV map but a textured material: UV (0, 0) everywhere")
            uvs = np.zeros((len(t), 3, 2))
        meshes.append(Mesh(name=ob.name, vertices=v, triangles=t, material_ids=mids,
                           normals=normals, smooth=smooth, vertices_close=v1, normals_close=n1, uvs=uvs))
        n_tris += len(t)
        shapes[f"object '{ob.name}'"][1] += len(t)
    if geometry and n_tris == 0:
        raise ExportError(f"scene '{scene.name}' has nothing to render: no visible mesh objects or area lights")
    materials = table.materials or []
    from .materials import default_material
    if not materials:
        materials = [default_material()]
    _note_objects(report, shapes, geometry)
    background = export_world(scene.world, report)
    if scene.world is not None:
        report.became(f"world '{scene.world.name}'", f"constant background {_rgb3(background)}")
    from ...tracer import __version__ as tracer_version
    import bpy
    meta = {
        "source": "blender",
        "blender_version": bpy.app.version_string,
        "blend_file": os.path.basename(bpy.data.filepath),
        "scene": scene.name,
        "frame": int(scene.frame_current),
        "exporter_warnings": list(report.warnings),
        "export_report": report.lines(),
        "tracer_version": tracer_version,
    }
    result_scene = Scene(camera=camera, materials=materials, meshes=meshes, lights=lights,
                         textures=list(table.textures.textures),
                         background=background, render=dict(settings or {}), meta=meta,
                         source=f"blender scene '{scene.name}'")
    return ExportResult(scene=result_scene, warnings=list(report.warnings), seconds=time.perf_counter() - t0,
                        triangles=n_tris, stats={"objects": n_objects, "lights": len(lights),
                                                 "materials": len(materials)}, report=report.lines())


def _rgb3(c):
    return "(" + ", ".join(f"{float(x):.3g}" for x in c) + ")"


def _note_light(report, ob, lights, emitters):
    owner = f"light '{ob.name}'"
    if lights:
        report.became(owner, describe_light(lights[0]))
    elif emitters:
        _name, _v, t, radiance, camera_visible = emitters[0]
        seen = "seen by the camera" if camera_visible else "hidden from the camera"
        report.became(owner, f"{ob.data.type.lower()} light as {len(t)} emitting triangles of radiance "
                             f"{_rgb3(radiance)}, transparent, {seen}")
    else:
        report.became(owner, "skipped (no power, zero area or an unsupported type)")


def _note_objects(report, shapes, geometry):
    for owner, (count, tris, names, moving) in shapes.items():
        copies = f"{count} instances, " if count > 1 else ""
        size = f"{tris} triangles" if geometry else "mesh"
        mats = ", ".join(f"'{n}'" for n in dict.fromkeys(names))
        moves = ", moves during the shutter (motion blur)" if moving else ""
        report.became(owner, f"{copies}{size}, material{'s' if len(set(names)) > 1 else ''} {mats}{moves}")


def _shutter(scene, depsgraph, camera, report, frame_set):
    """Motion blur (Render > Motion Blur): the camera's shutter and matrices at
    open and close; returns (frames, matrices at open, at close) for the
    objects, or None when motion blur is off (:mod:`.motion`)."""
    from .camera import rigid
    from .motion import moved, motion_position, shutter_matrices
    names = [ob.name for ob in scene.objects if ob.type in GEOMETRY_TYPES or ob.type in ("LIGHT", "CAMERA")]
    motion = shutter_matrices(scene, depsgraph, names, frame_set)
    if motion is None:
        return None
    frames, at_open, at_close = motion
    cam_ob = scene.camera
    camera.shutter = frames
    what = f"shutter [{frames[0]:g}, {frames[1]:g}] frames ({motion_position(scene).lower()} on frame)"
    if cam_ob.name in at_open:
        m0, m1 = rigid(at_open[cam_ob.name]), rigid(at_close[cam_ob.name])
        camera.to_world = m0
        if moved(m0, m1):
            camera.to_world_close = m1
            what += ", moves during the shutter"
    report.became(f"camera '{cam_ob.name}'", what)
    return motion


def _moves(motion, ob) -> bool:
    """Whether ``ob`` moves during the shutter (and its Object > Motion Blur is on)."""
    from .motion import moved, object_moves
    _frames, at_open, at_close = motion
    return (ob.name in at_open and ob.name in at_close and object_moves(ob)
            and moved(at_open[ob.name], at_close[ob.name]))


def scan_depsgraph(depsgraph, scene=None) -> list:
    """Warnings and the fatal error (if any) of exporting ``depsgraph``, without geometry."""
    return scan_depsgraph_report(depsgraph, scene)[0]


def scan_depsgraph_report(depsgraph, scene=None) -> tuple:
    """(warnings and the fatal error if any, what each part became) of exporting
    ``depsgraph`` without geometry."""
    try:
        exported = export_depsgraph(depsgraph, scene=scene, geometry=False)
    except ExportError as exc:
        return [f"error: {exc}"], []
    return exported.warnings, exported.report
