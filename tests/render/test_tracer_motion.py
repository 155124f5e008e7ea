"""Motion blur (issue 29, item 5): moving meshes and a moving camera against
closed-form coverage fractions of the shutter, the recorded time dimension,
and scenes without motion on the static kernel."""
import math

import numpy as np
import pytest
from scipy import integrate

import tracer
from tracer.kernel.camera_motion import camera_matrix_at
from tracer.kernel.motion_arrays import camera_motion_array
from tracer.kernel.scene_arrays import flatten_scene
from tracer.scene.model import Camera, Component, Light, Material, Scene
from tracer.scene.scene_io import SceneError, load_scene, save_scene, validate_scene
from tracer.scene.scenes import look_at, quads_to_mesh
from tracer_scenes import sky_scene

# The film: 16 x 4 pixels over x in [-0.5, 0.5], y in [-0.125, 0.125] on the plane z = -1.
W, H = 16, 4
FILM = (-0.5, 0.5, -0.125, 0.125)
# The quad: x in [X0, X1] at shutter open, moved by V along +x at close; at depth 1,
# where film x = world x.
X0, X1, V = -0.2, 0.1, 0.4


def pixel_film_x(x):
    pw = (FILM[1] - FILM[0]) / W
    return FILM[0] + x * pw, FILM[0] + (x + 1) * pw


def covered_time(fx):
    """Length of the set of s in [0, 1] at which the moving quad covers film x = fx."""
    lo = max(0.0, (fx - X1) / V)
    hi = min(1.0, (fx - X0) / V)
    return max(0.0, hi - lo)


def expected_escape(x):
    """Exact fraction of (pixel position, time) at which a camera ray of column x
    misses the quad: 1 - the mean over the pixel of the covered time."""
    a, b = pixel_film_x(x)
    kinks = [k for k in (X0, X1, X0 + V, X1 + V) if a < k < b]
    covered, _err = integrate.quad(covered_time, a, b, points=kinks or None, epsabs=1e-13, epsrel=1e-13)
    return 1.0 - covered / (b - a)


def moving_quad_scene(shutter=(0.0, 1.0), move=True):
    quad = quads_to_mesh("quad", [[[X0, -1, -1], [X1, -1, -1], [X1, 1, -1], [X0, 1, -1]]], 0)
    if move:
        quad.vertices_close = quad.vertices + [V, 0.0, 0.0]
    cam = Camera(to_world=np.eye(4), width=W, height=H, film_rect=FILM, shutter=shutter)
    return Scene(camera=cam, materials=[Material("black", [Component("diffuse", (0.0, 0.0, 0.0))])],
                 meshes=[quad], background=(1.0, 1.0, 1.0), source="<moving quad>")


def test_moving_quad_covers_each_pixel_for_its_closed_form_fraction_of_the_shutter():
    # Black quad over a white sky: a pixel's value is the fraction of (position, time)
    # at which its camera ray escapes.  iid samples: the standard error is sqrt(p (1 - p) / n).
    n = 1024
    r = tracer.render(moving_quad_scene(), sampler="random", spp=n, integrator="path", max_depth=0, seed=3)
    img = r.image[..., 0].astype(np.float64)
    want = np.array([expected_escape(x) for x in range(W)])
    assert 0.0 < want.min() < 0.5 and want.max() == 1.0          # the sweep is partial in some columns
    se = np.sqrt(np.maximum(want * (1.0 - want), 1.0 / n) / n)
    for y in range(H):
        assert np.all(np.abs(img[y] - want) < 4.0 * se), (y, img[y], want)
    # The whole image: H W n samples, each column with its own closed form.
    se_mean = math.sqrt(np.sum(want * (1.0 - want)) / W ** 2 / (H * n))
    assert abs(img.mean() - want.mean()) < 4.0 * se_mean
    assert "time" in r.dimension_names


def test_the_recorded_time_values_are_the_ones_the_path_used():
    # A pixel's value is exactly the mean over its samples of "the ray at film x(u) and
    # time s misses the quad": recomputed here from the recorded pixel.x and time values.
    x, y, n = 7, 1, 64
    r = tracer.render(moving_quad_scene(), sampler="sobol", spp=n, integrator="path", max_depth=0,
                      record_pixel=(x, y))
    names = r.dimension_names
    ux = r.recorded[:, names.index("pixel.x")]
    s = r.recorded[:, names.index("time")]
    assert np.all((s >= 0.0) & (s < 1.0)) and len(np.unique(s)) == n
    a, b = pixel_film_x(x)
    fx = a + ux * (b - a)
    hit = (X0 + V * s <= fx) & (fx <= X1 + V * s)
    assert 0 < hit.sum() < n
    assert r.image[y, x, 0] == pytest.approx(1.0 - hit.mean(), abs=1e-6)


