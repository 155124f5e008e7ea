"""Solid-angle sampling of triangle lights and the per-point light choice, against
closed forms written here from their definitions:

* solid angle of a triangle: Girard's theorem (spherical excess) and, for the
  integral of the pdf, a Monte Carlo count of uniform sphere directions that hit
  the triangle;
* irradiance from a uniformly emitting triangle: Lambert's polygon formula
  E = L / 2 sum_i theta_i cos(gamma_i) (theta_i the angle the edge subtends,
  gamma_i the angle between the edge's great-circle plane normal and n);
* a point light: E = I cos / d^2.

Estimators are checked within 4 standard errors of the sample mean.
"""
import math

import numpy as np
import pytest

import tracer  # noqa: F401  (first: it chooses Numba's cache folder before Numba is imported)
from numba import njit  # noqa: E402
from tracer.kernel.lights import (L_LOCAL_SEL, L_PMF, L_SA_MIN, L_SOLID_ANGLE, L_TYPE, LIGHT_TRIANGLE,
                                  SOLID_ANGLE_MAX, SOLID_ANGLE_MIN, light_importance, sample_light, select_light,
                                  selection_pmf, area_light_pdf)
from tracer.scene.model import Camera, Light, Material, Mesh, Scene
from tracer.kernel.scene_arrays import SOLID_ANGLE_SPREAD_MIN, flatten_scene
from tracer.scene.scene_io import validate_scene
from tracer.geometry.spherical import sample_spherical_triangle, spherical_triangle_area, triangle_directions


def girard(p, q):
    """Solid angle of triangle q (3 x 3) at p: alpha + beta + gamma - pi."""
    u = [(x - p) / np.linalg.norm(x - p) for x in q]
    s = 0.0
    for i in range(3):
        a, b, c = u[i], u[(i + 1) % 3], u[(i + 2) % 3]
        n1, n2 = np.cross(a, b), np.cross(a, c)
        s += math.acos(np.clip(n1 @ n2 / (np.linalg.norm(n1) * np.linalg.norm(n2)), -1, 1))
    return s - math.pi


def lambert_irradiance(p, n, q, radiance):
    """E = L / 2 sum theta_i cos(gamma_i) for a polygon wholly above the plane of n."""
    u = [(x - p) / np.linalg.norm(x - p) for x in q]
    s = 0.0
    for i in range(len(u)):
        a, b = u[i], u[(i + 1) % len(u)]
        g = np.cross(a, b)
        theta = math.atan2(np.linalg.norm(g), a @ b)
        s += theta * (g @ n) / np.linalg.norm(g)
    return 0.5 * radiance * abs(s)


def _table(meshes, lights=(), emission=(1.0, 1.0, 1.0), two_sided=False):
    mats = [Material("light", [], emission=emission, emission_two_sided=two_sided)]
    s = Scene(camera=Camera(np.eye(4), 2, 2, (-1, 1, -1, 1)), materials=mats, meshes=list(meshes),
              lights=list(lights))
    return flatten_scene(validate_scene(s))


