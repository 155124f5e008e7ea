"""Scenes at the edges of the tracer's numerics (issue 9, items 4-8), each against
an independent value: a closed form, a theory-derived probability or a brute-force
reference.

- narrow suns: the irradiance of a plane is E cos(theta_sun) for every angular
  diameter down to 0 (a uniform disk above the horizon gives L pi sin^2 h n.axis);
- small triangles far from the origin render as the same object at the origin;
- Russian roulette at albedo 0.999 with unlimited depth gives Le / (1 - a);
- values that would overflow are refused at load, naming the file and field;
- a ray in a face of a BVH node's box hits what the triangle test hits.
"""
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

import tracer
from numba import njit  # noqa: E402
from tracer.geometry.bvh import _columns, build_bvh, intersect_bvh, ray_meets_tree, safe_inverse
from tracer.geometry.slab4 import slab4
from tracer.scene.model import Camera, Component, Light, Material, Mesh, Scene
from tracer.scene.scene_io import SceneError, load_scene, save_scene, validate_scene
from tracer.scene.scenes import look_at, quads_to_mesh
from tracer.geometry.triangle import intersect_triangle, prepare_ray
from tracer_scenes import REPO, furnace_scene, rectangle_irradiance, small_light_scene, uv_sphere

# The module holding SAFETY_DEPTH (``tracer.render`` is the function; resolving it first imports
# the module without rebinding the package attribute).
render_module = sys.modules[tracer.render.__module__]


def _mean_se(img):
    v = img[..., 0].astype(np.float64)
    return v.mean(), v.std(ddof=1) / math.sqrt(v.size)


# ---------------------------------------------------------------- item 4: narrow suns

@pytest.mark.parametrize("angle", [0.0, 1e-200, 1e-20, 1e-12, 1e-9, 2e-8, 1e-7, 1e-3, 0.1])
def test_sun_irradiance_is_continuous_down_to_zero_angle(angle):
    # A diffuse floor (albedo 0.5) under a sun 30 degrees from the zenith.  For a uniform disk
    # of radiance L and half angle h wholly above the horizon, E_plane = L n . (integral of w
    # over the cap) = L pi sin^2 h cos(30 deg) = E cos(30 deg); a delta sun gives the same.
    # Before: x1.3e24 at 1e-12 rad, x1.3e16 at 1e-8, x0.977 at 1e-7 (cos(h) rounding).
    s = small_light_scene(size=8)
    s.meshes = s.meshes[:1]
    zen = math.radians(30)
    s.lights = [Light("directional", direction=(math.sin(zen), 0, -math.cos(zen)), irradiance=(2, 2, 2),
                      angle=angle)]
    r = tracer.render(s, sampler="random", spp=4, integrator="nee", max_depth=1, rr_start_depth=0, seed=5)
    expected = 0.5 / math.pi * 2.0 * math.cos(zen)
    mean, se = _mean_se(r.image)
    assert r.nonfinite == 0
    assert abs(mean - expected) <= 4 * se + 1e-6 * expected, (angle, mean / expected, se)


def test_narrow_sun_is_a_disk_until_it_cannot_be_represented():
    # The disk's radiance E / (pi sin^2 h) stays below MAX_RADIANCE down to h ~ sqrt(E / (pi 1e30));
    # below that (and when 1 - cos h underflows) the sun is a delta light of the same irradiance.
    from tracer.kernel.lights import L_RGB, L_SUN_OMC
    from tracer.kernel.scene_arrays import flatten_scene
    s = small_light_scene(size=2)
    out = {}
    for angle in (1e-7, 1e-12, 1e-16, 1e-200):
        s.lights = [Light("directional", direction=(0, 0, -1), irradiance=(2, 2, 2), angle=angle)]
        a = flatten_scene(validate_scene(s))
        row = a.lights[-1]
        out[angle] = row[L_SUN_OMC]
        h = 0.5 * angle
        if row[L_SUN_OMC] > 0:
            # 1 - cos h = h^2 / 2 to relative O(h^2): no cancellation
            assert row[L_SUN_OMC] == pytest.approx(h * h / 2, rel=1e-12)
            assert row[L_RGB] == pytest.approx(2.0 / (math.pi * h * h), rel=1e-12)
        else:
            assert row[L_RGB] == 2.0
    assert out[1e-7] > 0 and out[1e-12] > 0 and out[1e-16] == 0 and out[1e-200] == 0