def test_camera_translating_parallel_to_a_plane_gives_the_box_filtered_edge():
    # A static emitting half-plane x < 0 at depth 1 (radiance 1) over a black sky; the
    # camera moves from x = -C to x = +C.  Film x = fx sees world x = cx(s) + fx,
    # bright while s < (C - fx) / (2 C): the edge is a box filter of width 2 C in film
    # units, averaged over the pixel.
    c = 0.2
    half = quads_to_mesh("half", [[[-10, -10, -1], [0, -10, -1], [0, 10, -1], [-10, 10, -1]]], 0)
    open_, close = np.eye(4), np.eye(4)
    open_[0, 3], close[0, 3] = -c, c
    cam = Camera(to_world=open_, width=W, height=H, film_rect=FILM, shutter=(0.0, 0.5), to_world_close=close)
    scene = Scene(camera=cam, materials=[Material("lamp", [], emission=(1.0, 1.0, 1.0))], meshes=[half],
                  source="<moving camera>")
    n = 1024
    r = tracer.render(scene, sampler="random", spp=n, integrator="path", max_depth=0, seed=5)
    img = r.image[..., 0].astype(np.float64)

    def bright_time(fx):
        return min(1.0, max(0.0, (c - fx) / (2.0 * c)))

    want = []
    for x in range(W):
        a, b = pixel_film_x(x)
        kinks = [k for k in (-c, c) if a < k < b]
        want.append(integrate.quad(bright_time, a, b, points=kinks or None, epsabs=1e-13)[0] / (b - a))
    want = np.array(want)
    assert want.min() == 0.0 and want.max() == 1.0 and np.sum((want > 0) & (want < 1)) >= 5
    se = np.sqrt(np.maximum(want * (1.0 - want), 1.0 / n) / n)
    for y in range(H):
        assert np.all(np.abs(img[y] - want) < 4.0 * se), (y, img[y], want)


def test_camera_rotation_is_interpolated_by_slerp_and_ends_at_both_matrices():
    # A camera turning by 120 degrees about its view axis: half way it has turned by 60
    # degrees exactly (a linear blend of the matrices would shrink the view by cos 60).
    def rot_z(a, t):
        m = np.eye(4)
        m[:2, :2] = [[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]]
        m[:3, 3] = t
        return m
    m0, m1 = rot_z(0.0, [1.0, 2.0, 3.0]), rot_z(math.radians(120.0), [3.0, 2.0, 1.0])
    cm = camera_motion_array(m0, m1)
    np.testing.assert_allclose(camera_matrix_at(cm, 0.0), m0, atol=1e-12)
    np.testing.assert_allclose(camera_matrix_at(cm, 1.0), m1, atol=1e-12)
    np.testing.assert_allclose(camera_matrix_at(cm, 0.5), rot_z(math.radians(60.0), [2.0, 2.0, 2.0]), atol=1e-12)
    np.testing.assert_allclose(camera_matrix_at(cm, 0.25), rot_z(math.radians(30.0), [1.5, 2.0, 2.5]), atol=1e-12)
    # A uniform scale is blended linearly (Cycles blends the decomposed scale).
    s0, s1 = np.diag([2.0, 2.0, 2.0, 1.0]), np.diag([4.0, 4.0, 4.0, 1.0])
    np.testing.assert_allclose(camera_matrix_at(camera_motion_array(s0, s1), 0.5), np.diag([3.0, 3.0, 3.0, 1.0]),
                               atol=1e-12)


def test_a_scene_without_motion_has_no_motion_arrays():
    # The kernel is compiled for motion = None: the static reads (images bit-identical to
    # before motion existed: scripts/image_snapshots.py --compare).
    assert flatten_scene(validate_scene(moving_quad_scene(move=False))).motion is None
    assert flatten_scene(validate_scene(moving_quad_scene())).motion is not None