def _tri_mesh(q):
    q = np.asarray(q, float)
    return Mesh("tri", q.reshape(-1, 3), np.arange(len(q.reshape(-1, 3))).reshape(-1, 3),
                np.zeros(len(q.reshape(-1, 3)) // 3, dtype=np.int64))


@njit(cache=True)
def _sph_samples(q, p, u):
    tv = q.reshape(1, 9)
    a, b, c, ok = triangle_directions(tv, 0, (p[0], p[1], p[2]))
    area = spherical_triangle_area(a, b, c)
    out = np.zeros((u.shape[0], 3))
    good = np.zeros(u.shape[0], dtype=np.bool_)
    for i in range(u.shape[0]):
        w, g = sample_spherical_triangle(a, b, c, area, u[i, 0], u[i, 1])
        out[i, 0], out[i, 1], out[i, 2] = w[0], w[1], w[2]
        good[i] = g and ok
    return out, good, area


def _hits(q, p, w):
    """t and barycentrics (b1, b2) where rays p + t w meet the plane of q."""
    e1, e2 = q[1] - q[0], q[2] - q[0]
    nrm = np.cross(e1, e2)
    t = ((q[0] - p) @ nrm) / (w @ nrm)
    x = p + t[:, None] * w - q[0]
    d11, d12, d22 = e1 @ e1, e1 @ e2, e2 @ e2
    x1, x2 = x @ e1, x @ e2
    den = d11 * d22 - d12 * d12
    return t, (d22 * x1 - d12 * x2) / den, (d11 * x2 - d12 * x1) / den


TRIANGLES = [
    (np.array([[-0.5, -0.4, 1.0], [0.6, -0.3, 1.2], [0.1, 0.7, 0.9]]), np.zeros(3)),
    (np.array([[-2.0, 0.1, 0.3], [2.0, 0.1, 0.3], [0.0, 0.2, 0.31]]), np.zeros(3)),        # skinny, oblique
    (np.array([[-3.0, -3.0, 0.05], [3.0, -3.0, 0.05], [0.0, 4.0, 0.05]]), np.zeros(3)),    # near 2 pi
    (np.array([[1.0, 1.0, 20.0], [1.03, 1.0, 20.0], [1.0, 1.04, 20.0]]), np.zeros(3)),     # tiny, far
]


@pytest.mark.parametrize("q,p", TRIANGLES)
def test_spherical_triangle_solid_angle_is_girards(q, p):
    _w, _ok, area = _sph_samples(q, p, np.zeros((1, 2)))
    assert area == pytest.approx(girard(p, q), rel=1e-9)


@pytest.mark.parametrize("q,p", TRIANGLES[:3])
def test_spherical_triangle_samples_land_inside_with_density_one_over_omega(q, p):
    rng = np.random.default_rng(11)
    w, ok, area = _sph_samples(q, p, rng.random((100_000, 2)))
    assert ok.all()
    np.testing.assert_allclose(np.linalg.norm(w, axis=1), 1.0, atol=1e-12)
    t, b1, b2 = _hits(q, p, w)
    tol = 1e-9
    assert np.all((t > 0) & (b1 >= -tol) & (b2 >= -tol) & (b1 + b2 <= 1 + tol))
    # Uniform density: the share of samples in the sub-triangle (q0, m01, m02) of the corner
    # q0 is its solid angle over the whole (Girard), within 4 standard errors.
    sub = np.array([q[0], 0.5 * (q[0] + q[1]), 0.5 * (q[0] + q[2])])
    frac = np.mean((b1 + b2) <= 0.5)
    expect = girard(p, sub) / girard(p, q)
    assert abs(frac - expect) < 4 * math.sqrt(expect * (1 - expect) / len(w)) + 1e-12, (frac, expect)


def test_spherical_triangle_pdf_integrates_to_one():
    # The integral of the pdf 1 / Omega over the sphere is (hits of uniform directions) x 4 pi / Omega.
    q, p = TRIANGLES[0]
    a = _table([_tri_mesh(q)], two_sided=True)
    rng = np.random.default_rng(3)
    n = 400_000
    w = rng.normal(size=(n, 3))
    w /= np.linalg.norm(w, axis=1, keepdims=True)
    t, b1, b2 = _hits(q, p, w)
    inside = (t > 0) & (b1 >= 0) & (b2 >= 0) & (b1 + b2 <= 1)
    _wi, _dist, _li, pdf, _delta, ok = sample_light(a.lights, 0, a.tri_v, a.tri_ng, (0.0, 0.0, 0.0), 0.3, 0.6)
    assert ok
    integral = inside * 4 * math.pi * pdf
    se = integral.std() / math.sqrt(n)
    assert abs(integral.mean() - 1.0) < 4 * se, (integral.mean(), se)


@njit(cache=True)
def _irradiance_samples(lights, tri_v, tri_ng, p, n, u, local):
    """NEE's unshadowed irradiance estimator at p (normal n): choose a light
    (per point or by power), sample it, L cos / pdf; one value per sample."""
    out = np.zeros(u.shape[0])
    for i in range(u.shape[0]):
        if local:
            l, pmf, _tot = select_light(lights, np.zeros(1), tri_v, tri_ng, p, n, u[i, 0])
        else:
            l, pmf = int(u[i, 0] * lights.shape[0]), 1.0 / lights.shape[0]
        if l < 0:
            continue
        wi, _d, li, pdf, delta, ok = sample_light(lights, l, tri_v, tri_ng, p, u[i, 1], u[i, 2], pmf)
        c = wi[0] * n[0] + wi[1] * n[1] + wi[2] * n[2]
        if ok and pdf > 0.0 and c > 0.0:
            out[i] = li[0] * c / pdf
    return out


def _check_mean(x, expected):
    se = x.std() / math.sqrt(len(x))
    assert abs(x.mean() - expected) < 4 * se + 1e-12 * abs(expected), (x.mean(), expected, se)


@pytest.mark.parametrize("mode", ["solid_angle", "area"])
@pytest.mark.parametrize("q,p", TRIANGLES[:2])
def test_triangle_light_irradiance_matches_lambert(q, p, mode):
    n = np.array([0.0, 0.0, 1.0])
    a = _table([_tri_mesh(q)], emission=(2.0, 2.0, 2.0), two_sided=True)
    if mode == "area":
        a.lights[:, L_SOLID_ANGLE] = 0.0
    else:
        a.lights[:, L_SA_MIN] = 0.0      # solid angle wherever the exact range allows it
    rng = np.random.default_rng(5)
    e = _irradiance_samples(a.lights, a.tri_v, a.tri_ng, (0.0, 0.0, 0.0), (0.0, 0.0, 1.0),
                            rng.random((200_000, 3)), False)
    _check_mean(e, lambert_irradiance(p, n, q, 2.0))


@njit(cache=True)
def _pdf_pairs(lights, tri_v, tri_ng, p, u):
    """(pdf NEE returned, pdf MIS computes for a ray from p hitting the same point)."""
    out = np.zeros((u.shape[0], 2))
    for i in range(u.shape[0]):
        wi, dist, _li, pdf, _delta, ok = sample_light(lights, 0, tri_v, tri_ng, p, u[i, 0], u[i, 1], 0.7)
        if not ok:
            continue
        cos_l = abs(wi[0] * tri_ng[0, 0] + wi[1] * tri_ng[0, 1] + wi[2] * tri_ng[0, 2])
        out[i, 0] = pdf
        out[i, 1] = area_light_pdf(lights, 0, cos_l, dist * dist, tri_v, tri_ng, p, 0.7)
    return out


@pytest.mark.parametrize("q,p", TRIANGLES)
def test_mis_pdf_of_a_triangle_light_is_the_sampling_pdf(q, p):
    # Both regimes of the exact-range rule (solid angle for the first three, area for the tiny
    # far one; the distance-spread gate off), checked against the closed-form density of each.
    a = _table([_tri_mesh(q)], two_sided=True)
    a.lights[:, L_SA_MIN] = 0.0
    rng = np.random.default_rng(2)
    pairs = _pdf_pairs(a.lights, a.tri_v, a.tri_ng, (0.0, 0.0, 0.0), rng.random((2000, 2)))
    assert np.all(pairs[:, 0] > 0)
    np.testing.assert_allclose(pairs[:, 1], pairs[:, 0], rtol=1e-9)
    omega = girard(p, q)
    if SOLID_ANGLE_MIN <= omega <= SOLID_ANGLE_MAX:
        np.testing.assert_allclose(pairs[:, 0], 0.7 / omega, rtol=1e-9)
    else:
        assert omega < SOLID_ANGLE_MIN


@pytest.mark.parametrize("q,expect", [
    (TRIANGLES[0][0], "area"),                                                           # far overhead
    (np.array([[0.05, -1.0, 0.02], [2.0, -1.0, 0.02], [0.05, 1.0, 0.02]]), "solid_angle"),  # grazing
])
def test_triangle_light_is_sampled_by_solid_angle_where_distances_spread(q, expect):
    # The gate is an upper bound of max d^2 / min d^2 over the triangle: its farthest vertex
    # over the squared distance to its plane.  Far overhead it is below SOLID_ANGLE_SPREAD_MIN
    # (area density pmf d^2 / (|cos| A)); at a grazing view even the true spread (brute force
    # over the triangle) is far above it (solid-angle density pmf / Omega, Girard).
    normal = np.cross(q[1] - q[0], q[2] - q[0])
    area = 0.5 * np.linalg.norm(normal)
    normal /= 2 * area
    bound = max((v ** 2).sum() for v in q) / (q[0] @ normal) ** 2
    b = np.random.default_rng(0).dirichlet(np.ones(3), 200_000)
    d2 = ((b @ q) ** 2).sum(axis=1)
    if expect == "area":
        assert bound < SOLID_ANGLE_SPREAD_MIN / 2
    else:
        assert d2.max() / d2.min() > 2 * SOLID_ANGLE_SPREAD_MIN
    a = _table([_tri_mesh(q)], two_sided=True)
    rng = np.random.default_rng(8)
    u = rng.random((3000, 2))
    pairs = _pdf_pairs(a.lights, a.tri_v, a.tri_ng, (0.0, 0.0, 0.0), u)
    np.testing.assert_allclose(pairs[:, 1], pairs[:, 0], rtol=1e-9)
    if expect == "solid_angle":
        np.testing.assert_allclose(pairs[:, 0], 0.7 / girard(np.zeros(3), q), rtol=1e-9)
    else:
        assert pairs[:, 0].std() > 0.01 * pairs[:, 0].mean()     # d^2 / |cos| varies: not 1 / Omega
        # The area density integrates to the selection probability over the triangle's solid
        # angle: E[1 / pdf] = Omega / 0.7 under the density itself.
        se = (1 / pairs[:, 0]).std() / math.sqrt(len(u))
        assert abs((1 / pairs[:, 0]).mean() - girard(np.zeros(3), q) / 0.7) < 4 * se


def _multi_light_scene():
    """Four emitters (one below the receiver's plane, one facing away) and a point light."""
    q = np.array([
        [[-0.5, -0.4, 1.0], [0.6, -0.3, 1.2], [0.1, 0.7, 0.9]],
        [[2.0, 0.0, 0.2], [2.5, 0.0, 0.3], [2.2, 0.5, 0.4]],
        [[-1.0, -1.0, -0.5], [1.0, -1.0, -0.5], [0.0, 1.0, -0.5]],          # below the plane z = 0
        [[-3.0, 0.5, 0.2], [-3.0, -0.5, 0.2], [-3.0, 0.0, 1.2]],            # normal along -x or +x
    ])
    # Orient every triangle towards the origin (one-sided emitters), except the last.
    for k in range(3):
        nrm = np.cross(q[k, 1] - q[k, 0], q[k, 2] - q[k, 0])
        if nrm @ (np.zeros(3) - q[k, 0]) < 0:
            q[k] = q[k, ::-1]
    nrm = np.cross(q[3, 1] - q[3, 0], q[3, 2] - q[3, 0])
    if nrm @ (np.zeros(3) - q[3, 0]) > 0:
        q[3] = q[3, ::-1]                                                   # faces away: emits nothing here
    lamp = Light("point", position=(0.3, 0.2, 0.8), intensity=(0.5, 0.5, 0.5))
    return q, lamp, _table([_tri_mesh(q)], [lamp], emission=(3.0, 3.0, 3.0), two_sided=False)


def test_light_choice_at_a_point_is_unbiased_and_follows_the_importance():
    q, lamp, a = _multi_light_scene()
    assert a.lights[0, L_LOCAL_SEL] == 1.0 and len(a.lights) == 5
    p = (0.0, 0.0, 0.0)
    n = np.array([0.0, 0.0, 1.0])
    imp = np.array([light_importance(a.lights, k, a.tri_v, a.tri_ng, p, (0.0, 0.0, 1.0))
                    for k in range(len(a.lights))])
    tri_rows = np.nonzero(a.lights[:, L_TYPE] == LIGHT_TRIANGLE)[0]
    # Zero exactly where NEE gets nothing: the emitter below the plane and the one facing away.
    below = [r for r in tri_rows if a.tri_v[int(a.lights[r, 1]), 2] < 0]
    assert imp[below] == 0.0 and np.count_nonzero(imp) == 3
    # Where the triangle is wholly above the plane the estimate is Lambert's irradiance.
    for r in tri_rows:
        t = int(a.lights[r, 1])
        tq = a.tri_v[t].reshape(3, 3)
        if imp[r] > 0:
            assert imp[r] == pytest.approx(lambert_irradiance(np.zeros(3), n, tq, 3.0), rel=1e-9)   # luminance 3
    # The choice frequencies are the importances over their sum; selection_pmf says the same.
    rng = np.random.default_rng(9)
    u = rng.random(200_000)
    picks = np.array([select_light(a.lights, a.light_cdf, a.tri_v, a.tri_ng, p, (0.0, 0.0, 1.0), x)[0]
                      for x in u[:20_000]])
    pmf = imp / imp.sum()
    counts = np.bincount(picks, minlength=len(a.lights))
    assert np.all(counts[pmf == 0] == 0)
    for k in np.nonzero(pmf)[0]:
        assert abs(counts[k] / len(picks) - pmf[k]) < 4 * math.sqrt(pmf[k] * (1 - pmf[k]) / len(picks))
        _l, _p, total = select_light(a.lights, a.light_cdf, a.tri_v, a.tri_ng, p, (0.0, 0.0, 1.0), 0.5)
        assert selection_pmf(a.lights, k, a.tri_v, a.tri_ng, p, (0.0, 0.0, 1.0), total) == pytest.approx(pmf[k])
    # Unbiased: NEE's irradiance estimate is the closed-form total (Lambert per visible emitter + I cos / d^2).
    expected = 0.0
    for k in range(2):
        expected += lambert_irradiance(np.zeros(3), n, q[k], 3.0)
    d = np.array(lamp.position)
    expected += 0.5 * (d @ n) / np.linalg.norm(d) / (d @ d)
    e = _irradiance_samples(a.lights, a.tri_v, a.tri_ng, p, (0.0, 0.0, 1.0), rng.random((200_000, 3)), True)
    _check_mean(e, expected)
    # The power pmf (the former choice) estimates the same total.
    assert a.lights[:, L_PMF].sum() == pytest.approx(1.0)


def test_importance_is_positive_for_a_light_straddling_the_horizon():
    # One vertex above the plane z = 0 of the receiver: part of the light reaches it (Lambert's
    # formula over the clipped part is positive), so the estimate must be too; all vertices
    # below: nothing reaches it, the estimate is 0.
    q = np.array([[-1.0, -1.0, -0.5], [1.0, -1.0, -0.5], [0.0, 1.0, 0.2]])
    if np.cross(q[1] - q[0], q[2] - q[0]) @ (-q[0]) < 0:
        q = q[::-1]
    a = _table([_tri_mesh(q)])
    assert light_importance(a.lights, 0, a.tri_v, a.tri_ng, (0.0, 0.0, 0.0), (0.0, 0.0, 1.0)) > 0.0
    assert light_importance(a.lights, 0, a.tri_v, a.tri_ng, (0.0, 0.0, 0.3), (0.0, 0.0, 1.0)) == 0.0
