"""bpy -> tracer Scene export, checked against Blender's own numbers."""
from __future__ import annotations

import math

import bpy
import numpy as np
import pytest
from bpy_extras.object_utils import world_to_camera_view
from mathutils import Vector

import scene_builders as sb
from sampling_lab.addon.export import ExportError, export_depsgraph
from sampling_lab.tracer.scene.scene_io import validate_scene


def export():
    result = export_depsgraph(bpy.context.evaluated_depsgraph_get(), scene=bpy.context.scene)
    validate_scene(result.scene)
    return result


def mesh_named(result, name):
    (m,) = [m for m in result.scene.meshes if m.name == name]
    return m


@pytest.fixture
def cam_scene(empty_scene):
    sb.add_camera(location=(0, -6, 1))
    sb.set_resolution(64, 48)
    return empty_scene


# ----------------------------------------------------------------------------- meshes

def test_mesh_world_space_vertices_and_triangles(cam_scene):
    ob = sb.add_box("Box", (-1, -1, -1), (1, 1, 1))
    ob.location = (0.5, 2.0, -1.0)
    ob.rotation_euler = (0.3, 0.2, 1.1)
    ob.scale = (2.0, 1.0, 0.5)
    bpy.context.view_layer.update()
    r = export()
    m = mesh_named(r, "Box")
    assert m.triangles.shape == (12, 3)
    M = np.array(ob.matrix_world)
    local = np.array([v.co for v in ob.data.vertices])
    expect = local @ M[:3, :3].T + M[:3, 3]
    np.testing.assert_allclose(m.vertices, expect, atol=1e-5)
    # flat shading: no normals; geometric normals point outwards (winding kept)
    assert m.normals is None
    centre = expect.mean(axis=0)
    p0, p1, p2 = (m.vertices[m.triangles[:, i]] for i in range(3))
    outward = np.einsum("ij,ij->i", np.cross(p1 - p0, p2 - p0), (p0 + p1 + p2) / 3 - centre)
    assert np.all(outward > 0)


def test_mirrored_object_keeps_outward_winding(cam_scene):
    ob = sb.add_box("Box", (-1, -1, -1), (1, 1, 1))
    ob.scale = (-1.0, 1.0, 1.0)
    bpy.context.view_layer.update()
    m = mesh_named(export(), "Box")
    p0, p1, p2 = (m.vertices[m.triangles[:, i]] for i in range(3))
    outward = np.einsum("ij,ij->i", np.cross(p1 - p0, p2 - p0), (p0 + p1 + p2) / 3)
    assert np.all(outward > 0)


def test_smooth_sphere_has_radial_unit_normals(cam_scene):
    bpy.ops.mesh.primitive_uv_sphere_add(radius=2.0, location=(1, 2, 3))
    bpy.ops.object.shade_smooth()
    m = mesh_named(export(), "Sphere")
    assert m.normals is not None and m.smooth.all()
    radial = (m.vertices - np.array([1, 2, 3])) / 2.0
    np.testing.assert_allclose(np.linalg.norm(m.normals, axis=1), 1.0, atol=1e-6)
    assert np.min(np.einsum("ij,ij->i", m.normals, radial)) > 0.999


def test_sharp_edges_give_corner_normals(cam_scene):
    bpy.ops.mesh.primitive_cylinder_add(vertices=16)
    ob = bpy.context.active_object
    bpy.ops.object.shade_auto_smooth(angle=math.radians(30))   # caps sharp, sides smooth
    bpy.context.view_layer.update()
    m = mesh_named(export(), ob.name)
    assert m.normals is not None
    caps = np.abs(m.normals[:, 2]) > 0.999
    sides = np.abs(m.normals[:, 2]) < 1e-6
    assert caps.any() and sides.any() and np.all(caps | sides)


