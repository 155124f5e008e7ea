"""Rectangle lights (two emissive triangles of one material that form a
rectangle, sampled as spherical rectangles, Ureña et al. 2013), against closed
forms written here from their definitions:

* the solid angle of a rectangle: the sum of the spherical excesses (Girard's
  theorem) of its two triangles, and for a point on the normal through a corner
  Omega = atan(a b / (h sqrt(a^2 + b^2 + h^2)));
* uniform density in solid angle: the share of samples in each cell of a grid on
  the rectangle is the cell's solid angle over the rectangle's (chi-square);
* irradiance: Lambert's polygon formula; the MIS pdf of a BSDF ray that hits the
  light equals the pdf NEE returned for that point.
"""
import math

import numpy as np
import pytest
from scipy import stats

import tracer  # noqa: F401  (first: it chooses Numba's cache folder before Numba is imported)
from numba import njit  # noqa: E402
from tracer.kernel import scene_arrays
from tracer.kernel.lights import (L_AREA, L_SA_MIN, L_SOLID_ANGLE, L_TYPE, LIGHT_RECT, LIGHT_TRIANGLE,
                                  SOLID_ANGLE_MAX, SOLID_ANGLE_MIN, light_importance, sample_light)
from tracer.scene.model import Camera, Material, Mesh, Scene
from tracer.kernel.scene_arrays import TI_LIGHT, flatten_scene
from tracer.scene.scene_io import validate_scene
from tracer.geometry.spherical_rectangle import rectangle_frame, spherical_rectangle_angles

from test_tracer_light_sampling import _irradiance_samples, _pdf_pairs, girard, lambert_irradiance


def _quad_mesh(q, materials=(0, 0)):
    """The quad q (4 x 3, in order around it) as the triangles (0, 1, 2) and (0, 2, 3)."""
    q = np.asarray(q, float)
    return Mesh("quad", q, np.array([[0, 1, 2], [0, 2, 3]]), np.array(materials, dtype=np.int64))


def _table(meshes, emission=(1.0, 1.0, 1.0), two_sided=True, n_materials=1):
    mats = [Material(f"light{i}", [], emission=emission, emission_two_sided=two_sided) for i in range(n_materials)]
    s = Scene(camera=Camera(np.eye(4), 2, 2, (-1, 1, -1, 1)), materials=mats, meshes=list(meshes))
    return flatten_scene(validate_scene(s))


def rect_solid_angle(q, p):
    """Girard's theorem on the two triangles of rectangle q."""
    return girard(p, q[[0, 1, 2]]) + girard(p, q[[0, 2, 3]])


def _rect(corner, ex, ey):
    c, ex, ey = (np.asarray(v, float) for v in (corner, ex, ey))
    return np.array([c, c + ex, c + ex + ey, c + ey])


ORIGIN = np.zeros(3)
RECTS = [
    _rect([-0.3, -0.2, 1.0], [0.7, 0.0, 0.0], [0.0, 0.5, 0.0]),                       # overhead
    _rect([0.4, 0.3, 0.6], [0.5, 0.1, 0.2], np.cross([0.5, 0.1, 0.2], [0, 0, 1.0]) * -0.6),  # oblique, off to the side
    _rect([-4.0, -4.0, 0.05], [8.0, 0.0, 0.0], [0.0, 8.0, 0.0]),                      # near 2 pi
    _rect([1.0, 1.0, 30.0], [0.02, 0.0, 0.0], [0.0, 0.03, 0.0]),                      # tiny, far: by area
]


def test_a_quad_of_one_emitter_is_one_rectangle_light():
    q = RECTS[0]
    a = _table([_quad_mesh(q)])
    assert a.lights.shape[0] == 1 and a.lights[0, L_TYPE] == LIGHT_RECT
    assert list(a.tri_i[:, TI_LIGHT]) == [0, 0]
    assert a.lights[0, L_AREA] == pytest.approx(0.7 * 0.5, rel=1e-12)
    assert a.layout("nee", 1).names(1) == ["pixel.x", "pixel.y", "bounce1.light.u", "bounce1.light.v",
                                           "bounce1.bsdf.u", "bounce1.bsdf.v", "bounce1.rr", "bounce1.pad"]


@pytest.mark.parametrize("case", ["parallelogram", "two materials", "folded", "switched off"])
def test_triangles_that_are_not_one_rectangle_stay_triangles(case, monkeypatch):
    q = RECTS[0].copy()
    mats, n_mat = (0, 0), 1
    if case == "parallelogram":
        q[2:4, 0] += 0.2                 # sheared: c + d = a + b still, but no right angle
    elif case == "two materials":
        mats, n_mat = (0, 1), 2
    elif case == "folded":
        q[3, 2] += 0.1                   # the second triangle tilted about the diagonal
    else:
        monkeypatch.setitem(scene_arrays.LIGHT_SAMPLING, "rectangles", False)
    a = _table([_quad_mesh(q, mats)], n_materials=n_mat)
    assert list(a.lights[:, L_TYPE]) == [LIGHT_TRIANGLE, LIGHT_TRIANGLE]


