"""Determinism, scale invariance, progressive passes, cancellation, non-finite
values and the numerics of the building blocks at their extremes."""
import math
import threading

import numpy as np
import pytest

import tracer  # (first: it chooses Numba's cache folder before Numba is imported)
from numba import njit  # noqa: E402
from tracer.kernel.bsdf import C_ALPHA, C_TYPE, GGX, N_COMP_COLS, sample_lobe, eval_lobe
from tracer.kernel.frame import orthonormal_basis
from tracer.scene.model import Light
from tracer.geometry.triangle import intersect_triangle, prepare_ray
from tracer.kernel.warps import (sample_cosine_hemisphere, sample_uniform_cone, sample_uniform_disk_concentric,
                                 sample_uniform_triangle)
from test_bsdf_chi2 import ggx_albedo
from tracer_scenes import small_light_scene

OME = float(np.nextafter(1.0, 0.0))


def test_scale_invariance():
    images = [tracer.render(tracer.cornell_box(16, 16, scale=s), sampler="random", spp=8,
                            integrator="nee").image for s in (1e-4, 1.0, 1e4)]
    assert images[1].mean() > 0.05
    np.testing.assert_array_equal(images[0], images[1])
    np.testing.assert_array_equal(images[2], images[1])


def test_bit_identical_across_thread_counts_and_runs():
    scene = tracer.cornell_box(16, 16)
    a = tracer.render(scene, sampler="random", spp=8, seed=7, threads=1).image
    b = tracer.render(scene, sampler="random", spp=8, seed=7, threads=2).image
    c = tracer.render(scene, sampler="random", spp=8, seed=8, threads=2).image
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_continued_render_equals_single_render():
    scene = tracer.cornell_box(12, 12)
    first = tracer.render(scene, sampler="random", spp=5, seed=2, integrator="nee")
    more = tracer.render(scene, sampler="random", spp=13, seed=2, integrator="nee", continue_from=first)
    once = tracer.render(scene, sampler="random", spp=13, seed=2, integrator="nee")
    assert more.spp == 13
    np.testing.assert_array_equal(more.image, once.image)
    with pytest.raises(ValueError, match="other settings"):
        tracer.render(scene, sampler="random", spp=20, seed=3, integrator="nee", continue_from=more)


def test_cancel_returns_whole_passes():
    scene = tracer.cornell_box(16, 16)
    event = threading.Event()
    seen = []

    def progress(p):
        seen.append(p.done_spp)
        assert np.all(np.isfinite(p.image))
        if p.done_spp >= 4:
            event.set()

    r = tracer.render(scene, sampler="random", spp=64, progress=progress, cancel=event)
    assert r.cancelled and r.spp == 4 and seen == [1, 2, 4]
    full = tracer.render(scene, sampler="random", spp=4)
    np.testing.assert_array_equal(r.image, full.image)


def test_progress_returning_true_cancels():
    r = tracer.render(tracer.cornell_box(8, 8), sampler="random", spp=64, progress=lambda p: p.done_spp >= 2)
    assert r.cancelled and r.spp == 2


def test_nonfinite_samples_are_dropped_and_counted():
    # The largest intensity a scene may hold (1e30) a micrometre above the floor: every sample
    # is 0.5 / pi * 1e30 / 1e-12 ~ 1.6e41, finite in float64 but beyond float32's 3.4e38.
    scene = small_light_scene(size=4)
    scene.camera.film_rect = (-1e-9, 1e-9, -1e-9, 1e-9)      # a patch of floor 1e-9 wide below the light
    scene.lights.append(Light("point", position=(0, 0, 1e-6), intensity=(1e30, 1e30, 1e30)))
    r = tracer.render(scene, sampler="random", spp=4, integrator="nee", max_depth=1, rr_start_depth=0)
    assert r.nonfinite == 4 * 4 * 4
    assert np.all(np.isfinite(r.image))
    assert any("non-finite" in w for w in r.warnings)
    # An intensity beyond that is refused when the scene is checked, naming the field.
    scene.lights[-1].intensity = (1e308, 1e308, 1e308)
    with pytest.raises(tracer.SceneError, match=r"lights\[0\]\.intensity\[0\]: 1e\+308 is too large"):
        tracer.render(scene, sampler="random", spp=1)