def test_modifiers_and_instances_are_applied(cam_scene):
    ob = sb.add_box("Box", (-0.5, -0.5, -0.5), (0.5, 0.5, 0.5))
    mod = ob.modifiers.new("Array", "ARRAY")
    mod.count = 3
    coll = bpy.data.collections.new("Inst")
    sb.add_box("Small", (0, 0, 0), (0.1, 0.1, 0.1))
    small = bpy.data.objects["Small"]
    bpy.context.scene.collection.objects.unlink(small)
    coll.objects.link(small)
    for k in range(4):
        e = bpy.data.objects.new(f"Empty{k}", None)
        e.instance_type = "COLLECTION"
        e.instance_collection = coll
        e.location = (k, 5, 0)
        bpy.context.scene.collection.objects.link(e)
    hidden = sb.add_box("Hidden", (0, 0, 0), (1, 1, 1))
    hidden.hide_render = True
    bpy.context.view_layer.update()
    r = export()
    assert mesh_named(r, "Box").triangles.shape == (36, 3)
    smalls = [m for m in r.scene.meshes if m.name == "Small"]
    assert len(smalls) == 4
    np.testing.assert_allclose(sorted(m.vertices[:, 0].min() for m in smalls), [0, 1, 2, 3], atol=1e-6)
    assert not [m for m in r.scene.meshes if m.name == "Hidden"]
    assert r.triangles == 36 + 4 * 12


def test_material_slots_map_to_scene_materials(cam_scene):
    red = sb.new_material("Red", color=(1, 0, 0))
    blue = sb.new_material("Blue", color=(0, 0, 1))
    ob = sb.add_box("Box", (-1, -1, -1), (1, 1, 1), red)
    ob.data.materials.append(blue)
    ob.data.polygons[2].material_index = 1
    ob.data.polygons[4].material_index = 7         # out of range -> last slot, as Blender
    r = export()
    names = [r.scene.materials[i].name for i in mesh_named(r, "Box").material_ids]
    poly = [t.polygon_index for t in ob.data.loop_triangles]
    expect = ["Blue" if p in (2, 4) else "Red" for p in poly]
    assert names == expect
    assert r.scene.materials[r.scene.materials.index(next(m for m in r.scene.materials if m.name == "Red"))] \
        .components[0].color == (1.0, 0.0, 0.0)


# ----------------------------------------------------------------------------- materials

def _material_of(r, name):
    return next(m for m in r.scene.materials if m.name == name)


def test_node_materials(cam_scene):
    mats = {
        "Diff": sb.new_material("Diff", "diffuse", (0.2, 0.4, 0.6)),
        "Gloss": sb.new_material("Gloss", "glossy", (0.9, 0.8, 0.7), Roughness=0.3),
        "Glass": sb.new_material("Glass", "glass", (1, 1, 1), IOR=1.33),
        "Emit": sb.new_material("Emit", "emission", (1.0, 0.5, 0.25), Strength=4.0),
        "Metal": sb.new_material("Metal", "principled", (0.9, 0.6, 0.3), Metallic=1.0, Roughness=0.2),
        "Frost": sb.new_material("Frost", "glass", (0.9, 1, 1), IOR=1.5, Roughness=0.4),
        "PGlass": sb.new_material("PGlass", "principled", (0.81, 1, 0.64), IOR=1.45, Roughness=0.25,
                                  **{"Transmission Weight": 1.0, "distribution": "GGX"}),
    }
    for i, mat in enumerate(mats.values()):
        sb.add_box(f"Ob{i}", (i, 0, 0), (i + 0.5, 0.5, 0.5), mat)
    r = export()
    d = _material_of(r, "Diff").components
    assert [(c.type, c.color, c.weight) for c in d] == [("diffuse", pytest.approx((0.2, 0.4, 0.6)), 1.0)]
    (g,) = _material_of(r, "Gloss").components
    assert (g.type, g.fresnel, g.roughness) == ("conductor", "none", pytest.approx(0.3))
    (gl,) = _material_of(r, "Glass").components
    assert (gl.type, gl.ior, gl.roughness) == ("dielectric", pytest.approx(1.33), 0.0)
    (fr,) = _material_of(r, "Frost").components          # Glass BSDF roughness -> rough dielectric
    assert (fr.type, fr.ior, fr.roughness, fr.color) == ("dielectric", pytest.approx(1.5), pytest.approx(0.4),
                                                         pytest.approx((0.9, 1, 1)))
    assert fr.reflection_color is None                   # Glass BSDF: Color tints reflection and refraction
    (pg,) = _material_of(r, "PGlass").components         # Principled transmission roughness likewise
    assert (pg.type, pg.ior, pg.roughness) == ("dielectric", pytest.approx(1.45), pytest.approx(0.25))
    # Cycles' Principled v2: refraction tinted by sqrt(Base Color) (Base Color after two interfaces),
    # reflection untinted.
    assert pg.color == pytest.approx((0.9, 1.0, 0.8)) and pg.reflection_color == (1.0, 1.0, 1.0)
    e = _material_of(r, "Emit")
    assert e.components == [] and e.emission == pytest.approx((4.0, 2.0, 1.0)) and e.emission_two_sided
    (mt,) = _material_of(r, "Metal").components
    assert (mt.type, mt.fresnel, mt.color, mt.roughness) == ("conductor", "schlick",
                                                             pytest.approx((0.9, 0.6, 0.3)), pytest.approx(0.2))
    assert r.warnings == []