# ---------------------------------------------------------------- item 5: small and far

def _object_scene(kind, scale, offset):
    off = np.array([offset, 0.7 * offset, -0.4 * offset])
    if kind == "sphere":
        mesh = uv_sphere(scale, off)
    else:
        q = (np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], float) * scale) @ \
            np.array([[1, 0, 0], [0, 0.8, 0.6], [0, -0.6, 0.8]]) + off
        mesh = quads_to_mesh("quad", [q], 0)
    eye = off + np.array([0.3, 0.2, 4.0]) * scale
    cam = Camera(to_world=look_at(eye, off, [0, 1, 0]), width=12, height=12, film_rect=(-0.3, 0.3, -0.3, 0.3))
    sun = Light("directional", direction=(-0.5, -0.6, -0.62), irradiance=(3, 3, 3), angle=0.05)
    return Scene(camera=cam, materials=[Material("m", [Component("diffuse", (0.6, 0.6, 0.6))])], meshes=[mesh],
                 lights=[sun], background=(0.5, 0.5, 0.5), source="<far>")


@pytest.mark.parametrize("kind,scale,offset", [("sphere", 1e-3, 2e3), ("quad", 1e-4, 1e5), ("sphere", 1e-4, 1e5),
                                               ("quad", 1e5, 1e5), ("sphere", 1.0, 1e5)])
def test_small_objects_far_from_the_origin_render_as_at_the_origin(kind, scale, offset):
    # A 2 mm sphere 2 km away and a 1e-4 quad at 1e5 were dropped as degenerate.  The same
    # object and camera, moved: the same image up to rounding at silhouettes.
    ref = tracer.render(_object_scene(kind, scale, 0.0), sampler="random", spp=8, integrator="nee", seed=1)
    far = tracer.render(_object_scene(kind, scale, offset), sampler="random", spp=8, integrator="nee", seed=1)
    assert not any("degenerate" in w for w in far.warnings)
    a = ref.image.astype(np.float64)
    b = far.image.astype(np.float64)
    assert a.mean() < 0.45 or a.max() > 0.55          # the object is in the picture
    differ = np.abs(a - b).max(axis=2) > 1e-3 * np.abs(a).max()
    assert differ.mean() < 0.05, differ.mean()
    assert abs(b.mean() - a.mean()) < 0.01 * a.mean()


@pytest.mark.parametrize("scale,offset", [(1e-4, 0.0), (1e-4, 1e5), (1e-2, 1e5), (1.0, 1e5), (1e5, 1e5)])
def test_a_ray_from_one_plate_reaches_the_other_1e_3_scale_away(scale, offset):
    # Two parallel plates 2 scale wide, 1e-3 scale apart (numerics-pitfalls test 34): the upper
    # one a one-sided emitter facing down (a light object, so the camera sees the lower one),
    # the lower one diffuse (albedo 0.5).  BSDF rays from the lower plate must start below the
    # upper one: L = albedo / pi * E, E = 4 x the corner irradiance of a scale x scale
    # rectangle at height gap (the polygon form factor).  Before: 0 for a 1e-5 gap at 1e5.
    gap = 1e-3 * scale
    o = np.array([offset, offset, offset])
    sq = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], float)
    lower = quads_to_mesh("lower", [sq * scale + o], 0)
    upper = quads_to_mesh("upper", [sq[::-1] * scale + o + [0, 0, gap]], 1)
    mats = [Material("lower", [Component("diffuse", (0.5,) * 3)]),
            Material("upper", [], emission=(1, 1, 1), emission_two_sided=False, light_object=True)]
    cam = Camera(to_world=look_at(o + [0, 0, 0.5 * scale], o, [0, 1, 0]), width=4, height=4,
                 film_rect=(-1e-3, 1e-3, -1e-3, 1e-3))
    r = tracer.render(Scene(camera=cam, materials=mats, meshes=[lower, upper]), sampler="random", spp=64,
                      integrator="path", max_depth=1, rr_start_depth=0, seed=2)
    expected = 0.5 / math.pi * 4 * rectangle_irradiance(scale, scale, gap)
    mean, se = _mean_se(r.image)
    assert abs(mean - expected) < 4 * se + 1e-5 * expected, (mean / expected, se)