@njit(cache=True)
def _omega(lights, p):
    s = (lights[0, 5], lights[0, 6], lights[0, 7])
    x = (lights[0, 8], lights[0, 9], lights[0, 10])
    y = (lights[0, 22], lights[0, 23], lights[0, 24])
    z = (lights[0, 26], lights[0, 27], lights[0, 28])
    f = rectangle_frame(s, x, y, z, lights[0, 29], lights[0, 30], p)
    return spherical_rectangle_angles(f[3], f[4], f[5], f[6], f[7])[0]


@pytest.mark.parametrize("q", RECTS)
def test_spherical_rectangle_solid_angle_is_girards(q):
    a = _table([_quad_mesh(q)])
    assert _omega(a.lights, (0.0, 0.0, 0.0)) == pytest.approx(rect_solid_angle(q, ORIGIN), rel=1e-9)


@pytest.mark.parametrize("w,h,d", [(1.0, 1.0, 1.0), (0.3, 2.0, 0.1), (5.0, 0.01, 3.0)])
def test_spherical_rectangle_solid_angle_on_the_normal_through_a_corner(w, h, d):
    a = _table([_quad_mesh(_rect([0, 0, d], [w, 0, 0], [0, h, 0]))])
    expect = math.atan(w * h / (d * math.sqrt(w * w + h * h + d * d)))
    assert _omega(a.lights, (0.0, 0.0, 0.0)) == pytest.approx(expect, rel=1e-10)


@njit(cache=True)
def _points(lights, tri_v, tri_ng, p, u):
    """Points NEE samples on light 0 from p (NaN where it failed) and their pdfs."""
    out = np.full((u.shape[0], 4), np.nan)
    for i in range(u.shape[0]):
        wi, dist, _li, pdf, _delta, ok = sample_light(lights, 0, tri_v, tri_ng, p, u[i, 0], u[i, 1], 1.0)
        if ok:
            for k in range(3):
                out[i, k] = p[k] + wi[k] * dist
            out[i, 3] = pdf
    return out


@pytest.mark.parametrize("q", RECTS[:3])
def test_spherical_rectangle_samples_are_uniform_in_solid_angle(q):
    a = _table([_quad_mesh(q)])
    a.lights[:, L_SA_MIN] = 0.0          # solid angle wherever the exact range allows it
    rng = np.random.default_rng(17)
    n = 120_000
    pts = _points(a.lights, a.tri_v, a.tri_ng, (0.0, 0.0, 0.0), rng.random((n, 2)))
    assert np.isfinite(pts).all()
    ex, ey = q[1] - q[0], q[3] - q[0]
    s = (pts[:, :3] - q[0]) @ ex / (ex @ ex)
    t = (pts[:, :3] - q[0]) @ ey / (ey @ ey)
    normal = np.cross(ex, ey) / np.linalg.norm(np.cross(ex, ey))
    np.testing.assert_allclose((pts[:, :3] - q[0]) @ normal, 0.0, atol=1e-9 * np.abs(q).max())
    assert np.all((s > -1e-9) & (s < 1 + 1e-9) & (t > -1e-9) & (t < 1 + 1e-9))
    omega = rect_solid_angle(q, ORIGIN)
    np.testing.assert_allclose(pts[:, 3], 1.0 / omega, rtol=1e-9)
    k = 4
    observed = np.histogram2d(s, t, bins=k, range=[[0, 1], [0, 1]])[0].ravel()
    expected = np.array([rect_solid_angle(_rect(q[0] + i / k * ex + j / k * ey, ex / k, ey / k), ORIGIN)
                         for i in range(k) for j in range(k)]) / omega * n
    assert expected.sum() == pytest.approx(n, rel=1e-9)
    assert stats.chisquare(observed, expected).pvalue > 1e-3


@pytest.mark.parametrize("mode", ["solid_angle", "area"])
@pytest.mark.parametrize("q", RECTS[:2])
def test_rectangle_light_irradiance_matches_lambert(q, mode):
    a = _table([_quad_mesh(q)], emission=(3.0, 3.0, 3.0))
    if mode == "area":
        a.lights[:, L_SOLID_ANGLE] = 0.0
    else:
        a.lights[:, L_SA_MIN] = 0.0
    rng = np.random.default_rng(5)
    e = _irradiance_samples(a.lights, a.tri_v, a.tri_ng, (0.0, 0.0, 0.0), (0.0, 0.0, 1.0),
                            rng.random((200_000, 3)), False)
    expect = lambert_irradiance(ORIGIN, np.array([0.0, 0.0, 1.0]), q, 3.0)
    se = e.std() / math.sqrt(len(e))
    assert abs(e.mean() - expect) < 4 * se, (e.mean(), expect, se)
    # The selection estimate of the rectangle is the same Lambert irradiance (luminance 3).
    imp = light_importance(a.lights, 0, a.tri_v, a.tri_ng, (0.0, 0.0, 0.0), (0.0, 0.0, 1.0))
    assert imp == pytest.approx(expect, rel=1e-9)