def test_motion_of_zero_renders_the_static_image():
    # Every mesh "moving" to where it was, and the camera too: the same image as the
    # static scene, through the kernel with motion (its reads at time s equal the static ones).
    static = sky_scene(0.6, 2.0, size=12)
    static.camera.shutter = (0.0, 1.0)
    moving = sky_scene(0.6, 2.0, size=12)
    moving.camera.shutter = (0.0, 1.0)
    moving.camera.to_world_close = moving.camera.to_world.copy()
    moving.meshes[0].vertices_close = moving.meshes[0].vertices.copy()
    a = tracer.render(static, sampler="sobol", spp=16, integrator="nee")
    b = tracer.render(moving, sampler="sobol", spp=16, integrator="nee")
    np.testing.assert_allclose(b.image, a.image, rtol=1e-5, atol=1e-6)


def test_shadow_rays_see_the_blocker_at_the_paths_time():
    # A sun straight down on a floor; a black plate over the floor moves away during the
    # first half of the shutter... it covers the point seen by the camera for exactly
    # the fraction F of the shutter, so the floor's direct light there is (1 - F) E a / pi.
    floor = quads_to_mesh("floor", [[[-50, -50, 0], [50, -50, 0], [50, 50, 0], [-50, 50, 0]]], 0)
    plate = quads_to_mesh("plate", [[[-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]]], 1)
    f = 0.3
    # The plate covers x in [-1, 1] at open and moves by 1 / f along x: it uncovers the
    # origin (0, 0) at s = f.
    plate.vertices_close = plate.vertices + [1.0 / f, 0.0, 0.0]
    t = 1e-3
    cam = Camera(to_world=look_at([0, 0, 0.5], [0, 0, 0], [0, 1, 0]), width=2, height=2, film_rect=(-t, t, -t, t),
                 shutter=(0.0, 1.0))
    albedo, e = 0.5, 3.0
    scene = Scene(camera=cam, materials=[Material("floor", [Component("diffuse", (albedo,) * 3)]),
                                         Material("plate", [Component("diffuse", (0.0,) * 3)])],
                  meshes=[floor, plate], lights=[Light("directional", direction=(0, 0, -1),
                                                       irradiance=(e,) * 3)],
                  source="<moving blocker>")
    n = 2048
    r = tracer.render(scene, sampler="random", spp=n, integrator="nee", max_depth=1, seed=11)
    radiance = albedo * e / math.pi
    p = 1.0 - f
    # Each sample is radiance or 0 (the camera ray passes under the plate's edge: the
    # camera is below the plate, at z = 0.5).
    se = radiance * math.sqrt(p * (1.0 - p) / (4 * n))
    assert abs(float(r.image[..., 0].mean()) - p * radiance) < 4.0 * se


@pytest.mark.parametrize("change, field", [
    (lambda s: setattr(s.meshes[0], "vertices_close", np.zeros((3, 3))), "meshes[0].vertices_close"),
    (lambda s: setattr(s.camera, "shutter", None), "meshes[0].vertices_close"),
    (lambda s: setattr(s.materials[0], "emission", (1.0, 1.0, 1.0)), "meshes[0].vertices_close"),
    (lambda s: setattr(s.meshes[0], "normals_close", np.ones((4, 3))), "meshes[0].normals_close"),
    (lambda s: setattr(s.camera, "to_world_close", np.zeros((4, 4))), "camera.to_world_close"),
    (lambda s: (setattr(s.camera, "to_world_close", np.eye(4)), setattr(s.camera, "shutter", None),
                setattr(s.meshes[0], "vertices_close", None)), "camera.to_world_close"),
])
def test_bad_motion_fields_are_named(change, field):
    s = moving_quad_scene()
    change(s)
    with pytest.raises(SceneError, match=field.replace("[", r"\[").replace("]", r"\]")):
        validate_scene(s)


def test_motion_fields_survive_save_and_load(tmp_path):
    s = moving_quad_scene()
    s.camera.to_world_close = look_at([0.1, 0, 0], [0.1, 0, -1], [0, 1, 0])
    path = save_scene(s, tmp_path / "moving.json")
    back = load_scene(path)
    np.testing.assert_array_equal(back.meshes[0].vertices_close, s.meshes[0].vertices + [V, 0.0, 0.0])
    np.testing.assert_array_equal(back.camera.to_world_close, s.camera.to_world_close)