def test_degeneracy_is_judged_on_the_triangle_itself():
    from tracer.scene.scene_io import degenerate_triangles
    rng = np.random.default_rng(4)
    p = rng.normal(size=(200, 3, 3))
    for scale in (1e-4, 1.0, 1e5):
        for offset in (0.0, 1e5):
            q = p * scale + offset
            assert not degenerate_triangles(q[:, 0], q[:, 1], q[:, 2]).any()
    # exactly collinear (pbrt's BadCases triangle), a repeated vertex, and flatness 1e-16
    bad = np.array([[[-1113.45459, -79.049614, -56.2431908], [-1113.45459, -87.0922699, -56.2431908],
                     [-1113.45459, -79.2090149, -56.2431908]],
                    [[1, 2, 3], [1, 2, 3], [4, 5, 6]],
                    [[0, 0, 0], [1, 0, 0], [0.5, 1e-16, 0]]])
    assert degenerate_triangles(bad[:, 0], bad[:, 1], bad[:, 2]).all()


# ---------------------------------------------------------------- item 6: Russian roulette

def test_russian_roulette_is_unbiased_at_albedo_0999():
    # Closed diffuse furnace, albedo a = 0.999, emission 0.5: L = 0.5 / (1 - a) = 500 (P36).
    # The path estimator gives 0.5 x (number of vertices), geometric with mean 1000.
    # Before: the cut at 1024 bounces gave 319.9 +- 2.8 (z = -64) with 1464 of 4096 paths cut.
    r = tracer.render(furnace_scene(0.999, 0.5, size=16), sampler="random", spp=16, integrator="path", seed=3)
    mean, se = _mean_se(r.image)
    assert abs(mean - 500.0) < 4 * se, (mean, se)
    assert se < 10.0
    assert r.truncated_paths == 0 and r.params["truncated_paths"] == 0


def test_capped_roulette_is_unbiased_and_bounds_the_path_length(monkeypatch):
    # From bounce D on the survival probability is capped at 1 - 1/D (an unbiased change).
    # Albedo 0.8, D = 4: cap 0.75 < 0.8 binds, the second moment ratio a^2 / 0.75 < 1 keeps
    # the variance finite; L = 1 / (1 - 0.8) = 5.
    monkeypatch.setattr(render_module, "RR_CAP_DEPTH", 4)
    r = tracer.render(furnace_scene(0.8, 1.0, size=16), sampler="random", spp=32, integrator="path", seed=4)
    mean, se = _mean_se(r.image)
    assert abs(mean - 5.0) < 4 * se, (mean, se)
    # Albedo 1 (no finite solution): paths still end, after D + 1 / (1 - (1 - 1/D)) = 2 D bounces
    # on average (geometric beyond D); here D = 64, 256 paths, 1 ray per bounce.
    monkeypatch.setattr(render_module, "RR_CAP_DEPTH", 64)
    r = tracer.render(furnace_scene(1.0, 0.0, size=8), sampler="random", spp=4, integrator="path", seed=4)
    per_path = r.rays / r.samples
    sd = 64 / math.sqrt(r.samples)
    assert abs(per_path - (64 + 64 + 1)) < 5 * sd, per_path
    assert r.truncated_paths == 0


def test_paths_cut_at_the_safety_depth_are_counted_and_reported(monkeypatch):
    # With the hard limit lowered to 8 bounces, a path at albedo 0.9 reaches it with
    # probability 0.9^8 under the lecture's roulette (rr_threshold=1: survival a per bounce,
    # throughput renormalised to 1).
    monkeypatch.setattr(render_module, "SAFETY_DEPTH", 8)
    r = tracer.render(furnace_scene(0.9, 1.0, size=16), sampler="random", spp=16, integrator="path", seed=2,
                      rr_threshold=1.0)
    p = 0.9 ** 8
    frac = r.truncated_paths / r.samples
    assert abs(frac - p) < 4 * math.sqrt(p * (1 - p) / r.samples), frac
    assert r.params["truncated_paths"] == r.truncated_paths
    assert any("cut at the safety depth of 8 bounces" in w for w in r.warnings)