def test_principled_dielectric_split_is_energy_matched(cam_scene):
    mat = sb.new_material("Plastic", "principled", (0.5, 0.5, 0.5), IOR=1.5, Roughness=0.4)
    sb.add_box("Ob", (0, 0, 0), (1, 1, 1), mat)
    comps = _material_of(export(), "Plastic").components
    spec = next(c for c in comps if c.type == "conductor")
    diff = next(c for c in comps if c.type == "diffuse")
    f0 = ((1.5 - 1) / 2.5) ** 2            # Specular IOR Level 0.5 -> F0 of the IOR
    f_avg = f0 + (1 - f0) / 21
    assert spec.weight == pytest.approx(f_avg) and spec.color[0] * spec.weight == pytest.approx(f0)
    assert diff.weight == pytest.approx(1 - f_avg) and diff.color == pytest.approx((0.5, 0.5, 0.5))


def test_mix_shader_weights(cam_scene):
    mat = bpy.data.materials.new("Mix")
    sb.enable_nodes(mat)
    nt = mat.node_tree
    nt.nodes.clear()
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    mix = nt.nodes.new("ShaderNodeMixShader")
    mix.inputs["Fac"].default_value = 0.25
    a = nt.nodes.new("ShaderNodeBsdfDiffuse")
    b = nt.nodes.new("ShaderNodeBsdfGlossy")
    nt.links.new(a.outputs[0], mix.inputs[1])
    nt.links.new(b.outputs[0], mix.inputs[2])
    nt.links.new(mix.outputs[0], out.inputs["Surface"])
    sb.add_box("Ob", (0, 0, 0), (1, 1, 1), mat)
    comps = {c.type: c.weight for c in _material_of(export(), "Mix").components}
    assert comps == {"diffuse": pytest.approx(0.75), "conductor": pytest.approx(0.25)}