def test_render_argument_errors():
    scene = tracer.cornell_box(4, 4)
    with pytest.raises(ValueError, match="unknown integrator 'bdpt'; valid: path, nee"):
        tracer.render(scene, integrator="bdpt")
    with pytest.raises(ValueError, match="spp must be in"):
        tracer.render(scene, spp=0)
    with pytest.raises(ValueError, match="seed must be"):
        tracer.render(scene, seed=-1)
    with pytest.raises(ValueError, match="never end; give max_depth"):
        tracer.render(scene, rr_start_depth=0)
    with pytest.raises(ValueError, match="outside the 4x4 image"):
        tracer.render(scene, record_pixel=(4, 0))


def test_recorded_pixel_uses_layout_dimensions():
    scene = tracer.cornell_box(8, 8)
    r = tracer.render(scene, sampler="random", spp=4, integrator="nee", record_pixel=(3, 4))
    assert r.recorded.shape[0] == 4
    names = r.dimension_names
    # The ceiling light is one rectangle light: no light choice.
    assert names[:4] == ["pixel.x", "pixel.y", "bounce1.light.u", "bounce1.light.v"]
    assert names[4:7] == ["bounce1.bsdf.u", "bounce1.bsdf.v", "bounce1.rr"]
    assert np.all((r.recorded[:, :2] >= 0) & (r.recorded[:, :2] < 1))


# ---------------------------------------------------------------- building blocks

DUFF_BAD = [(0.00038527316, 0.00038460016, -0.99999988079), (-0.00019813581, -0.00008946839, -0.99999988079)]
AXES = [(1, 0, 0), (0, 1, 0), (0, 0, 1), (-1, 0, 0), (0, -1, 0), (0, 0, -1), (0.0, -0.0, -1.0), (1, 0, -0.0),
        (0.0, 0.0, -0.0 + 1.0)]


@njit(cache=True)
def _bases(ns):
    out = np.empty((ns.shape[0], 2, 3))
    for i in range(ns.shape[0]):
        s, t = orthonormal_basis((ns[i, 0], ns[i, 1], ns[i, 2]))
        for k in range(3):
            out[i, 0, k] = s[k]
            out[i, 1, k] = t[k]
    return out


def _orthonormality_error(n, s, t):
    """Duff et al. 2017's measure: [sum (|v| - 1)^2 + sum of squared dot products] / 6, per basis."""
    def dot(a, b):
        return np.einsum("ij,ij->i", a, b)
    return ((np.sqrt(dot(s, s)) - 1) ** 2 + (np.sqrt(dot(t, t)) - 1) ** 2 + (np.sqrt(dot(n, n)) - 1) ** 2
            + dot(s, t) ** 2 + dot(s, n) ** 2 + dot(t, n) ** 2) / 6


@pytest.mark.parametrize("n", DUFF_BAD + AXES)
def test_orthonormal_basis(n):
    # Duff et al.'s "bad vectors" (where Frisvad's 2012 basis scores 0.084), the axes and -0.0:
    # error ~1e-32 (float64 rounding squared), right-handed, and for an axis the tangents are
    # exactly 0 along it (pbrt-v4's CoordinateSystem test).
    n = np.array(n, dtype=float)
    n = n / np.linalg.norm(n)
    st = _bases(n[None, :])
    s, t = st[:, 0], st[:, 1]
    assert np.all(np.isfinite(st))
    assert _orthonormality_error(n[None, :], s, t)[0] < 1e-30
    np.testing.assert_allclose(np.cross(s[0], t[0]), n, atol=1e-15)
    if np.count_nonzero(n) == 1:
        axis = int(np.flatnonzero(n)[0])
        assert s[0, axis] == 0.0 and t[0, axis] == 0.0