# ---------------------------------------------------------------- item 7: overflowing values

def _scene_file(tmp_path):
    return save_scene(tracer.cornell_box(8, 8), tmp_path / "box.json")


def _scale_to_world(d, k):
    m = np.array(d["camera"]["to_world"])
    m[:3, :3] *= k
    d["camera"]["to_world"] = m.tolist()


def _set_emission(d, value):
    for m in d["materials"]:
        if any(m["emission"]):
            m["emission"] = [value] * 3


OVERFLOW_CASES = {
    "background": (lambda d: d.__setitem__("background", [1e39, 1e39, 1e39]), r"background\[0\]: 1e\+39 is too large"),
    "emission": (lambda d: _set_emission(d, 1e308), r"materials\[3\]\.emission\[0\]: 1e\+308 is too large"),
    "film_rect": (lambda d: d["camera"].__setitem__("film_rect", [-1e308, 1e308, -1e308, 1e308]),
                  r"camera\.film_rect\[0\]: -1e\+308 is too large"),
    "to_world": (lambda d: _scale_to_world(d, 1e200), r"camera\.to_world: value .*e\+200 .* is too large"),
    "to_world_small": (lambda d: _scale_to_world(d, 1e-200),
                       r"camera\.to_world: scale 1e-200 of the rotation/scale part is too small"),
    "intensity": (lambda d: d.__setitem__("lights", [{"type": "point", "intensity": [1e31, 0, 0],
                                                      "position": [0, 0, 1]}]),
                  r"lights\[0\]\.intensity\[0\]: 1e\+31 is too large"),
    "position": (lambda d: d.__setitem__("lights", [{"type": "point", "position": [0, 1e40, 0],
                                                     "intensity": [1, 1, 1]}]),
                 r"lights\[0\]\.position\[1\]: 1e\+40 is too large"),
    "radius": (lambda d: d.__setitem__("lights", [{"type": "point", "intensity": [1, 1, 1], "radius": 1e-20,
                                                   "position": [0, 0, 1]}]),
               r"lights\[0\]\.radius: 1e-20 is too small for intensity 1"),
    "irradiance": (lambda d: d.__setitem__("lights", [{"type": "directional", "irradiance": [0, 0, 1e300],
                                                       "direction": [0, 0, -1]}]),
                   r"lights\[0\]\.irradiance\[2\]: 1e\+300 is too large"),
}


@pytest.mark.parametrize("case", sorted(OVERFLOW_CASES))
def test_overflowing_values_are_refused_at_load(tmp_path, case):
    edit, message = OVERFLOW_CASES[case]
    path = _scene_file(tmp_path)
    doc = json.loads(path.read_text())
    edit(doc)
    path.write_text(json.dumps(doc))
    with pytest.raises(SceneError, match=message) as info:
        load_scene(path)
    assert str(path) in str(info.value)


def test_overflowing_vertices_are_refused_at_load(tmp_path):
    path = _scene_file(tmp_path)
    npz = path.with_suffix(".npz")
    data = dict(np.load(npz))
    data["mesh0_vertices"] = data["mesh0_vertices"] * 1e200
    np.savez(npz, **data)
    with pytest.raises(SceneError, match=r"box\.npz: meshes\[0\]\.vertices: value .* is too large"):
        load_scene(path)


@pytest.mark.parametrize("case", ["background", "emission", "film_rect", "to_world"])
def test_overflowing_values_end_the_cli_with_one_line(tmp_path, case):
    edit, message = OVERFLOW_CASES[case]
    path = _scene_file(tmp_path)
    doc = json.loads(path.read_text())
    edit(doc)
    path.write_text(json.dumps(doc))
    env = dict(os.environ, PYTHONPATH=str(REPO))
    p = subprocess.run([sys.executable, "-m", "tracer", "render", str(path), "-o", str(tmp_path / "x.exr")],
                       cwd=tmp_path, capture_output=True, text=True, env=env, timeout=300)
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in p.stderr, p.stderr
    assert str(path) in lines[0]
    assert __import__("re").search(message, lines[0]), lines[0]
    assert not (tmp_path / "x.exr").exists()