def test_unsupported_nodes_fall_back_with_one_warning_each(cam_scene):
    mat = bpy.data.materials.new("Tex")
    sb.enable_nodes(mat)
    nt = mat.node_tree
    bsdf = nt.nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (0.3, 0.3, 0.3, 1)
    tex = nt.nodes.new("ShaderNodeTexNoise")
    nt.links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])
    toon = bpy.data.materials.new("Toon")
    sb.enable_nodes(toon)
    tt = toon.node_tree
    tt.nodes.clear()
    node = tt.nodes.new("ShaderNodeBsdfToon")
    tt.links.new(node.outputs[0], tt.nodes.new("ShaderNodeOutputMaterial").inputs["Surface"])
    for i in range(3):   # three objects share each material: still one warning per material
        sb.add_box(f"A{i}", (i, 0, 0), (i + 0.5, 1, 1), mat)
        sb.add_box(f"B{i}", (i, 2, 0), (i + 0.5, 3, 1), toon)
    r = export()
    assert r.warnings == [
        "material 'Tex': input 'Base Color' of 'Principled BSDF' is driven by 'Noise Texture': "
        "its constant value is used (of textures, only Image and Checker Texture are modelled)",
        "material 'Toon': node 'Toon BSDF' (Toon BSDF) is not supported: replaced by a grey diffuse (albedo 0.8)",
    ]
    (c,) = [c for c in _material_of(r, "Toon").components]
    assert (c.type, c.color) == ("diffuse", (0.8, 0.8, 0.8))
    assert r.scene.meta["exporter_warnings"] == r.warnings


# ----------------------------------------------------------------------------- lights and world

def test_point_spot_sun_conversions(cam_scene):
    sb.add_box("Floor", (-5, -5, -1), (5, 5, -0.9))
    sb.add_light("P", "POINT", 100.0, (1, 2, 3), shadow_soft_size=0.0, color=(1, 0.5, 0.25))
    sb.add_light("S", "SPOT", 50.0, (0, 0, 4), rotation=(0.5, 0, 0), shadow_soft_size=0.0,
                 spot_size=math.radians(60), spot_blend=0.3)
    sun = sb.add_light("Sun", "SUN", 3.0, (0, 0, 10), rotation=(0.4, 0.1, 0), angle=math.radians(2))
    bpy.context.view_layer.update()
    lights = {light.name: light for light in export().scene.lights}
    p = lights["P"]
    assert p.type == "point" and p.position == pytest.approx((1, 2, 3))
    assert p.intensity == pytest.approx(tuple(100 / (4 * math.pi) * c for c in (1, 0.5, 0.25)))
    s = lights["S"]
    assert s.type == "spot" and s.cone_angle == pytest.approx(math.radians(30)) and s.blend == pytest.approx(0.3)
    assert s.intensity == pytest.approx((50 / (4 * math.pi),) * 3)
    axis = -np.array(sun.matrix_world)[:3, 2]
    d = lights["Sun"]
    assert d.type == "directional" and d.irradiance == pytest.approx((3, 3, 3))
    assert d.direction == pytest.approx(tuple(axis)) and d.angle == pytest.approx(math.radians(2))
    np.testing.assert_allclose(s.direction, -np.array(bpy.data.objects["S"].matrix_world)[:3, 2], atol=1e-6)


@pytest.mark.parametrize("shape,size,size_y,area", [
    ("SQUARE", 2.0, None, 4.0 * 1.5 * 0.5),
    ("RECTANGLE", 2.0, 1.0, 2.0 * 1.5 * 0.5),
    ("DISK", 2.0, None, None),
])
def test_area_light_becomes_one_sided_emitter(cam_scene, shape, size, size_y, area):
    sb.add_box("Floor", (-5, -5, -1), (5, 5, -0.9))
    kw = {"shape": shape, "size": size}
    if size_y:
        kw["size_y"] = size_y
    ob = sb.add_light("A", "AREA", 200.0, (0, 0, 3), rotation=(0.2, 0.3, 0), **kw)
    ob.scale = (1.5, 0.5, 1.0)
    bpy.context.view_layer.update()
    r = export()
    m = mesh_named(r, "light 'A'")
    mat = r.scene.materials[int(m.material_ids[0])]
    p0, p1, p2 = (m.vertices[m.triangles[:, i]] for i in range(3))
    cross = np.cross(p1 - p0, p2 - p0)
    mesh_area = 0.5 * np.linalg.norm(cross, axis=1).sum()
    if area is not None:
        assert mesh_area == pytest.approx(area)
    else:   # a 32-gon of the ellipse with diameters 2*1.5 and 2*0.5
        exact = math.pi * 1.5 * 0.5
        assert mesh_area == pytest.approx(exact * 32 / (2 * math.pi) * math.sin(2 * math.pi / 32))
    assert not mat.emission_two_sided and mat.components == []
    assert mat.emission == pytest.approx((200 / (math.pi * mesh_area),) * 3)
    facing = -np.array(ob.matrix_world)[:3, 2]
    assert np.all(cross @ facing > 0)
    # A light object, hidden from the camera like Blender's default for lights.
    assert (mat.light_object, mat.camera_visible) == (True, False)
    assert r.warnings == []
    ob.visible_camera = True
    ob.visible_glossy = False
    r = export()
    mat = r.scene.materials[int(mesh_named(r, "light 'A'").material_ids[0])]
    assert (mat.light_object, mat.camera_visible) == (True, True)
    assert r.warnings == ["light 'A': Visibility > Glossy off ignored: bounce rays see the light"]