def test_orthonormal_basis_random_and_near_minus_z():
    # 10^5 random unit vectors, half of them within 1e-3 rad of -z (Frisvad's basis loses
    # orthonormality there: error up to 1.24); numerics-pitfalls test 38.
    rng = np.random.default_rng(0)
    v = rng.normal(size=(100_000, 3))
    v[50_000:] *= [1e-3, 1e-3, 1]
    v[50_000:, 2] = -np.abs(v[50_000:, 2])
    v /= np.linalg.norm(v, axis=1)[:, None]
    st = _bases(v)
    s, t = st[:, 0], st[:, 1]
    err = _orthonormality_error(v, s, t)
    assert np.all(np.isfinite(err)) and err.max() < 1e-30, err.max()
    # right-handed: det[s, t, n] = +1
    np.testing.assert_allclose(np.einsum("ij,ij->i", np.cross(s, t), v), 1.0, atol=1e-14)


EXTREME_U = [(0.0, 0.0), (0.0, 0.5), (0.5, 0.0), (0.0, OME), (OME, 0.0), (OME, OME), (0.5, 0.5)]


@pytest.mark.parametrize("u", EXTREME_U)
def test_warps_at_extremes(u):
    w = np.array(sample_cosine_hemisphere(*u))
    assert np.all(np.isfinite(w)) and abs(np.linalg.norm(w) - 1) < 1e-12 and w[2] > 0
    x, y = sample_uniform_disk_concentric(*u)
    assert x * x + y * y <= 1 + 1e-12
    for omc in (1.0, 0.5, 1e-7, 1e-20, 0.0):          # 1 - cos of the cone's half angle
        c = np.array(sample_uniform_cone(u[0], u[1], omc))
        # inside the cone: |c - z|^2 = 2 (1 - cos) <= 2 omc, to rounding
        chord2 = c[0] ** 2 + c[1] ** 2 + (c[2] - 1) ** 2
        assert abs(np.linalg.norm(c) - 1) < 1e-12 and chord2 <= 2 * omc * (1 + 1e-12) + 1e-300
    b = sample_uniform_triangle(*u)
    assert min(b) >= 0 and abs(sum(b) - 1) < 1e-15


def _ggx(alpha):
    comp = np.zeros((1, N_COMP_COLS))
    comp[0, C_TYPE] = GGX
    comp[0, 1:4] = 1.0
    comp[0, C_ALPHA] = alpha
    return comp


@pytest.mark.parametrize("alpha", [1e-3, 1e-2, 0.1, 0.5, 1.0])
@pytest.mark.parametrize("cos_o", [1.0, 0.5, 1e-3, 1e-8])
def test_ggx_sampling_is_finite_and_consistent(alpha, cos_o):
    comp = _ggx(alpha)
    wo = (math.sqrt(1 - cos_o * cos_o), 0.0, cos_o)
    rng = np.random.default_rng(1)
    us = np.vstack([rng.random((200, 2)), np.array(EXTREME_U)])
    for u0, u1 in us:
        wi, wgt, pdf, delta, ok = sample_lobe(comp, 0, wo, u0, u1, 1.0, 0.0)
        assert np.all(np.isfinite(wi)) and np.all(np.isfinite(wgt)) and math.isfinite(pdf)
        if ok:
            assert pdf > 0 and wi[2] > 0
            f, pdf2 = eval_lobe(comp, 0, wo, wi, True)
            # weight == f cos / pdf and pdf == pdf(wo, wi)
            np.testing.assert_allclose(pdf2, pdf, rtol=1e-6)
            np.testing.assert_allclose(np.array(f) / pdf, wgt, rtol=1e-6)