# ---------------------------------------------------------------- item 8: slab test on box faces

def _grid_quads(n=4):
    quads = [[[i, j, 0], [i + 1, j, 0], [i + 1, j + 1, 0], [i, j + 1, 0]] for i in range(n) for j in range(n)]
    tri = []
    for q in np.array(quads, float):
        tri += [np.concatenate([q[0], q[1], q[2]]), np.concatenate([q[0], q[2], q[3]])]
    return np.array(tri)


def _bvh(tri):
    order, nb, ni, depth = build_bvh(tri)
    return np.ascontiguousarray(tri[order]), nb, ni, np.empty(depth + 2, np.int64)


def _brute_force(tri, o, d):
    ray = prepare_ray(o, d)
    ts = [intersect_triangle(tri, i, *ray, math.inf)[0] for i in range(len(tri))]
    ts = [t for t in ts if t > 0]
    return min(ts) if ts else -1.0


def _rays_on_faces():
    """Rays straight down through the grid lines (x or y an integer: the faces of every
    node's box), rays with -0.0 components, and rays in the planes x = k or y = k."""
    rays = []
    for a in np.arange(0, 4.01, 0.5):
        for b in np.arange(0, 4.01, 0.5):
            rays.append(((a, b, 1.0), (0.0, 0.0, -1.0)))
            rays.append(((a, b, 1.0), (-0.0, -0.0, -1.0)))
    for k in range(5):
        for slope in (0.3, 0.6, 1.7):
            rays.append(((-1.0, float(k), slope * 2.5), (1.0, 0.0, -slope)))      # in the plane y = k
            rays.append(((float(k), 5.0, slope * 3.0), (-0.0, -1.0, -slope)))     # in the plane x = k
            rays.append(((float(k), -1.0, slope * 1.5), (0.0, 1.0, -slope)))
    return rays


def test_rays_on_box_faces_hit_what_the_triangle_test_hits():
    # Before: a ray straight down through x = 4 or y = 4 (the max faces) missed every triangle
    # there while the triangle test hit (the far slab distance of a zero direction component
    # was (max - o) * 1e300 = 0).
    tri = _grid_quads()
    tv, nb, ni, stack = _bvh(tri)
    hits = 0
    for o, d in _rays_on_faces():
        d = np.array(d) / np.linalg.norm(d)
        d = tuple(float(x) if x != 0 else x for x in d)
        expect = _brute_force(tv, o, d)
        got, t, *_ = intersect_bvh(o, d, 0.0, math.inf, -1, False, 0, tv, nb, ni, stack)
        assert (got >= 0) == (expect > 0), (o, d, expect)
        if got >= 0:
            hits += 1
            assert t == pytest.approx(expect, rel=1e-12)
            assert ray_meets_tree(o, d, math.inf, nb, 0)
    assert hits > 100


def _wide_node(*boxes):
    """One wide node (1, 24) with the (min xyz, max xyz) ``boxes`` in its first lanes, the rest empty."""
    nb = np.empty((1, 24))
    nb[0, :12], nb[0, 12:] = np.inf, -np.inf
    for j, b in enumerate(boxes):
        for a in range(3):
            nb[0, 4 * a + j], nb[0, 12 + 4 * a + j] = b[a], b[3 + a]
    return nb