@pytest.mark.parametrize("kind", ["POINT", "SPOT"])
def test_light_with_radius_and_soft_falloff_is_a_facing_disk(cam_scene, kind):
    sb.add_box("Floor", (-5, -5, -1), (5, 5, -0.9))
    ob = sb.add_light("P", kind, 100.0, (0, 0, 2), shadow_soft_size=0.25)
    assert ob.data.use_soft_falloff                       # Blender's default
    r = export()
    (light,) = r.scene.lights
    assert (light.type, light.radius, light.camera_visible) == (kind.lower(), pytest.approx(0.25), False)
    assert light.intensity == pytest.approx((100.0 / (4 * math.pi),) * 3)
    assert not any(m.name == "light 'P'" for m in r.scene.meshes) and r.warnings == []
    ob.visible_camera = True
    assert export().scene.lights[0].camera_visible is True


def test_only_a_light_node_tree_that_changes_the_light_is_reported(cam_scene):
    """Blender 5.1+ gives every light (and every light of an old file) the default tree
    white Emission 1 -> Light Output: it changes nothing, so no warning; other trees are ignored, warned."""
    sb.add_box("Floor", (-5, -5, -1), (5, 5, -0.9))
    light = sb.add_light("P", "POINT", 100.0, (0, 0, 2)).data
    if light.node_tree is None:
        light.use_nodes = True                 # before 5.1: the same default tree, made on request
    assert sorted(n.bl_idname for n in light.node_tree.nodes) == ["ShaderNodeEmission", "ShaderNodeOutputLight"]
    assert export().warnings == []
    light.node_tree.nodes["Emission"].inputs["Strength"].default_value = 3.0
    assert export().warnings == ["light 'P': light node tree ignored"]


def test_point_light_with_radius_without_soft_falloff_is_a_sphere_of_equal_power(cam_scene):
    sb.add_box("Floor", (-5, -5, -1), (5, 5, -0.9))
    sb.add_light("P", "POINT", 100.0, (0, 0, 2), shadow_soft_size=0.25).data.use_soft_falloff = False
    r = export()
    m = mesh_named(r, "light 'P'")
    np.testing.assert_allclose(np.linalg.norm(m.vertices - (0, 0, 2), axis=1), 0.25, rtol=1e-9)
    p0, p1, p2 = (m.vertices[m.triangles[:, i]] for i in range(3))
    cross = np.cross(p1 - p0, p2 - p0)
    assert np.all(np.einsum("ij,ij->i", cross, (p0 + p1 + p2) / 3 - (0, 0, 2)) > 0)     # outward
    mesh_area = 0.5 * np.linalg.norm(cross, axis=1).sum()
    mat = r.scene.materials[int(m.material_ids[0])]
    # one-sided Lambertian emitter: power = pi * L * A
    assert math.pi * mat.emission[0] * mesh_area == pytest.approx(100.0)
    assert (mat.light_object, mat.camera_visible, mat.emission_two_sided) == (True, False, False)