@pytest.mark.parametrize("alpha,cos_o", [(0.5, 1.0), (0.2, 0.3), (0.9, 0.7), (0.05, 0.9)])
def test_ggx_importance_sampling_is_unbiased(alpha, cos_o):
    # The directional albedo estimated with visible-normal sampling (mean of the sample
    # weights G2 / G1) equals the albedo of the closed-form microfacet BRDF computed by
    # numerical quadrature (an independent estimator), and is < 1 (single scattering).
    comp = _ggx(alpha)
    wo = (math.sqrt(1 - cos_o * cos_o), 0.0, cos_o)
    rng = np.random.default_rng(2)
    n = 20000
    a = np.zeros(n)
    for i, (u0, u1) in enumerate(rng.random((n, 2))):
        _wi, wgt, _pdf, _d, ok = sample_lobe(comp, 0, wo, u0, u1, 1.0, 0.0)
        a[i] = wgt[0] if ok else 0.0
    rho = ggx_albedo(cos_o, alpha)
    se = a.std(ddof=1) / math.sqrt(n)
    assert abs(a.mean() - rho) < 4 * se + 1e-9, (a.mean(), rho, se)
    assert rho < 1.0


def test_pbrt_bad_case_collinear_triangle_misses():
    tri = np.array([[-1113.45459, -79.049614, -56.2431908, -1113.45459, -87.0922699, -56.2431908,
                     -1113.45459, -79.2090149, -56.2431908]])
    o = (-1081.47925, 99.9999542, 87.7701111)
    d = (-32.1072998, -183.355865, -144.607635)
    t, *_ = intersect_triangle(tri, 0, *prepare_ray(o, d), math.inf)
    assert t < 0


def test_ray_through_shared_edge_hits_one_of_two_triangles():
    # Two triangles sharing the diagonal of a unit quad; rays aimed at the diagonal.
    tri = np.array([[0, 0, 0, 1, 0, 0, 1, 1, 0], [0, 0, 0, 1, 1, 0, 0, 1, 0]], dtype=float)
    rng = np.random.default_rng(3)
    misses = 0
    for s in rng.random(2000):
        for scale in (1e-4, 1.0, 1e5):
            target = np.array([s, s, 0.0]) * scale
            o = np.array([0.3, -0.7, 2.0]) * scale
            d = target - o
            d /= np.linalg.norm(d)
            ray = prepare_ray(tuple(o), tuple(d))
            hit = any(intersect_triangle(tri * scale, i, *ray, math.inf)[0] > 0
                      for i in range(2))
            misses += not hit
    assert misses == 0


def test_parallel_ray_misses():
    tri = np.array([[0, 0, 0, 1, 0, 0, 0, 1, 0]], dtype=float)
    assert intersect_triangle(tri, 0, *prepare_ray((-1.0, 0.2, 0.0), (1.0, 0.0, 0.0)), math.inf)[0] < 0


# ---------------------------------------------------------------- issue 32, item 11: MIS weights at underflow

@pytest.mark.parametrize("pa, pb, power, expected", [
    (0.3, 0.4, True, 0.09 / (0.09 + 0.16)),          # the usual form, to the bit
    (0.3, 0.4, False, 0.3 / 0.7),
    (3e-200, 4e-200, True, 9 / 25),                  # squares underflow to 0: the ratio form, exact 9/25
    (5e-324, 5e-324, True, 0.5),                     # denormal pdfs (a light of denormal power)
    (5e-324, 5e-324, False, 0.5),
    (1e-170, 0.0, True, 1.0),
    (0.0, 1e-170, True, 0.0),
    (0.0, 0.0, True, 0.0),                           # was 0 / 0: ZeroDivisionError under Numba's error model
    (0.0, 0.0, False, 0.0),
])
def test_mis_weights_survive_underflow(pa, pb, power, expected):
    from tracer.kernel.integrator import _mis
    assert _mis(pa, pb, power) == pytest.approx(expected, rel=1e-15, abs=0.0)


def test_a_light_of_denormal_emission_renders_without_an_error():
    # Emission 5e-324 (the smallest float64): every estimator's weights stay finite, the image is
    # black in float32 and nothing is dropped as non-finite.
    scene = tracer.cornell_box(16, 16)
    for m in scene.materials:
        if any(e > 0 for e in m.emission):
            m.emission = (5e-324,) * 3
    for integrator in ("nee", "path"):
        r = tracer.render(scene, sampler="random", spp=4, seed=3, integrator=integrator, threads=1)
        assert r.nonfinite == 0 and np.all(r.image == 0.0)