def test_ray_meets_tree_is_inclusive_and_exclusive_where_it_must_be():
    nb = _wide_node([0.0, 0.0, 0.0, 1.0, 1.0, 0.0])          # a flat box: the unit square at z = 0
    down = (0.0, 0.0, -1.0)
    for x, y in ((0, 0), (1, 1), (1, 0.5), (0.5, 1), (0, 0.5), (0.5, 0.5)):
        assert ray_meets_tree((float(x), float(y), 1.0), down, math.inf, nb, 0)
    for x, y in ((1 + 1e-12, 0.5), (-1e-12, 0.5), (0.5, 1.0000001)):
        assert not ray_meets_tree((x, y, 1.0), down, math.inf, nb, 0)
    # a ray in the plane of the flat box crossing it, and one parallel to it above it
    assert ray_meets_tree((-1.0, 0.5, 0.0), (1.0, 0.0, 0.0), math.inf, nb, 0)
    assert not ray_meets_tree((-1.0, 0.5, 1e-9), (1.0, 0.0, 0.0), math.inf, nb, 0)
    # t_max before the box
    assert not ray_meets_tree((0.5, 0.5, 1.0), down, 0.5, nb, 0)
    # an empty node (every lane empty) meets nothing, from anywhere
    assert not ray_meets_tree((0.5, 0.5, 0.0), down, math.inf, _wide_node(), 0)


def _slab_reference(o, d, t_max, box):
    """The scalar slab test, written out here: (entry t0, hit), NaN distances ignored."""
    t0, t1 = 0.0, t_max
    for a in range(3):
        inv = math.copysign(math.inf, d[a]) if d[a] == 0 else 1.0 / d[a]
        with np.errstate(invalid="ignore"):
            near = (np.float64(box[a]) - o[a]) * inv
            far = (np.float64(box[3 + a]) - o[a]) * inv
        if inv < 0:
            near, far = far, near
        t0 = near if near > t0 else t0
        t1 = far if far < t1 else t1
    return t0, t0 <= t1 * 1.0000000000004


@njit(cache=True)
def _entries(nb, o, d, t_max):
    inv = (safe_inverse(d[0]), safe_inverse(d[1]), safe_inverse(d[2]))
    n0, n1, n2, f0, f1, f2 = _columns(inv[0], inv[1], inv[2])
    return slab4(nb, 0, n0, n1, n2, f0, f1, f2, o[0], o[1], o[2], inv[0], inv[1], inv[2], 0.0, t_max)


def test_four_lane_slab_test_agrees_with_the_scalar_one_box_by_box():
    # Random boxes (some flat, some sharing the ray origin's coordinates) and rays (some with
    # zero components, some lying in box faces): every lane of the vector test agrees with
    # the scalar test applied to that box alone.
    rng = np.random.default_rng(11)
    grid = np.arange(-2.0, 2.5, 0.5)
    checked = hits = 0
    for _ in range(400):
        boxes = []
        for _ in range(4):
            lo, hi = np.sort(rng.choice(grid, (2, 3)), axis=0)
            boxes.append(np.concatenate([lo, hi]))
        o = tuple(float(x) for x in rng.choice(grid, 3))
        d = rng.normal(size=3)
        d[rng.random(3) < 0.3] = 0.0
        if not d.any():
            d[0] = -1.0
        d = tuple(float(x) for x in d / np.linalg.norm(d))
        nb = _wide_node(*boxes)
        entries = _entries(nb, o, d, math.inf)
        for j, box in enumerate(boxes):
            t0, expect = _slab_reference(o, d, math.inf, box)
            assert (entries[j] < math.inf) == expect, (o, d, box)
            if expect:
                assert entries[j] == t0            # the same operations: bit for bit
            checked += 1
            hits += expect
        assert ray_meets_tree(o, d, math.inf, nb, 0) == any(_slab_reference(o, d, math.inf, b)[1] for b in boxes)
    assert checked == 1600 and 200 < hits < 1400


def test_pbrt_bad_case_triangle_misses_through_the_bvh():
    # pbrt-v4 Triangle.BadCases: a zero-area (collinear) triangle crossed by the ray must miss
    # (numerics-pitfalls test 32), through the tree as through the triangle test.
    tri = np.array([[-1113.45459, -79.049614, -56.2431908, -1113.45459, -87.0922699, -56.2431908,
                     -1113.45459, -79.2090149, -56.2431908]])
    tv, nb, ni, stack = _bvh(tri)
    o = (-1081.47925, 99.9999542, 87.7701111)
    d = np.array([-32.1072998, -183.355865, -144.607635])
    d = tuple(d / np.linalg.norm(d))
    hit, *_ = intersect_bvh(o, d, 0.0, math.inf, -1, False, 0, tv, nb, ni, stack)
    assert hit < 0