def test_world_background(cam_scene):
    sb.add_box("Floor", (-5, -5, -1), (5, 5, -0.9))
    sb.set_world((0.2, 0.4, 0.8), 2.5)
    assert export().scene.background == pytest.approx((0.5, 1.0, 2.0))


def test_export_report_says_what_each_part_became_and_marks_the_approximated(cam_scene):
    """Issue 29, item 6: one line per object, light, material and the world; the parts the
    exporter approximated (Multiscatter GGX glass rendered with single-scattering GGX) are marked
    with their warning count."""
    red = sb.new_material("Red", color=(0.8, 0.1, 0.1))
    glass = sb.new_material("Frosted", "glass", (1, 1, 1), IOR=1.45, Roughness=0.3, distribution="MULTI_GGX")
    sb.add_box("Floor", (-5, -5, -1), (5, 5, -0.9), red)
    sb.add_box("Cube", (-0.5, -0.5, -0.5), (0.5, 0.5, 0.5), glass)
    sb.add_light("Lamp", "POINT", 4 * math.pi * 10.0, (0, 0, 3)).data.shadow_soft_size = 0.0
    sb.add_light("Panel", "AREA", 50.0, (0, 0, 2.5), size=1.0)
    sb.set_world((0.2, 0.4, 0.8), 2.5)
    result = export()
    lines = result.report
    assert lines == result.scene.meta["export_report"]
    assert lines == [
        "object 'Floor': 12 triangles, material 'Red'",
        "object 'Cube': 12 triangles, material 'Frosted'",
        "light 'Lamp': point light, intensity (10, 10, 10) W/sr (delta)",
        "light 'Panel': area light as 2 emitting triangles of radiance "
        f"({50 / (math.pi * 1.0):.3g}, {50 / (math.pi * 1.0):.3g}, {50 / (math.pi * 1.0):.3g}), transparent, "
        "hidden from the camera",
        "material 'Red': diffuse (0.8, 0.1, 0.1)",
        "material 'Frosted': GGX glass roughness 0.3 IOR 1.45 -- approximated (1 warning)",
        "world 'World': constant background (0.5, 1, 2)",
    ]
    assert any(w.startswith("material 'Frosted': ") and "single-scattering GGX" in w for w in result.warnings)


# ----------------------------------------------------------------------------- camera

def _project(cam, p):
    q = np.linalg.inv(cam.to_world) @ np.array([*p, 1.0])
    x, y = q[0] / -q[2], q[1] / -q[2]
    x0, x1, y0, y1 = cam.film_rect
    return (x - x0) / (x1 - x0), (y - y0) / (y1 - y0)