@pytest.mark.parametrize("q", RECTS)
def test_mis_pdf_of_a_rectangle_light_is_the_sampling_pdf(q):
    a = _table([_quad_mesh(q)])
    a.lights[:, L_SA_MIN] = 0.0
    rng = np.random.default_rng(2)
    pairs = _pdf_pairs(a.lights, a.tri_v, a.tri_ng, (0.0, 0.0, 0.0), rng.random((2000, 2)))
    assert np.all(pairs[:, 0] > 0)
    np.testing.assert_allclose(pairs[:, 1], pairs[:, 0], rtol=1e-9)
    omega = rect_solid_angle(q, ORIGIN)
    if SOLID_ANGLE_MIN <= omega <= SOLID_ANGLE_MAX:
        np.testing.assert_allclose(pairs[:, 0], 0.7 / omega, rtol=1e-9)
    else:
        assert omega < SOLID_ANGLE_MIN


def _distance_spread(q, p, n=301):
    """max d^2 / min d^2 from p over a fine grid of the planar quad q (brute force)."""
    s, t = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n))
    pts = q[0] + s.reshape(-1, 1) * (q[1] - q[0]) + t.reshape(-1, 1) * (q[3] - q[0])
    d2 = ((pts - p) ** 2).sum(axis=1)
    return d2.max() / d2.min()


@pytest.mark.parametrize("q", [RECTS[0], RECTS[3],                                      # far: by area
                               _rect([0.1, -0.5, 0.01], [1.9, 0.0, 0.0], [0.0, 1.0, 0.0]),  # grazing
                               _rect([-0.2, -0.2, 0.05], [0.4, 0.0, 0.0], [0.0, 0.4, 0.0])])  # close overhead
def test_rectangle_light_is_sampled_by_solid_angle_where_distances_spread(q):
    # Area sampling's 1 / pdf, d^2 / |cos| = d^3 / h, varies by spread^(3/2) over the light
    # (spread = max d^2 / min d^2); below SOLID_ANGLE_SPREAD_MIN the density is the area
    # density pmf d^2 / (|cos| A), above it the solid-angle density pmf / Omega (Girard); a
    # BSDF ray from p that hits the light gets the same pdf either way.
    spread = _distance_spread(q, ORIGIN)
    assert abs(math.log(spread / scene_arrays.SOLID_ANGLE_SPREAD_MIN)) > 0.5     # clear of the threshold
    a = _table([_quad_mesh(q)])
    rng = np.random.default_rng(4)
    u = rng.random((3000, 2))
    pts = _points(a.lights, a.tri_v, a.tri_ng, (0.0, 0.0, 0.0), u)
    assert np.isfinite(pts).all()
    ex, ey = q[1] - q[0], q[3] - q[0]
    normal = np.cross(ex, ey) / np.linalg.norm(np.cross(ex, ey))
    d2 = (pts[:, :3] ** 2).sum(axis=1)
    cos_l = np.abs(pts[:, :3] @ normal) / np.sqrt(d2)
    if spread >= scene_arrays.SOLID_ANGLE_SPREAD_MIN:
        np.testing.assert_allclose(pts[:, 3], 1.0 / rect_solid_angle(q, ORIGIN), rtol=1e-9)
    else:
        area = np.linalg.norm(ex) * np.linalg.norm(ey)
        np.testing.assert_allclose(pts[:, 3], d2 / (cos_l * area), rtol=1e-9)
    pairs = _pdf_pairs(a.lights, a.tri_v, a.tri_ng, (0.0, 0.0, 0.0), u)
    np.testing.assert_allclose(pairs[:, 1], pairs[:, 0], rtol=1e-9)


def test_cornell_box_with_and_without_rectangles_agree(monkeypatch):
    # The same scene rendered with the quad light as one rectangle and as two triangles:
    # two unbiased estimates, independent (random sampler, different seeds), so the mean
    # of the per-pixel differences is zero within its standard error.
    scene = tracer.cornell_box(16, 16)
    images = []
    for rect, seed in ((True, 1), (False, 2)):
        monkeypatch.setitem(scene_arrays.LIGHT_SAMPLING, "rectangles", rect)
        r = tracer.render(scene, sampler="random", spp=64, seed=seed, integrator="nee")
        images.append(r.image[..., :3].astype(np.float64))
    d = (images[0] - images[1]).ravel()
    se = d.std(ddof=1) / math.sqrt(d.size)
    assert se > 0 and abs(d.mean()) < 4 * se, (d.mean(), se)