@pytest.mark.parametrize("fit,res,shift,aspect", [
    ("AUTO", (64, 48), (0.0, 0.0), (1, 1)),
    ("AUTO", (48, 64), (0.1, -0.2), (1, 1)),
    ("HORIZONTAL", (48, 64), (0.0, 0.3), (1, 1)),
    ("VERTICAL", (64, 48), (-0.25, 0.05), (1, 1)),
    ("AUTO", (64, 48), (0.1, 0.1), (2, 1)),
])
def test_film_rect_matches_blender_projection(empty_scene, fit, res, shift, aspect):
    cam_ob = sb.add_camera(location=(1, -7, 2), rotation=(1.3, 0.1, 0.2), lens=35.0, sensor_fit=fit,
                           sensor_width=36.0, sensor_height=20.0, shift_x=shift[0], shift_y=shift[1])
    sb.set_resolution(*res, percentage=50)
    scene = empty_scene
    scene.render.pixel_aspect_x, scene.render.pixel_aspect_y = aspect
    sb.add_box("Box", (-1, -1, -1), (1, 1, 1))
    bpy.context.view_layer.update()
    cam = export().scene.camera
    assert (cam.width, cam.height) == (res[0] // 2, res[1] // 2)
    rng = np.random.default_rng(1)
    for p in rng.uniform(-2, 2, size=(20, 3)):
        ref = world_to_camera_view(scene, cam_ob, Vector(p))
        if ref.z <= 0:
            continue
        u, v = _project(cam, p)
        assert (u, v) == pytest.approx((ref.x, ref.y), abs=1e-5)


def test_depth_of_field(empty_scene):
    cam_ob = sb.add_camera(location=(0, -6, 0), lens=80.0)
    cam_ob.data.dof.use_dof = True
    cam_ob.data.dof.aperture_fstop = 2.0
    cam_ob.data.dof.focus_distance = 4.5
    sb.add_box("Box", (-1, -1, -1), (1, 1, 1))
    cam = export().scene.camera
    assert cam.aperture_radius == pytest.approx(0.5 * 0.080 / 2.0)
    assert cam.focus_distance == pytest.approx(4.5)
    target = bpy.data.objects.new("Target", None)
    target.location = (3, -1, 0.5)        # 5 units in front along the view axis
    bpy.context.scene.collection.objects.link(target)
    cam_ob.data.dof.focus_object = target
    bpy.context.view_layer.update()
    assert export().scene.camera.focus_distance == pytest.approx(5.0)


# ----------------------------------------------------------------------------- fatal problems

def test_no_camera_is_a_clear_error(empty_scene):
    sb.add_box("Box", (-1, -1, -1), (1, 1, 1))
    with pytest.raises(ExportError, match=r"scene 'Scene' has no active camera"):
        export()


def test_empty_scene_is_a_clear_error(empty_scene):
    sb.add_camera()
    with pytest.raises(ExportError, match=r"scene 'Scene' has nothing to render"):
        export()


def test_orthographic_and_degenerate_cameras_are_clear_errors(empty_scene):
    ob = sb.add_camera()
    sb.add_box("Box", (-1, -1, -1), (1, 1, 1))
    ob.data.type = "ORTHO"
    with pytest.raises(ExportError, match=r"camera 'Camera' is ortho; .*perspective cameras only"):
        export()
    ob.data.type = "PERSP"
    ob.scale = (0, 1, 1)
    bpy.context.view_layer.update()
    with pytest.raises(ExportError, match=r"zero-length axis"):
        export()


# ----------------------------------------------------------------------------- textures

def _textured_quad(image_or_checker, **kw):
    mat = sb.texture_material("TexMat", "diffuse", image_or_checker, **kw)
    ob = sb.add_quad("TexQuad", [(-1, 0, -1), (1, 0, -1), (1, 0, 1), (-1, 0, 1)], mat)
    sb.set_uvs(ob, [(0, 0), (1, 0), (1, 1), (0, 1)])
    return ob


@pytest.mark.parametrize("colorspace", ["sRGB", "Non-Color"])
@pytest.mark.parametrize("packed", [True, False])
def test_image_texture_texels_are_blenders_pixels_in_linear(cam_scene, tmp_path, colorspace, packed):
    """The exported texels are Blender's own pixel values, linearised as Blender does
    (mathutils' OCIO sRGB -> scene linear for sRGB, untouched for Non-Color), row 0 at
    the bottom; packed and external (a PNG on disk) images alike."""
    from mathutils import Color
    rng = np.random.default_rng(4)
    px = np.ones((3, 5, 4), np.float32)
    px[:, :, :3] = rng.integers(0, 256, (3, 5, 3)) / 255.0        # exact bytes
    px[0, 0, :3] = (1.0, 0.0, 0.5)                                  # bottom-left texel
    img = sb.new_image("Pic", px, colorspace=colorspace, pack=packed)
    if not packed:
        path = tmp_path / "pic.png"
        img.filepath_raw = str(path)
        img.file_format = "PNG"
        img.save()
        bpy.data.images.remove(img)
        img = bpy.data.images.load(str(path))
        img.colorspace_settings.name = colorspace
    _textured_quad(img, interpolation="Cubic", extension="EXTEND")
    r = export()
    (tex,) = r.scene.textures
    assert (tex.type, tex.interpolation, tex.extension) == ("image", "cubic", "extend")
    stored = np.empty(5 * 3 * 4, np.float32)
    img.pixels.foreach_get(stored)
    stored = stored.reshape(3, 5, 4)[:, :, :3]
    np.testing.assert_allclose(stored, px[:, :, :3], atol=0.5 / 255)      # the bytes written
    if colorspace == "sRGB":
        want = np.array([[tuple(Color(tuple(map(float, c))).from_srgb_to_scene_linear()) for c in row]
                         for row in stored])
    else:
        want = stored
    np.testing.assert_allclose(tex.texels, want, atol=2e-4)
    np.testing.assert_allclose(tex.texels[0, 0], np.array(want[0, 0]), atol=2e-4)   # bottom row first
    (comp,) = [c for c in _material_of(r, "TexMat").components]
    assert comp.color_texture == 0
    quad = mesh_named(r, "TexQuad")
    # Each corner's UV is its position on the quad: u = (x + 1) / 2, v = (z + 1) / 2.
    corners = np.asarray(quad.vertices)[np.asarray(quad.triangles)]
    np.testing.assert_allclose(quad.uvs[..., 0], (corners[..., 0] + 1) / 2, atol=1e-6)
    np.testing.assert_allclose(quad.uvs[..., 1], (corners[..., 2] + 1) / 2, atol=1e-6)
    kind = "packed" if packed else "external"
    assert f"material 'TexMat': diffuse (0.8, 0.8, 0.8), colour: image {img.name} (Cubic, Extend, {colorspace}, " \
           f"{kind})" in r.report
    assert r.warnings == []


def test_checker_and_roughness_textures_and_warned_fallbacks(cam_scene):
    _textured_quad({"color1": (0.9, 0.1, 0.1), "color2": (0.1, 0.1, 0.9), "scale": 3.0}, uv_link=False)
    rough = sb.new_image("Rough", np.full((2, 2, 4), 0.5, np.float32), colorspace="Non-Color")
    metal = sb.texture_material("Metal", "glossy", rough, socket="Roughness", interpolation="Closest")
    sb.add_box("Box", (2, 0, 0), (3, 1, 1), metal)               # add_box: no UV map
    emit = sb.texture_material("Glow", "emission", rough)
    sb.add_box("Lamp", (-3, 0, 0), (-2, 1, 1), emit)
    r = export()
    (chk,) = [t for t in r.scene.textures if t.type == "checker"]
    (img,) = [t for t in r.scene.textures if t.type == "image"]
    assert (chk.color1, chk.color2, chk.scale) == (pytest.approx((0.9, 0.1, 0.1)), pytest.approx((0.1, 0.1, 0.9)),
                                                   3.0)
    np.testing.assert_allclose(img.texels, np.full((2, 2, 3), 0.5), atol=0.5 / 255)     # a byte image
    (c,) = _material_of(r, "Metal").components
    assert (c.type, c.roughness_texture, c.color_texture) == ("conductor", r.scene.textures.index(img), None)
    (q,) = _material_of(r, "TexMat").components
    assert q.color_texture == r.scene.textures.index(chk)
    assert _material_of(r, "Glow").emission == pytest.approx((0.8, 0.8, 0.8))    # the constant colour
    assert sorted(r.warnings) == [
        "material 'Glow': 'Image Texture' on input 'Color' of 'Emission' is not modelled there: its constant "
        "value is used",
        "material 'Metal': alpha of image 'Rough' ignored: colours as stored",       # alpha 0.5
        "material 'TexMat': 'Checker Texture' has no Vector input (Cycles: Generated coordinates): "
        "the active UV map is used",
        "object 'Box': has no UV map but a textured material: UV (0, 0) everywhere",
    ]
    assert mesh_named(r, "Lamp").uvs is None                     # an untextured material: no UVs exported
